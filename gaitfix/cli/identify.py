"""``gaitfix identify``: the compensation models' parameters."""

from __future__ import annotations

import click

from gaitfix.cli.common import robot_option


@click.command()
@robot_option
def identify(robot_path):
    """Print the compensation models' parameters (pendulum and flywheel, per plane).

    Identified from the URDF at the standard posture unless the robot
    config's [compensation.sagittal] / [compensation.lateral] sets them.
    """
    from gaitfix.compensation.identify import format_models
    from gaitfix.compensation.identify import identify as identify_models
    from gaitfix.model import load_robot

    click.echo(format_models(identify_models(load_robot(robot_path))))
