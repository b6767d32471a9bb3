"""The ``gaitfix`` command line: a thin layer over the Python API.

Each command parses its options and calls one function of the API. Heavy
modules (Pinocchio, MuJoCo, matplotlib) are imported inside the commands so
that ``gaitfix --help`` starts instantly. Known errors (:class:`GaitfixError`)
become one line on stderr and their exit code; anything else is a bug:
traceback and exit code 4.
"""

from __future__ import annotations

import json
import sys
import traceback

import click

from gaitfix import __version__
from gaitfix.errors import CheckFailed, GaitfixError

INTERNAL_ERROR = 4


class GaitfixGroup(click.Group):
    """A click group mapping gaitfix's exceptions to one line on stderr and an exit code."""

    def invoke(self, ctx: click.Context):
        try:
            return super().invoke(ctx)
        except (click.exceptions.ClickException, click.exceptions.Exit, click.exceptions.Abort):
            raise
        except GaitfixError as error:
            click.echo(f"gaitfix: {error}", err=True)
            ctx.exit(error.exit_code)
        except Exception:
            click.echo("gaitfix: internal error (a bug; please report it with this traceback):", err=True)
            traceback.print_exc()
            ctx.exit(INTERNAL_ERROR)


robot_option = click.option(
    "--robot",
    "robot_path",
    required=True,
    type=click.Path(dir_okay=False),
    help="Robot config TOML (see robot-config.md).",
)


@click.group(cls=GaitfixGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="gaitfix")
def cli():
    """Dynamics error compensation for humanoid gait patterns (Takenaka et al., IROS 2009).

    Patterns are CSV or MCAP files (chosen by extension). Exit codes: 0 done,
    1 a requested check failed, 2 bad input, 3 compensation diverged,
    4 internal error.
    """


def _write_json(path: str, obj: dict) -> None:
    from pathlib import Path

    from gaitfix.errors import InputError
    from gaitfix.io.atomic import atomic_write

    try:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        with atomic_write(path) as f:
            json.dump(obj, f, indent=2)
            f.write("\n")
    except OSError as error:
        raise InputError(f"{path}: cannot write: {error.strerror or error}") from None


@cli.command()
@click.argument("pattern_path", metavar="PATTERN", type=click.Path(dir_okay=False))
@robot_option
@click.option("--json", "json_path", type=click.Path(dir_okay=False), help="Write the report as JSON here.")
@click.option("--fail-above", type=float, metavar="MM", help="Exit 1 when the max ZMP error exceeds MM millimetres.")
@click.option(
    "--min-force",
    type=float,
    default=0.1,
    show_default=True,
    metavar="FRACTION",
    help="Consider only samples whose detailed-model F_z exceeds this fraction of the weight.",
)
def report(pattern_path, robot_path, json_path, fail_above, min_force):
    """Measure how well the robot's URDF model follows PATTERN.

    Prints the equivalent ZMP error (max, RMS), friction use, support
    polygon margins, ZMP shift, flight consistency and joint-limit
    violations; --json writes them per schemas/report.schema.json.
    """
    from gaitfix.io import read_pattern
    from gaitfix.reporting import report as measure
    from gaitfix.reporting.table import format_report
    from gaitfix.robot import load_robot

    robot = load_robot(robot_path)
    pattern = read_pattern(pattern_path)
    result = measure(pattern, robot, min_force=min_force)
    if json_path:
        from gaitfix.io.schema import validate

        validate(result.summary, "report")
        _write_json(json_path, result.summary)
    click.echo(format_report(result.summary))
    if fail_above is not None and result.max_error_mm > fail_above:
        raise CheckFailed(f"max ZMP error {result.max_error_mm:.2f} mm exceeds --fail-above {fail_above:g} mm")


@cli.group(cls=GaitfixGroup)
def generate():
    """Generate gait patterns from an approximate (knee-less) model."""


@generate.command()
@robot_option
@click.option("--speed", type=float, required=True, metavar="KMH", help="Walking speed [km/h].")
@click.option("--steps", type=int, required=True, metavar="N", help="Number of steps.")
@click.option("--dt", type=float, default=0.005, show_default=True, help="Sample period [s].")
@click.option("--turn", type=float, default=0.0, show_default=True, metavar="DEG",
              help="Heading change per step [deg], positive to the left (none on the first and last steps).")
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False), help="Output pattern (.csv or .mcap).")
def walk(robot_path, speed, steps, dt, turn, output):
    """A walk, straight or turning, from the cart-table model with Kajita's preview control.

    Starts and ends standing in double support at the robot's standard
    posture; the desired ZMP is the cart-table model's own ZMP.
    """
    import math

    from gaitfix.generate.walk import generate_walk
    from gaitfix.io import write_pattern
    from gaitfix.robot import load_robot

    robot = load_robot(robot_path)
    pattern = generate_walk(robot, speed_kmh=speed, steps=steps, dt=dt, turn=math.radians(turn))
    options = {"generator": "walk", "speed_kmh": speed, "steps": steps, "dt": dt}
    if turn:
        options["turn_deg"] = turn  # only when turning: straight walks' metadata as before
    write_pattern(pattern, output, metadata={"robot": robot.name, "options": options})
    click.echo(f"wrote {output}: {len(pattern)} samples, {pattern.duration:.3f} s")


@generate.command()
@robot_option
@click.option("--speed", type=float, required=True, metavar="KMH", help="Running speed [km/h].")
@click.option("--steps", type=int, required=True, metavar="N", help="Number of running steps (stance + flight).")
@click.option("--dt", type=float, default=0.005, show_default=True, help="Sample period [s].")
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False), help="Output pattern (.csv or .mcap).")
def run(robot_path, speed, steps, dt, output):
    """A run with flight phases, from a point mass at the CoM (no knees).

    Starts and ends standing in double support at the robot's standard
    posture; the desired ZMP is the point mass's own ZMP, flights ballistic.
    """
    from gaitfix.generate.run import generate_run
    from gaitfix.io import write_pattern
    from gaitfix.robot import load_robot

    robot = load_robot(robot_path)
    pattern = generate_run(robot, speed_kmh=speed, steps=steps, dt=dt)
    options = {"generator": "run", "speed_kmh": speed, "steps": steps, "dt": dt}
    write_pattern(pattern, output, metadata={"robot": robot.name, "options": options})
    click.echo(f"wrote {output}: {len(pattern)} samples, {pattern.duration:.3f} s")


@cli.command()
@click.argument("source", type=click.Path(dir_okay=False))
@click.argument("target", type=click.Path(dir_okay=False))
def convert(source, target):
    """Convert a pattern between CSV and MCAP (by extension), losslessly."""
    from gaitfix.io import read_pattern, write_pattern

    write_pattern(read_pattern(source), target)


@cli.command()
@robot_option
def identify(robot_path):
    """Print the compensation models' parameters (pendulum and flywheel, per plane).

    Identified from the URDF at the standard posture unless the robot
    config's [compensation.sagittal] / [compensation.lateral] sets them.
    """
    from gaitfix.compensation.identify import format_models
    from gaitfix.compensation.identify import identify as identify_models
    from gaitfix.robot import load_robot

    click.echo(format_models(identify_models(load_robot(robot_path))))


@cli.command()
@click.argument("inputs", metavar="INPUT...", nargs=-1, required=True, type=click.Path(dir_okay=False))
@robot_option
@click.option("-o", "--output", type=click.Path(dir_okay=False),
              help="Output pattern (one INPUT); its extension picks the format.")
@click.option("--out-dir", type=click.Path(file_okay=False), help="Folder for the outputs (keeping the input names).")
@click.option("--report", "report_path", type=click.Path(dir_okay=False),
              help="Write every stage's report as JSON here (one INPUT).")
@click.option("--joints", is_flag=True, help="Add a q_<joint> column for every actuated joint.")
@click.option("--plots", "plots_dir", type=click.Path(file_okay=False),
              help="Write PNG plots (error per stage, model states, moment and force, ZMP from above) here.")
@click.option("--knee", type=click.Choice(["on", "off"]), default="on", show_default=True,
              help="Knee bending compensation before FF (Sec. V).")
@click.option("--ff", type=click.Choice(["ff1", "ff2", "ff3", "off"]), default="ff3", show_default=True,
              help="Feedforward variant (Takenaka 2009, Sec. IV A-C).")
@click.option("--fb", type=click.Choice(["on", "off"]), default="on", show_default=True,
              help="Feedback stage (Sec. IV E).")
@click.option("--refine", is_flag=True,
              help="Offline: non-causal passes on the residual that also give back ZMP shift.")
def compensate(inputs, robot_path, output, out_dir, report_path, joints, plots_dir, knee, ff, fb, refine):
    """Compensate gait patterns for the dynamics error of the robot's URDF model.

    Runs the knee compensation, FF (default FF-3, with friction and
    support-polygon limits), then FB,
    and writes the modified pattern: zmp_x/zmp_y hold the modified desired
    ZMP, zmp0_* the input's, plus mdfd_*, pend_*, wheel_* columns. Prints the
    before/after table. Exit 3 when a compensation model diverges (no pattern
    is written; --report still is, up to that time).
    """
    from pathlib import Path

    from gaitfix.errors import DivergenceError, InputError

    if (output is None) == (out_dir is None):
        raise InputError("give either -o OUTPUT (one input) or --out-dir DIR")
    if output is not None and len(inputs) > 1:
        raise InputError(f"-o takes one input, got {len(inputs)}; use --out-dir for several")
    if report_path is not None and len(inputs) > 1:
        raise InputError("--report takes one input; use one command per input")
    from gaitfix.compensation.pipeline import compensate as run_compensation
    from gaitfix.compensation.pipeline import output_pattern
    from gaitfix.io import read_pattern, write_pattern
    from gaitfix.reporting.table import format_stages
    from gaitfix.robot import load_robot

    robot = load_robot(robot_path)
    for source in inputs:
        pattern = read_pattern(source)
        target = Path(output) if output else Path(out_dir) / Path(source).name
        try:
            result = run_compensation(pattern, robot, ff=ff, fb=fb == "on", refine=refine, knee=knee == "on")
        except DivergenceError as error:
            if report_path and getattr(error, "summary", None):
                _write_json(report_path, error.summary)
            if plots_dir and getattr(error, "result", None):
                _plot(error.result, robot, plots_dir, source, len(inputs))
            raise
        target.parent.mkdir(parents=True, exist_ok=True)
        write_pattern(output_pattern(result, robot, joints=joints), target,
                      metadata={"robot": robot.name, "options": result.options, "padded_s": result.padded_s})
        if report_path:
            _write_json(report_path, result.summary())
        if plots_dir:
            _plot(result, robot, plots_dir, source, len(inputs))
        click.echo(f"{source} -> {target}")
        click.echo(format_stages(result.summary()))


def _plot(result, robot, plots_dir: str, source: str, count: int) -> None:
    """Plots of one compensation; in a sub-folder per input when there are several."""
    from pathlib import Path

    from gaitfix.reporting.plots import plot_compensation

    folder = Path(plots_dir) / Path(source).stem if count > 1 else Path(plots_dir)
    plot_compensation(result, robot, folder)


@cli.command()
@click.argument("pattern_path", metavar="PATTERN", type=click.Path(dir_okay=False))
@robot_option
@click.option("--json", "json_path", type=click.Path(dir_okay=False), help="Write the replay summary as JSON here.")
@click.option("--plots", "plots_dir", type=click.Path(file_okay=False),
              help="Write PNG plots (measured vs desired ZMP, contact forces and tilt) here.")
@click.option("--fail-on", "fail_on", multiple=True, metavar="CHECK",
              help="Exit 1 when: fall (the robot fell), slip[:MM] (a contact phase slipped more than MM mm, "
                   "default 5), zmp:MM (RMS of measured CoP vs desired ZMP above MM mm). Repeat or comma-separate.")
@click.option("--stabilizer", is_flag=True,
              help="Close the loop: foot damping control on the ankles (default: open loop).")
@click.option("--torque-feedforward", is_flag=True,
              help="Add the detailed model's joint torques to the position servos.")
def replay(pattern_path, robot_path, json_path, plots_dir, fail_on, stabilizer, torque_feedforward):
    """Replay PATTERN in MuJoCo (open loop unless --stabilizer) and measure what the robot does.

    Builds the robot from its URDF (one box per sole, free root, position
    servos on every joint; defaults in gaitfix.replay.settings), drives the
    joints along the pattern's joint trajectory and measures the centre of
    pressure from the contact forces, sole slip, body height and tilt.
    --json writes them per schemas/replay.schema.json.
    """
    from dataclasses import replace

    from gaitfix.io import read_pattern
    from gaitfix.replay import replay as run_replay, replay_settings
    from gaitfix.replay.checks import failures, format_summary, parse_checks
    from gaitfix.robot import load_robot

    checks = parse_checks(fail_on)
    robot = load_robot(robot_path)
    pattern = read_pattern(pattern_path)
    settings = replace(replay_settings(robot), stabilizer=stabilizer, torque_feedforward=torque_feedforward)
    result = run_replay(pattern, robot, settings)
    if json_path:
        from gaitfix.io.schema import validate

        validate(result.summary, "replay")
        _write_json(json_path, result.summary)
    if plots_dir:
        from gaitfix.replay.plots import plot_replay

        plot_replay(result.replay, pattern, robot, plots_dir, result.model_zmp)
    click.echo(format_summary(result.summary))
    failed = failures(result.summary, checks)
    if failed:
        raise CheckFailed("; ".join(failed))


def main() -> None:
    """Console-script entry point."""
    sys.exit(cli.main(prog_name="gaitfix"))


if __name__ == "__main__":
    main()
