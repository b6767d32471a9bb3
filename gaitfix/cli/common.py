"""What every command shares: the error-mapping group, the --robot option, JSON output."""

from __future__ import annotations

import json
import sys
import traceback

import click

from gaitfix import signals
from gaitfix.cli.stdout import GuardedStdout, stdout_error
from gaitfix.errors import GaitfixError

INTERNAL_ERROR = 4


class GaitfixGroup(click.Group):
    """A click group mapping gaitfix's exceptions to one line on stderr and an exit code.

    :class:`GaitfixError`: its message and exit code; a signal (:mod:`gaitfix.signals`; Ctrl-C):
    ``interrupted (SIGINT)`` and 128 + the signal, after the stack unwound (temporaries removed);
    a usage error of click: one line ``gaitfix CMD: MESSAGE Try 'gaitfix CMD --help' for help.``,
    exit 2; a stdout that could not be written (closed pipe, full disk): ``stdout: cannot write:
    REASON`` after the command, exit 2, its outputs kept; anything else: a bug, traceback, exit 4.
    """

    def invoke(self, ctx: click.Context):
        try:
            from gaitfix.allocator import reuse_freed_arrays

            reuse_freed_arrays()  # the batched numpy passes reuse freed arrays (docs/performance.md)
            super().invoke(ctx)
        except (click.exceptions.ClickException, click.exceptions.Exit, click.exceptions.Abort):
            raise
        except GaitfixError as error:
            click.echo(f"gaitfix: {error}", err=True)
            ctx.exit(error.exit_code)
        except KeyboardInterrupt as error:  # SIGINT, SIGTERM, SIGHUP: the stack has unwound
            ctx.exit(_interrupted(error))
        except Exception:
            click.echo("gaitfix: internal error (a bug; please report it with this traceback):", err=True)
            traceback.print_exc()
            ctx.exit(INTERNAL_ERROR)
        # None: a command's return value is not an exit code (main)

    def main(self, args=None, prog_name=None, complete_var=None, standalone_mode=True, **extra):
        """click's main, every failure in one line (see the class); exits unless ``standalone_mode`` is False."""
        if not standalone_mode:
            return super().main(args, prog_name, complete_var, standalone_mode, **extra)
        original = sys.stdout
        guarded = sys.stdout = GuardedStdout(original)  # original None: stdout was closed at the start
        try:
            code = self._exit_code(args, prog_name, complete_var, **extra)
            error = stdout_error(guarded)
            if error is not None and code == 0:
                click.echo(f"gaitfix: {error}", err=True)
                code = error.exit_code
        finally:
            sys.stdout = original
        sys.exit(code)

    def _exit_code(self, args, prog_name, complete_var, **extra) -> int:
        """Run click's main without its standalone handling; the exit code, each failure printed in one line."""
        try:
            return super().main(args, prog_name, complete_var, standalone_mode=False, **extra) or 0
        except click.exceptions.NoArgsIsHelpError as error:  # bare `gaitfix`: the help, as click prints it
            error.show()
            return error.exit_code
        except click.exceptions.UsageError as error:
            click.echo(usage_line(error), err=True)
            return error.exit_code
        except click.exceptions.ClickException as error:
            click.echo(f"gaitfix: {error.format_message()}", err=True)
            return error.exit_code
        except click.exceptions.Abort as error:  # click's own turn of a KeyboardInterrupt outside a command
            if isinstance(error.__cause__, KeyboardInterrupt):
                return _interrupted(error.__cause__)
            click.echo("gaitfix: aborted", err=True)
            return 1
        except KeyboardInterrupt as error:
            return _interrupted(error)


def _interrupted(error: KeyboardInterrupt) -> int:
    """Say ``gaitfix: interrupted (SIGTERM)``; the exit code, 128 + the signal."""
    click.echo(f"gaitfix: {signals.message(error)}", err=True)
    return signals.exit_code(error)


def usage_line(error: click.exceptions.UsageError) -> str:
    """click's usage error in one line: ``gaitfix CMD: MESSAGE Try 'gaitfix CMD --help' for help.``"""
    message = " ".join(line.strip() for line in error.format_message().splitlines() if line.strip())
    if error.ctx is None:
        return f"gaitfix: {message}"
    ctx, hint = error.ctx, ""
    if ctx.command.get_help_option(ctx) is not None:
        hint = f" Try '{ctx.command_path} {max(ctx.command.get_help_option_names(ctx), key=len)}' for help."
    return f"{ctx.command_path}: {message}{hint}"


no_visuals_option = click.option(
    "--no-visuals", "no_visuals", is_flag=True,
    help="MCAP output: leave out the 3D scene and plot channels for Foxglove (the robot's links, ZMPs, support "
         "polygon, friction, metrics; README, 'Foxglove'): a smaller file, written faster.")

robot_option = click.option(
    "--robot",
    "robot_path",
    required=True,
    type=click.Path(dir_okay=False),
    help="Robot config TOML (see robot-config.md).",
)


def given_options() -> dict:
    """The running command's parameters as a user reads them: ``--flag`` (or argument metavar) to value.

    Parameters left unset (None) are omitted; defaults are kept, since they shaped the result.
    """
    ctx = click.get_current_context()
    out = {}
    for param in ctx.command.params:
        value = ctx.params.get(param.name)
        if value is not None:
            name = max(param.opts, key=len) if isinstance(param, click.Option) else param.human_readable_name
            out[name] = value
    return out


def write_json(path: str, obj: dict) -> None:
    """Write ``obj`` as indented JSON to ``path`` atomically (its folder created), joining the command's
    publication (:func:`gaitfix.io.atomic.publication`).

    NaN and infinities are refused (``allow_nan=False``: not JSON): a ValueError, a bug of whoever let one
    through, and no file, not half of one.

    Raises:
        InputError: ``PATH: cannot write: <reason>``.
    """
    from gaitfix.io.atomic import atomic_write

    with atomic_write(path) as f:
        json.dump(obj, f, indent=2, allow_nan=False)
        f.write("\n")
