"""click's usage errors (gaitfix/cli/common.py GaitfixGroup.main): one line on stderr naming the command, exit 2."""

from __future__ import annotations

import pytest
from click.testing import CliRunner
from robots import BIPED130, WALK_4KMH

from gaitfix.cli import cli

ROBOT = ["--robot", str(BIPED130)]

USAGE_ERRORS = {
    "output is a directory": (["compensate", WALK_4KMH, *ROBOT, "-o", "{tmp}"], "gaitfix compensate",
                              "Invalid value for '-o' / '--output': File '{tmp}' is a directory."),
    "missing option": (["compensate", WALK_4KMH, "-o", "{tmp}/o.csv"], "gaitfix compensate",
                       "Missing option '--robot'."),
    "bad choice": (["compensate", WALK_4KMH, *ROBOT, "-o", "{tmp}/o.csv", "--knee", "maybe"], "gaitfix compensate",
                   "Invalid value for '--knee': 'maybe' is not one of 'on', 'off'."),
    "out of range": (["compensate", WALK_4KMH, *ROBOT, "--out-dir", "{tmp}", "--jobs", "0"], "gaitfix compensate",
                     "Invalid value for '--jobs': 0 is not in the range x>=1."),
    "not a number": (["report", WALK_4KMH, *ROBOT, "--fail-above", "ten"], "gaitfix report",
                     "Invalid value for '--fail-above': 'ten' is not a number."),
    "missing argument": (["report", *ROBOT], "gaitfix report", "Missing argument 'PATTERN'."),
    "unknown option": (["report", WALK_4KMH, *ROBOT, "--jsn", "x.json"], "gaitfix report",
                       "No such option '--jsn'. Did you mean '--json'?"),
    "unknown command": (["compensat"], "gaitfix", "No such command 'compensat'."),
    "unknown group option": (["--verbose", "report"], "gaitfix", "No such option '--verbose'."),
    "nested command": (["generate", "walk", *ROBOT, "--steps", "2", "-o", "{tmp}/w.csv"], "gaitfix generate walk",
                       "Missing option '--speed'."),
    "directory as input": (["report", "{tmp}", *ROBOT], "gaitfix report",
                           "Invalid value for 'PATTERN': File '{tmp}' is a directory."),
}


@pytest.mark.parametrize("case", sorted(USAGE_ERRORS))
def test_every_usage_error_is_one_line_naming_the_command_and_exit_2(case, tmp_path):
    args, command, message = USAGE_ERRORS[case]
    args = [str(a).replace("{tmp}", str(tmp_path)) for a in args]
    result = CliRunner().invoke(cli, args, prog_name="gaitfix", catch_exceptions=False)
    assert result.exit_code == 2
    assert result.stdout == ""
    lines = result.stderr.splitlines()
    assert len(lines) == 1, result.stderr
    expected = f"{command}: {message.replace('{tmp}', str(tmp_path))}"
    assert lines[0].startswith(expected), lines[0]
    assert lines[0].endswith(f" Try '{command} --help' for help.")
    assert list(tmp_path.iterdir()) == []  # nothing written


def test_gaitfix_alone_still_prints_its_help():
    result = CliRunner().invoke(cli, [], prog_name="gaitfix")
    assert result.exit_code == 2 and "Commands:" in result.output and "compensate" in result.output


def test_help_and_version_exit_0():
    assert CliRunner().invoke(cli, ["report", "--help"], prog_name="gaitfix").exit_code == 0
    result = CliRunner().invoke(cli, ["--version"], prog_name="gaitfix")
    assert result.exit_code == 0 and result.stdout.startswith("gaitfix, version ")
