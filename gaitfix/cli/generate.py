"""``gaitfix generate walk|run``: gait patterns from approximate (knee-less) models."""

from __future__ import annotations

import click

from gaitfix.cli.common import GaitfixGroup, no_visuals_option, robot_option
from gaitfix.cli.types import FiniteFloat


class Stairs(click.ParamType):
    """``RISE[:TREAD]``: two finite numbers [m] (a usage error otherwise, exit 2); TREAD None when left out."""

    name = "RISE[:TREAD]"

    def convert(self, value, param, ctx) -> tuple[float, float | None]:
        if isinstance(value, tuple):
            return value
        parts = str(value).split(":")
        if len(parts) > 2:
            self.fail(f"{value!r} is not RISE[:TREAD] (two numbers in metres at most).", param, ctx)
        numbers = [FiniteFloat(unit="m").convert(part, param, ctx) for part in parts]
        return numbers[0], (numbers[1] if len(numbers) == 2 else None)


@click.group(cls=GaitfixGroup)
def generate():
    """Generate gait patterns from an approximate (knee-less) model."""


@generate.command()
@robot_option
@click.option("--speed", type=FiniteFloat(unit="km/h"), required=True, metavar="KMH", help="Walking speed [km/h].")
@click.option("--steps", type=int, required=True, metavar="N", help="Number of steps.")
@click.option("--dt", type=FiniteFloat(unit="s"), default=0.005, show_default=True, help="Sample period [s].")
@click.option("--step-time", type=FiniteFloat(unit="s"), metavar="S",
              help="Step time [s]; default: the cadence rule, shortened to the legs' reach.")
@click.option("--turn", type=FiniteFloat(unit="deg"), default=0.0, show_default=True, metavar="DEG",
              help="Heading change per step [deg], positive to the left (none on the first and last steps).")
@click.option("--stairs", type=Stairs(), metavar="RISE[:TREAD]",
              help="Climb (RISE > 0) or descend (RISE < 0) a stair [m] at every step but the last; TREAD [m] "
                   "defaults to the step length.")
@click.option("--slope", type=FiniteFloat(unit="deg"), default=0.0, show_default=True, metavar="DEG",
              help="Walk on a slope [deg] along +x (positive: up), the soles tilted with it.")
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False), help="Output pattern (.csv or .mcap).")
@no_visuals_option
def walk(robot_path, speed, steps, dt, step_time, turn, stairs, slope, output, no_visuals):
    """A walk, straight or turning, from the cart-table model with Kajita's preview control.

    Starts and ends standing in double support at the robot's standard
    posture; the desired ZMP is the cart-table model's own ZMP. On stairs or
    a slope the footprints lie on them and the CoM height follows the climb.
    """
    import math

    from gaitfix.generate.walk import generate_walk
    from gaitfix.model import load_robot
    from gaitfix.visuals.channels import write_visual_pattern

    _check_output(robot_path, output)
    robot = load_robot(robot_path)
    pattern = generate_walk(robot, speed_kmh=speed, steps=steps, dt=dt, step_time=step_time, turn=math.radians(turn),
                            stairs=stairs, slope=math.radians(slope))
    options = {"generator": "walk", "speed_kmh": speed, "steps": steps, "dt": dt}
    if step_time is not None:
        options["step_time"] = step_time  # only when given: default walks' metadata as before
    if turn:
        options["turn_deg"] = turn  # only when turning: straight walks' metadata as before
    if stairs is not None:
        options["stairs_rise"] = stairs[0]
        if stairs[1] is not None:
            options["stairs_tread"] = stairs[1]  # else the step length (the pattern's source says it)
    if slope:
        options["slope_deg"] = slope
    write_visual_pattern(pattern, output, robot, {"robot": robot.name, "options": options}, not no_visuals)
    click.echo(f"wrote {output}: {len(pattern)} samples, {pattern.duration:.3f} s")


@generate.command()
@robot_option
@click.option("--speed", type=FiniteFloat(unit="km/h"), required=True, metavar="KMH", help="Running speed [km/h].")
@click.option("--steps", type=int, required=True, metavar="N", help="Number of running steps (stance + flight).")
@click.option("--dt", type=FiniteFloat(unit="s"), default=0.005, show_default=True, help="Sample period [s].")
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False), help="Output pattern (.csv or .mcap).")
@no_visuals_option
def run(robot_path, speed, steps, dt, output, no_visuals):
    """A run with flight phases, from a point mass at the CoM (no knees).

    Starts and ends standing in double support at the robot's standard
    posture; the desired ZMP is the point mass's own ZMP, flights ballistic.
    """
    from gaitfix.generate.run import generate_run
    from gaitfix.model import load_robot
    from gaitfix.visuals.channels import write_visual_pattern

    _check_output(robot_path, output)
    robot = load_robot(robot_path)
    pattern = generate_run(robot, speed_kmh=speed, steps=steps, dt=dt)
    options = {"generator": "run", "speed_kmh": speed, "steps": steps, "dt": dt}
    write_visual_pattern(pattern, output, robot, {"robot": robot.name, "options": options}, not no_visuals)
    click.echo(f"wrote {output}: {len(pattern)} samples, {pattern.duration:.3f} s")


def _check_output(robot_path: str, output: str) -> None:
    """Refuse an -o that is the robot config, its URDF or a mesh (before any work)."""
    from gaitfix.cli.paths import Use, check_outputs, robot_inputs

    check_outputs(robot_inputs(robot_path), [Use("-o", output)])
