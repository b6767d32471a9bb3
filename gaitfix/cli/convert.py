"""``gaitfix convert``: CSV <-> MCAP."""

from __future__ import annotations

import click

from gaitfix.cli.common import no_visuals_option


@click.command()
@click.argument("source", type=click.Path(dir_okay=False))
@click.argument("target", type=click.Path(dir_okay=False))
@click.option("--robot", "robot_path", type=click.Path(dir_okay=False),
              help="Robot config TOML: an MCAP TARGET gets the visual channels for Foxglove (README, 'Foxglove').")
@no_visuals_option
def convert(source, target, robot_path, no_visuals):
    """Convert a pattern between CSV and MCAP (by extension), losslessly.

    Every column keeps its float64 bits, both ways. MCAP -> MCAP keeps the
    gaitfix metadata record (robot, options; version becomes this gaitfix's);
    CSV has no place for it, so MCAP -> CSV drops it, with a note on stderr.
    With --robot an MCAP TARGET also carries the 3D scene and plot channels
    (the robot's links by the legs' IK, ZMPs, support polygon, friction).
    Exit 2 on an unknown extension (checked before reading) or unreadable input.
    """
    from gaitfix.io import pattern_format, read_metadata, read_pattern
    from gaitfix.io.outputs import Use, check_outputs
    from gaitfix.visuals.channels import write_visual_pattern

    source_format, target_format = pattern_format(source), pattern_format(target)
    inputs = [Use("SOURCE", source)]
    if robot_path is not None:
        from gaitfix.cli.paths import robot_inputs

        inputs += robot_inputs(robot_path)
    check_outputs(inputs, [Use("TARGET", target)])
    robot = None
    if robot_path is not None:
        from gaitfix.model import load_robot

        robot = load_robot(robot_path)
    pattern = read_pattern(source)
    metadata = read_metadata(source) if source_format == ".mcap" else {}
    if target_format == ".csv":
        dropped = [key for key in metadata if key != "version"]
        if dropped:
            click.echo(f"note: {target}: CSV cannot hold the MCAP metadata ({', '.join(dropped)}); "
                       "not kept", err=True)
        metadata = {}
    write_visual_pattern(pattern, target, robot, metadata, not no_visuals)
