"""Joint trajectory of the detailed model for a whole gait pattern.

Per sample ``k`` the configuration ``q_k`` (nq,) is: the root at the
pattern's body pose, non-leg joints at their ``q_<joint>`` column or the
config's nominal posture, and each leg solved by :class:`~gaitfix.robot.ik.LegIK`
so that its sole frame reaches the pattern's foot pose, warm-started from
sample ``k − 1`` (the first sample from the standard posture).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from gaitfix.errors import PatternError
from gaitfix.pattern import GaitPattern
from gaitfix.robot.ik import LegIK


def poses_to_se3(position: np.ndarray, rpy: np.ndarray) -> list[pin.SE3]:
    """World poses from positions (N, 3) [m] and roll-pitch-yaw (N, 3) [rad]."""
    return [pin.SE3(pin.rpy.rpyToMatrix(r), p) for p, r in zip(position, rpy)]


def base_configuration(position: np.ndarray, rpy: np.ndarray) -> np.ndarray:
    """Free-flyer configurations ``[x, y, z, qx, qy, qz, qw]``, shape (N, 7), from body poses."""
    out = np.empty((len(position), 7))
    out[:, :3] = position
    for k, r in enumerate(rpy):
        out[k, 3:] = pin.Quaternion(pin.rpy.rpyToMatrix(r)).coeffs()
    return out


def joint_templates(robot, pattern: GaitPattern) -> np.ndarray:
    """Configurations (N, nq): nominal posture with the pattern's non-leg ``q_<joint>`` columns set.

    Raises:
        PatternError: a ``q_<joint>`` column names a joint the robot lacks (the valid ones listed).
    """
    model, q = robot.model, np.tile(robot.nominal_q, (len(pattern), 1))
    leg_joints = {name for leg in robot.legs.values() for name in leg.joint_names}
    for name, values in pattern.joint_columns.items():
        if name not in robot.actuated_joints:
            raise PatternError(
                f"joint {name!r} does not exist in robot {robot.name}; valid joints: "
                + ", ".join(robot.actuated_joints),
                pattern.source,
                column=f"q_{name}",
            )
        if name not in leg_joints:
            q[:, model.idx_qs[model.getJointId(name)]] = values
    return q


def joint_trajectory(robot, pattern: GaitPattern) -> np.ndarray:
    """Configurations of the detailed model following ``pattern``, shape (N, nq).

    Raises:
        PatternError: a ``q_<joint>`` column names a joint the robot lacks.
        UnreachableError: a foot pose is out of a leg's reach, naming time and foot.
    """
    n = len(pattern)
    q = joint_templates(robot, pattern)
    q[:, :7] = base_configuration(pattern.body_position, pattern.body_rpy)
    leg_joints = {name for leg in robot.legs.values() for name in leg.joint_names}
    guesses = {name: values for name, values in pattern.joint_columns.items() if name in leg_joints}

    bodies = poses_to_se3(pattern.body_position, pattern.body_rpy)
    for side, leg in robot.legs.items():
        foot = pattern.foot(side)
        soles = poses_to_se3(foot.position, foot.rpy)
        ik = LegIK(robot, side)
        previous = robot.standard.q[leg.idx_q]
        for k in range(n):
            guess = previous
            if guesses:
                guess = np.array([guesses[j][k] if j in guesses else previous[i] for i, j in enumerate(leg.joint_names)])
            target = bodies[k].actInv(soles[k])
            q[k, leg.idx_q] = previous = ik.solve_bent(target, guess, pattern.source, float(pattern.t[k]), k + 1)
    return q
