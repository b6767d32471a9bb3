"""The ``gaitfix`` command line: a thin layer over the Python API, one module per command.

Each command parses its options and calls one function of the API. Heavy
modules (Pinocchio, MuJoCo, matplotlib) are imported inside the commands so
that ``gaitfix --help`` starts instantly. Known errors (:class:`~gaitfix.errors.GaitfixError`)
become one line on stderr and their exit code; anything else is a bug:
traceback and exit code 4.
"""

from __future__ import annotations

import click

from gaitfix import __version__
from gaitfix.cli.common import GaitfixGroup
from gaitfix.cli.compensate import compensate
from gaitfix.cli.convert import convert
from gaitfix.cli.diff import diff
from gaitfix.cli.generate import generate
from gaitfix.cli.identify import identify
from gaitfix.cli.init_robot import init_robot
from gaitfix.cli.replay import replay
from gaitfix.cli.report import report


@click.group(cls=GaitfixGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="gaitfix")
def cli():
    """Dynamics error compensation for humanoid gait patterns (Takenaka et al., IROS 2009).

    Patterns are CSV or MCAP files (chosen by extension). Exit codes: 0 done,
    1 a requested check failed, 2 bad input, 3 compensation diverged,
    4 internal error, 128 + N stopped by signal N (130 Ctrl-C, 143 SIGTERM).
    """


for command in (report, generate, convert, diff, identify, compensate, replay, init_robot):
    cli.add_command(command)


def main() -> None:
    """Console-script entry point: SIGINT, SIGTERM and SIGHUP unwind the command (:mod:`gaitfix.signals`);
    a closed standard descriptor is opened on /dev/null (:func:`gaitfix.cli.stdout.reopen_closed_fds`)."""
    from gaitfix.cli.stdout import reopen_closed_fds
    from gaitfix.signals import raise_on_signals

    reopen_closed_fds()
    raise_on_signals()
    cli.main(prog_name="gaitfix")

