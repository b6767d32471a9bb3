"""The standard posture: the body upright at ``body_height``, the soles flat under the hips.

The posture every leg-solving start, the CoM input's offset and the generators' feet come back to
(docs/method.md, "Words"): the body frame at ``(0, 0, body_height)`` with zero roll, pitch and yaw,
each sole frame level on the ground at ``(hip_x, centre_y ± foot_spacing / 2, 0)``, the knees bent
the way :func:`~gaitfix.kinematics.ik.knee_bent_guess` bends them, solved by leg IK. Computed once
per :class:`~gaitfix.model.robot.Robot`.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from gaitfix.errors import ConfigError, UnreachableError
from gaitfix.kinematics.ik import LegIK, knee_bent_guess
from gaitfix.model.robot import STRAIGHT_LEG_HEIGHT_FRACTION, Robot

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
    """

    q: np.ndarray
    body_position: np.ndarray
    feet: dict[str, np.ndarray]
    com: np.ndarray
    knee_sign: dict[str, float]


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
    return StandardPosture(q=q, body_position=body, feet=feet, com=np.array(com), knee_sign=knee_sign)


def knee_bent_as_standard(robot, side: str, angles: np.ndarray) -> np.ndarray:
    """Per sample (N,), whether the knee of leg angles (N, 6) [rad] is bent to the standard posture's side
    (or straight)."""
    return angles[:, robot.legs[side].knee_index] * standard_posture(robot).knee_sign[side] >= 0.0


def solve_bent(ik: LegIK, target_in_body: pin.SE3, guess: np.ndarray, source: str, t: float, row: int) -> np.ndarray:
    """Leg angles [rad] (6,) that put ``ik``'s sole on ``target_in_body``, knee bent to the standard posture's side.

    Tries ``guess`` (warm start), then the standard posture's leg angles.

    Raises:
        UnreachableError: neither converges with the knee on that side; names ``source``,
            the time ``t`` [s], the 1-based ``row`` and how far the foot is out of reach.
    """
    leg, robot = ik.leg, ik.robot
    sign = standard_posture(robot).knee_sign[leg.side]
    solution = ik.solve(target_in_body, guess)
    if not solution.converged or solution.angles[leg.knee_index] * sign < 0:
        solution = ik.solve(target_in_body, standard_posture(robot).q[leg.idx_q])
    if not solution.converged or solution.angles[leg.knee_index] * sign < -1e-9:
        excess, length = ik.reach(target_in_body)
        raise UnreachableError(source, t, leg.side, max(excess, 0.0), solution.residual, row, length)
    return solution.angles
