"""A stdout that cannot be written (gaitfix/cli/stdout.py): a closed pipe, a full disk, a closed descriptor are one
line and exit 2 after the command, its outputs kept, no traceback nor Python's 'Exception ignored'; real processes."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest
from robots import BIPED130, WALK_4KMH

ROBOT = ["--robot", str(BIPED130)]
FAST = ["--knee", "off", "--fb", "off"]


def gaitfix(*args, stdout, preexec_fn=None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "gaitfix.cli", *map(str, args)], stdout=stdout,
                          stderr=subprocess.PIPE, text=True, timeout=300, preexec_fn=preexec_fn)


@pytest.fixture
def closed_pipe():
    """The write end of a pipe whose reader has gone (``gaitfix … | head -1`` once head has exited)."""
    read, write = os.pipe()
    os.close(read)
    yield write
    os.close(write)


@pytest.fixture
def full():
    with open("/dev/full", "w") as stream:
        yield stream


def _closed_stdout() -> None:
    os.close(1)


@pytest.mark.slow
@pytest.mark.parametrize("stdout, reason", [("closed_pipe", "Broken pipe"), ("full", "No space left on device"),
                                            ("closed", "Bad file descriptor")])
def test_report_to_a_stdout_that_fails_is_one_line_exit_2_and_keeps_its_json(request, tmp_path, stdout, reason):
    target = None if stdout == "closed" else request.getfixturevalue(stdout)
    result = gaitfix("report", WALK_4KMH, *ROBOT, "--json", tmp_path / "r.json", stdout=target,
                     preexec_fn=_closed_stdout if stdout == "closed" else None)
    assert (result.returncode, result.stderr) == (2, f"gaitfix: stdout: cannot write: {reason}\n")
    assert json.loads((tmp_path / "r.json").read_text())["pattern"] == WALK_4KMH.name  # the output is whole


@pytest.mark.slow
def test_compensate_to_a_closed_pipe_publishes_the_same_outputs(closed_pipe, tmp_path):
    args = ["compensate", WALK_4KMH, *ROBOT, *FAST]
    alone = gaitfix(*args, "-o", tmp_path / "a.csv", "--report", tmp_path / "a.json", stdout=subprocess.DEVNULL)
    assert alone.returncode == 0, alone.stderr
    result = gaitfix(*args, "-o", tmp_path / "b.csv", "--report", tmp_path / "b.json", stdout=closed_pipe)
    assert (result.returncode, result.stderr) == (2, "gaitfix: stdout: cannot write: Broken pipe\n")
    assert (tmp_path / "b.csv").read_bytes() == (tmp_path / "a.csv").read_bytes()
    assert json.loads((tmp_path / "b.json").read_text())["output"] == json.loads((tmp_path / "a.json").read_text())["output"]


def test_help_to_a_full_disk_is_one_line(full):
    result = gaitfix("--help", stdout=full)
    assert (result.returncode, result.stderr) == (2, "gaitfix: stdout: cannot write: No space left on device\n")


@pytest.mark.slow
def test_a_failed_check_keeps_its_exit_code_when_stdout_fails_too(closed_pipe):
    result = gaitfix("report", WALK_4KMH, *ROBOT, "--fail-above", "1", stdout=closed_pipe)
    assert result.returncode == 1
    assert result.stderr.splitlines() == [result.stderr.splitlines()[0]]
    assert "exceeds --fail-above 1 mm" in result.stderr


@pytest.mark.slow
def test_a_closed_descriptor_is_not_reused_for_an_output(tmp_path):
    """With stdout closed, the next file opened would get descriptor 1, and what a library prints there would land
    in it: gaitfix's main opens /dev/null on it first."""
    script = ("import os\n"
              "os.close(1)\n"
              "from gaitfix.cli.stdout import reopen_closed_fds\n"
              "reopen_closed_fds()\n"
              "fd = os.open(%r, os.O_WRONLY | os.O_CREAT)\n"
              "os.write(2, str(fd).encode())\n") % str(tmp_path / "output")
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60)
    assert result.returncode == 0 and int(result.stderr) > 2, result.stderr
