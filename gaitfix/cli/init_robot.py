"""``gaitfix init-robot``: write a robot config guessed from a URDF."""

from __future__ import annotations

import click


@click.command("init-robot")
@click.argument("urdf", type=click.Path(dir_okay=False))
@click.option("-o", "--output", "output", required=True, type=click.Path(dir_okay=False),
              help="The robot config TOML to write (paths in it are relative to it).")
@click.option("--force", is_flag=True, help="Replace OUTPUT if it exists.")
def init_robot(urdf, output, force):
    """Write a robot config for URDF, found from the URDF alone.

    Finds the two 6-joint legs (left and right from the names, else from y),
    the knees, the sole frames (a link named *sole*, else the foot's lowest
    point under the ankle) and the sole rectangles (the largest rectangle in
    the foot's collision footprint: boxes, cylinders, spheres, meshes), and
    writes them with a comment on every guess; lines marked CHECK need a look.
    The config is loaded (names, knees, standard posture) before it is written.
    """
    from gaitfix.cli.paths import Use, check_outputs, urdf_inputs
    from gaitfix.init_robot.config_writer import write_config

    check_outputs(urdf_inputs(urdf, "URDF", "URDF's mesh"), [Use("-o", output)])
    guess = write_config(urdf, output, force=force)
    click.echo(f"wrote {output}\n{guess.summary()}")
    for warning in guess.warnings:
        click.echo(f"check: {warning}", err=True)
