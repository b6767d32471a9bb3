"""``gaitfix replay``: check a pattern in MuJoCo physics."""

from __future__ import annotations

import click

from gaitfix.cli.common import no_visuals_option, robot_option, write_json
from gaitfix.errors import CheckFailed


@click.command()
@click.argument("pattern_path", metavar="PATTERN", type=click.Path(dir_okay=False))
@robot_option
@click.option("--json", "json_path", type=click.Path(dir_okay=False), help="Write the replay summary as JSON here.")
@click.option("--plots", "plots_dir", type=click.Path(file_okay=False),
              help="Write PNG plots (measured vs desired ZMP, contact forces and tilt) here.")
@click.option("--fail-on", "fail_on", multiple=True, metavar="CHECK",
              help="Exit 1 when: fall (the robot fell), slip[:MM] (a contact phase slipped more than MM mm, "
                   "default 5), zmp:MM (RMS of measured CoP vs desired ZMP above MM mm). Repeat or comma-separate.")
@click.option("--video", "video_path", type=click.Path(dir_okay=False), metavar="FILE.mp4",
              help="Film the replay (a stick figure, offscreen; needs pip install 'gaitfix[video]').")
@click.option("--stabilizer", is_flag=True,
              help="Close the loop: foot damping control on the ankles, foot force difference control in double "
                   "support (default: open loop).")
@click.option("--torque-feedforward/--no-torque-feedforward", default=None,
              help="Add the detailed model's joint torques to the position servos (open loop either way); "
                   "default on, or the config's [replay] torque_feedforward.")
@click.option("--effort-limits/--no-effort-limits", default=None,
              help="Clip each servo's torque at its URDF effort limit, as a real motor (default on, or the config's "
                   "[replay] effort_limits); --no-effort-limits: ideal servos.")
@click.option("--mcap", "mcap_path", type=click.Path(dir_okay=False), metavar="FILE.mcap",
              help="Write the pattern with the Foxglove channels and the measured centre of pressure here "
                   "(README, 'Foxglove').")
@no_visuals_option
def replay(pattern_path, robot_path, json_path, plots_dir, video_path, fail_on, stabilizer, torque_feedforward,
           effort_limits, mcap_path, no_visuals):
    """Replay PATTERN in MuJoCo (open loop unless --stabilizer) and measure what the robot does.

    Builds the robot from its URDF (one box per sole, free root, position
    servos on every joint; defaults in gaitfix.replay.settings), drives the
    joints along the pattern's joint trajectory and measures the centre of
    pressure from the contact forces, sole slip, body height and tilt.
    --json writes them per schemas/replay.schema.json.
    """
    import os
    from dataclasses import replace

    if video_path:  # before MuJoCo is imported: it picks its OpenGL back-end then
        os.environ.setdefault("MUJOCO_GL", "egl")
        try:
            import mujoco  # noqa: F401
        except Exception as error:  # a missing libEGL/OSMesa surfaces as ImportError, OSError, RuntimeError…
            from gaitfix.errors import InputError

            raise InputError(f"--video: MuJoCo cannot render offscreen with MUJOCO_GL={os.environ['MUJOCO_GL']} "
                             f"({error}); try MUJOCO_GL=osmesa, or replay without --video") from None
    from gaitfix.cli.paths import Use, check_outputs, given, plot_outputs, robot_inputs
    from gaitfix.io.atomic import publication
    from gaitfix.kinematics.com_input import load_pattern
    from gaitfix.model import load_robot
    from gaitfix.replay import replay as run_replay
    from gaitfix.replay import replay_settings
    from gaitfix.replay.checks import failures, format_summary, parse_checks
    from gaitfix.replay.plots import REPLAY_PLOTS

    checks = parse_checks(fail_on)
    check_outputs([Use("PATTERN", pattern_path), *robot_inputs(robot_path)],
                  [*given(("--json", json_path)), *plot_outputs("--plots", plots_dir, REPLAY_PLOTS),
                   *given(("--video", video_path)), *given(("--mcap", mcap_path))])
    if mcap_path is not None and not mcap_path.lower().endswith(".mcap"):
        from gaitfix.errors import InputError

        raise InputError(f"--mcap {mcap_path}: the file name must end in .mcap")
    robot = load_robot(robot_path)
    pattern = load_pattern(pattern_path, robot)
    settings = replace(replay_settings(robot), stabilizer=stabilizer)
    if torque_feedforward is not None:
        settings = replace(settings, torque_feedforward=torque_feedforward)
    if effort_limits is not None:
        settings = replace(settings, effort_limits=effort_limits)
    with publication():  # the video, the JSON and the plots: all of them or none
        result = run_replay(pattern, robot, settings, video=video_path)
        if json_path:
            from gaitfix.io.schema import validate

            validate(result.summary, "replay")
            write_json(json_path, result.summary)
        if plots_dir:
            from gaitfix.replay.plots import plot_replay

            plot_replay(result.replay, pattern, robot, plots_dir, result.model_zmp)
        if mcap_path:
            from gaitfix.visuals.channels import write_visual_pattern

            write_visual_pattern(pattern, mcap_path, robot, {"robot": robot.name, "replay": result.summary},
                                 not no_visuals, cop=result.replay.zmp)
    click.echo(format_summary(result.summary))
    failed = failures(result.summary, checks)
    if failed:
        raise CheckFailed("; ".join(failed))
