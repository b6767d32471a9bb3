"""What C libraries write on fd 2 is captured, never shown, and becomes gaitfix's one line (issue 15, item 7)."""

from __future__ import annotations

import os

import pytest

from gaitfix.errors import ConfigError
from gaitfix.native_stderr import GIST_LENGTH, captured_stderr, gist, quiet_native

URDFDOM = (b"Error:   Inertial: mass [2,8] is not a float\n         at line 380 in /project/urdfdom/urdf_parser/src/link.cpp\n"
           b"Error:   Could not parse inertial element for Link [l_thigh]\n         at line 519 in /project/urdfdom/urdf_parser"
           b"/src/link.cpp\n")


def test_what_is_written_on_fd_2_is_captured_and_fd_2_restored(capfd):
    with captured_stderr() as captured:
        os.write(2, URDFDOM)
    os.write(2, b"after\n")
    assert captured.text == URDFDOM.decode()
    assert capfd.readouterr().err == "after\n"


def test_fd_2_is_restored_when_the_block_is_interrupted(capfd):
    with pytest.raises(KeyboardInterrupt), captured_stderr():
        os.write(2, b"inside\n")
        raise KeyboardInterrupt
    os.write(2, b"after\n")
    assert capfd.readouterr().err == "after\n"


def test_the_gist_is_one_line_of_the_first_two_messages_without_source_locations():
    assert gist(URDFDOM.decode()) == "Inertial: mass [2,8] is not a float; Could not parse inertial element for Link [l_thigh]"
    assert gist("") == "" and gist("\n  \n") == ""
    assert len(gist("Error: " + "x " * 1000)) == GIST_LENGTH


def test_a_call_that_complains_is_a_config_error_quoting_it(capfd):
    def complains():
        os.write(2, URDFDOM)
        return 42

    with pytest.raises(ConfigError, match=r"^robot\.urdf: Pinocchio cannot read the URDF: Inertial: mass \[2,8\] is not a "
                                          r"float; Could not parse inertial element for Link \[l_thigh\]$"):
        quiet_native(complains, "Pinocchio cannot read the URDF", "robot.urdf")
    assert capfd.readouterr().err == ""


def test_a_call_that_fails_is_a_config_error_with_its_message_or_the_exceptions(capfd):
    def fails_saying():
        os.write(2, b"Error:   link 'pelvis' is not unique.\n         at line 188 in model.cpp\n")
        raise ValueError("The XML stream does not contain a valid URDF model.")

    def fails_silently():
        raise ValueError("Error: inertia must satisfy A + B >= C\nElement name 'l_thigh', id 12")

    with pytest.raises(ConfigError, match=r"^robot\.urdf: read: link 'pelvis' is not unique\.$"):
        quiet_native(fails_saying, "read", "robot.urdf")
    with pytest.raises(ConfigError, match=r"^robot\.urdf: compile: inertia must satisfy A \+ B >= C Element name 'l_thigh', id 12$"):
        quiet_native(fails_silently, "compile", "robot.urdf")
    assert capfd.readouterr().err == ""


def test_a_quiet_call_returns_its_result():
    assert quiet_native(lambda: 42, "x", "y") == 42


def test_without_a_temporary_file_the_call_runs_uncaptured(monkeypatch, capfd):
    """A full or read-only temporary folder does not stop a robot from loading."""
    import tempfile

    def no_space():
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(tempfile, "TemporaryFile", no_space)
    assert quiet_native(lambda: os.write(2, b"shown\n") and 42, "x", "y") == 42
    assert capfd.readouterr().err == "shown\n"
