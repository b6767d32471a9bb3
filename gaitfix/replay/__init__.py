"""Replaying gait patterns in MuJoCo: does the robot walk, and where is its real ZMP?

The robot's URDF becomes a MuJoCo scene (:mod:`~gaitfix.replay.scene`: free
root, one box per sole, ground plane, position servos on every joint), the
pattern's joint trajectory drives the servos open loop
(:mod:`~gaitfix.replay.simulate`, with the detailed model's torques fed
forward, :mod:`~gaitfix.dynamics.joint_torques`; optionally a stabilizer,
:mod:`~gaitfix.replay.stabilizer`; optionally filmed, :mod:`~gaitfix.replay.video`),
and the centre of pressure measured from
the contact forces (:mod:`~gaitfix.replay.contact`), slip, body height and
tilt are summarised as docs/gait-pattern.md, "Replay JSON"
(:mod:`~gaitfix.replay.metrics`). Defaults: :mod:`~gaitfix.replay.settings`.
This package imports MuJoCo; ``import gaitfix`` does not import it::

    from gaitfix.replay import replay
    result = replay(pattern, robot)
    result.summary["zmp_tracking"]["median_mm"]
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from gaitfix.dynamics.centroidal import evaluate
from gaitfix.kinematics.trajectory import joint_trajectory
from gaitfix.replay.metrics import summarize
from gaitfix.replay.settings import ReplaySettings, replay_settings
from gaitfix.replay.simulate import Replay, simulate

__all__ = ["ReplayResult", "ReplaySettings", "Replay", "replay", "replay_settings", "simulate"]


@dataclass(frozen=True)
class ReplayResult:
    """A replay and its summary.

    Attributes:
        replay: The per-sample measurements.
        summary: The JSON object (``schemas/replay.schema.json``).
        model_zmp: The detailed model's ZMP of the pattern [m], shape (N, 2).
    """

    replay: Replay
    summary: dict
    model_zmp: np.ndarray


def replay(pattern, robot, settings: ReplaySettings | None = None, video=None) -> ReplayResult:
    """Replay ``pattern`` on ``robot`` in MuJoCo and summarise it; ``video``: an MP4 path to film it
    (:mod:`~gaitfix.replay.video`).

    Raises:
        UnreachableError, PatternError: the pattern's joint trajectory cannot be built.
        InputError, GaitfixError: the video cannot be made (path, imageio-ffmpeg, OpenGL).
    """

    started = time.perf_counter()
    q = joint_trajectory(robot, pattern)
    model_zmp = pattern.zmp[:, :2] + evaluate(robot, pattern, q).zmp_error
    recorder = scene = None
    if video is not None:
        from gaitfix.replay.scene import build_scene
        from gaitfix.replay.video import VideoRecorder

        settings = settings or replay_settings(robot)
        scene = build_scene(robot, settings, visuals=True, pattern=pattern)
        recorder = VideoRecorder(scene.model, video, scene.root_body)
    result = simulate(robot, pattern, settings, q=q, scene=scene, recorder=recorder)
    if recorder is not None:
        recorder.close()
    summary = summarize(result, pattern, robot, model_zmp)
    summary["wall_s"] = round(time.perf_counter() - started, 3)
    return ReplayResult(result, summary, model_zmp)
