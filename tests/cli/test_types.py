"""Non-finite and absurd option values, over every float option of every command: exit 2, one line.

Main took ``nan`` and ``inf`` for any float option: ``report --fail-above nan``
passed a 145 mm walk (a CI gate that cannot fail), ``generate walk --speed inf``
was exit 4, ``--dt 5e-12`` asked 4.37 TiB. The options are found by walking
the command tree, so a float option added later is covered (and must use
:class:`~gaitfix.cli.types.FiniteFloat`).
"""

from __future__ import annotations

from pathlib import Path

import click
import pytest
from click.testing import CliRunner

from gaitfix.cli import cli
from gaitfix.cli.types import FiniteFloat

ROOT = Path(__file__).parents[2]
ROBOT = ROOT / "samples" / "robots" / "biped130" / "biped130.toml"
WALK = ROOT / "samples" / "patterns" / "biped130_walk_4kmh.csv"

VALID_ARGS = {
    "report": [WALK, "--robot", ROBOT],
    "generate walk": ["--robot", ROBOT, "--speed", "2", "--steps", "4", "-o", "{tmp}/out.csv"],
    "generate run": ["--robot", ROBOT, "--speed", "6", "--steps", "4", "-o", "{tmp}/out.csv"],
    "diff": [WALK, WALK],
    "compensate": [WALK, "--robot", ROBOT, "-o", "{tmp}/out.csv"],
    "convert": [WALK, "{tmp}/out.mcap"],
    "replay": [WALK, "--robot", ROBOT],
    "identify": ["--robot", ROBOT],
    "init-robot": [ROOT / "samples" / "robots" / "biped130" / "biped130.urdf", "-o", "{tmp}/r.toml"],
}
"""Arguments each command runs with (the option under test is added to them)."""


def _commands(group: click.Group = cli, prefix: str = ""):
    for name, command in sorted(group.commands.items()):
        path = f"{prefix}{name}"
        if isinstance(command, click.Group):
            yield from _commands(command, path + " ")
        else:
            yield path, command


FLOAT_OPTIONS = [(path, max(param.opts, key=len)) for path, command in _commands() for param in command.params
                 if isinstance(param.type, (click.types.FloatParamType, FiniteFloat))]


def test_every_float_option_is_a_finite_float():
    plain = [(path, max(param.opts, key=len)) for path, command in _commands() for param in command.params
             if isinstance(param.type, click.types.FloatParamType)]
    assert not plain, f"float options of click's own type (nan and inf pass): {plain}"
    assert len(FLOAT_OPTIONS) >= 10, FLOAT_OPTIONS
    assert set(VALID_ARGS) >= {path for path, _ in _commands()}


@pytest.mark.parametrize("value", ["nan", "inf", "-inf", "1e999", "NaN", "-Infinity"])
@pytest.mark.parametrize("command, option", FLOAT_OPTIONS)
def test_a_non_finite_float_option_is_one_line_exit_2(tmp_path, command, option, value):
    args = [str(a).format(tmp=tmp_path) for a in VALID_ARGS[command]]
    result = CliRunner().invoke(cli, [*command.split(), *args, f"{option}={value}"], prog_name="gaitfix")
    assert result.exit_code == 2, (result.output, result.exception)
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(
        f"gaitfix {command}: Invalid value for '{option}': {value!r} is not a finite number; give a finite number"
    ), result.stderr
    assert not list(tmp_path.iterdir())  # nothing written


def test_fail_above_nan_cannot_pass_a_walk():
    """The CI gate of the issue: --fail-above nan on a 145 mm walk exited 0."""
    result = CliRunner().invoke(cli, ["report", str(WALK), "--robot", str(ROBOT), "--fail-above", "nan"], prog_name="gaitfix")
    assert result.exit_code == 2
    assert result.stderr == ("gaitfix report: Invalid value for '--fail-above': 'nan' is not a finite number; "
                             "give a finite number [mm]. Try 'gaitfix report --help' for help.\n")


_ABSURD = [
    (["--speed", "1e300"], "speed 1e+300 km/h is faster than any legged robot (at most 100 km/h)"),
    (["--speed", "2", "--dt", "5e-12"], "dt: time step 5e-12 s is outside [0.0001, 0.1] s (10 Hz to 10 kHz)"),
    (["--speed", "2", "--dt", "5e-303"], "dt: time step 5e-303 s is outside [0.0001, 0.1] s"),
    (["--speed", "2", "--dt", "0.5"], "dt: time step 0.5 s is outside [0.0001, 0.1] s"),
    (["--speed", "2", "--steps", "1000000000"], "is more than 1000000 samples; generate fewer steps"),
]


@pytest.mark.parametrize("kind, args, words", [("walk", *case) for case in _ABSURD]
                         + [("run", *case) for case in _ABSURD]
                         + [("walk", ["--speed", "2", "--step-time", "1e300"], "step_time 1e+300 s is longer than 10 s")])
def test_absurd_finite_generator_options_are_one_line_exit_2(tmp_path, kind, args, words):
    """Finite but absurd: main allocated from them (4.37 TiB for dt = 5e-12) or overflowed (exit 4)."""
    steps = [] if "--steps" in args else ["--steps", "4"]
    result = CliRunner().invoke(cli, ["generate", kind, "--robot", str(ROBOT), *args, *steps,
                                      "-o", str(tmp_path / "out.csv")])
    assert result.exit_code == 2, (result.output, result.exception)
    assert len(result.stderr.splitlines()) == 1 and result.stderr.startswith(f"gaitfix: generate {kind}: ")
    assert words in result.stderr
