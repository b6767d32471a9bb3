"""The standard posture: the body upright at ``body_height``, the soles flat under the hips.

The posture every leg-solving start, the CoM input's offset and the generators' feet come back to
(docs/method.md, "Words"): the body frame at ``(0, 0, body_height)`` with zero roll, pitch and yaw,
each sole frame level on the ground at ``(hip_x, centre_y ± foot_spacing / 2, 0)``, the knees bent
the way :func:`~gaitfix.kinematics.ik.knee_bent_guess` bends them, solved by leg IK. Computed once
per :class:`~gaitfix.model.robot.Robot`, with the legs' constants every stage takes from it: each hip
centre ``H`` in the root frame (:func:`~gaitfix.model.robot.hip_centre`, the body upright at the
origin's heading) and each ankle point ``A`` (the last leg joint's origin) in the sole frame.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from gaitfix.errors import ConfigError
from gaitfix.kinematics.ik import LegIK, knee_bent_guess
from gaitfix.model.robot import STRAIGHT_LEG_HEIGHT_FRACTION, Robot, hip_centre

_SOLVED: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


@dataclass(frozen=True)
class StandardPosture:
    """The standard posture: upright, knees bent, soles flat under the hips.

    Attributes:
        q: Configuration, shape (nq,).
        body_position: Root link origin in the world [m], shape (3,).
        feet: Sole frame origin per side in the world [m], shape (3,) each.
        com: Centre of mass in the world [m], shape (3,).
        knee_sign: +1 or -1, the sign of the knee angle when bent.
        hip_in_body: Side to the hip centre ``H`` in the root frame [m], shape (3,) (fixed there while
            the hip joints turn).
        ankle_in_sole: Side to the ankle point ``A``, the last leg joint's origin, in the sole frame [m],
            shape (3,) (fixed there).
        leg_length: Side to the thigh and shin's length ``|K − H| + |A − K|`` [m], ``K`` the knee's origin.
    """

    q: np.ndarray
    body_position: np.ndarray
    feet: dict[str, np.ndarray]
    com: np.ndarray
    knee_sign: dict[str, float]
    hip_in_body: dict[str, np.ndarray]
    ankle_in_sole: dict[str, np.ndarray]
    leg_length: dict[str, float]


def standard_posture(robot: Robot) -> StandardPosture:
    """The robot's standard posture, solved on first use and kept with the robot.

    Raises:
        ConfigError: A leg cannot reach it (names ``standard.body_height``).
    """
    posture = _SOLVED.get(robot)
    if posture is None:
        posture = _SOLVED[robot] = _solve(robot)
    return posture


def _solve(robot: Robot) -> StandardPosture:
    """The standard posture of docs/method.md: body upright at ``body_height``, soles flat under the hips."""
    config = robot.config
    hips = {side: robot.hip_position(side) for side in ("left", "right")}
    spacing = config.foot_spacing if config.foot_spacing is not None else abs(hips["left"][1] - hips["right"][1])
    height = config.body_height
    if height is None:
        height = STRAIGHT_LEG_HEIGHT_FRACTION * robot.straight_leg_height
    centre_y = 0.5 * (hips["left"][1] + hips["right"][1])
    body = np.array([0.0, 0.0, height])
    q = robot.nominal_q.copy()
    q[:3] = body
    feet, knee_sign = {}, {}
    for side, offset in (("left", 0.5 * spacing), ("right", -0.5 * spacing)):
        foot = np.array([hips[side][0], centre_y + offset, 0.0])
        target = pin.SE3(np.eye(3), foot - body)
        ik = LegIK(robot, side)
        solution = ik.solve(target, knee_bent_guess(robot, side))
        if not solution.converged:
            raise ConfigError(
                f"the standard posture is out of reach for the {side} leg (body_height {height:.4f} m, "
                f"foot spacing {spacing:.4f} m, IK residual {solution.residual:.2e}); "
                "lower [standard] body_height",
                str(config.source),
                "standard.body_height",
            )
        leg = robot.legs[side]
        q[leg.idx_q] = solution.angles
        feet[side] = foot
        knee_sign[side] = float(np.sign(solution.angles[leg.knee_index]) or 1.0)
    com = pin.centerOfMass(robot.model, robot.model.createData(), q)
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, q)
    hip_in_body, ankle_in_sole, leg_length = {}, {}, {}
    for side, leg in robot.legs.items():
        hip = hip_centre(robot, leg, data)
        hip_in_body[side] = hip - body  # the standard body is upright
        ankle_in_sole[side] = np.array(robot.model.frames[leg.sole_frame].placement.inverse().translation)
        knee, ankle = (data.oMi[leg.joint_ids[j]].translation for j in (leg.knee_index, -1))
        leg_length[side] = float(np.linalg.norm(knee - hip) + np.linalg.norm(ankle - knee))
    return StandardPosture(q=q, body_position=body, feet=feet, com=np.array(com), knee_sign=knee_sign,
                           hip_in_body=hip_in_body, ankle_in_sole=ankle_in_sole, leg_length=leg_length)
