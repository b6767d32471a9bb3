"""Joint trajectory of the detailed model for a whole gait pattern.

Per sample ``k`` the configuration ``q_k`` (nq,) is: the root at the
pattern's body pose, non-leg joints at their ``q_<joint>`` column or the
config's nominal posture, and each leg solved by :class:`~gaitfix.kinematics.ik.LegIK`
so that its sole frame reaches the pattern's foot pose, started and fallen back as
:mod:`gaitfix.kinematics.leg_start` says.
"""

from __future__ import annotations

import numpy as np

from gaitfix.errors import PatternError
from gaitfix.geometry.lie import matrix_quaternion, rpy_matrix
from gaitfix.kinematics.leg_start import solve_legs_bent, start_angles
from gaitfix.pattern.gait_pattern import GaitPattern
from gaitfix.timing import timed


def base_configuration(position: np.ndarray, rpy: np.ndarray) -> np.ndarray:
    """Free-flyer configurations ``[x, y, z, qx, qy, qz, qw]``, shape (N, 7), from body poses."""
    return np.concatenate([position, matrix_quaternion(rpy_matrix(rpy))], axis=1)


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


def still_entries(robot, pattern: GaitPattern) -> np.ndarray:
    """The configuration entries (nq,) bool that :func:`joint_trajectory` of ``pattern`` holds still in
    every sample, known from the columns without solving: the non-leg joints whose ``q_<joint>``
    column is constant (or absent: the nominal posture), and every entry when all the columns but
    ``t`` are constant (a pattern standing still). A leg joint the legs' IK happens to hold still in
    a moving pattern is not marked."""
    model, columns = robot.model, pattern.columns
    if all(np.all(values == values[0]) for name, values in columns.items() if name != "t"):
        return np.ones(model.nq, dtype=bool)
    out = np.zeros(model.nq, dtype=bool)
    leg_joints = {name for leg in robot.legs.values() for name in leg.joint_names}
    for joint in range(2, model.njoints):  # after the root
        name = model.names[joint]
        if name not in leg_joints:
            values = columns.get(f"q_{name}")
            start = model.idx_qs[joint]
            out[start:start + model.nqs[joint]] = values is None or bool(np.all(values == values[0]))
    return out


@timed("ik")
def joint_trajectory(robot, pattern: GaitPattern, guess: np.ndarray | None = None) -> np.ndarray:
    """Configurations of the detailed model following ``pattern``, shape (N, nq).

    All samples are solved together, both legs in one pass where they stack
    (:func:`~gaitfix.kinematics.both_legs.solve_legs`, polished to rounding), started from ``guess`` (N, nq)
    when given (e.g. the trajectory of a slightly different pattern), else as
    :func:`~gaitfix.kinematics.leg_start.start_angles` starts them; a sample that does not converge
    there with the knee bent to the standard posture's side is solved again alone, warm-started from
    the previous sample (:func:`~gaitfix.kinematics.leg_start.solve_legs_bent`). A sample repeating the one before
    (:meth:`GaitPattern.distinct`, the guess included) takes its solution.

    Raises:
        PatternError: a ``q_<joint>`` column names a joint the robot lacks.
        UnreachableError: a foot pose is out of a leg's reach, naming time and foot.
    """
    first, inverse = pattern.distinct() if guess is None else pattern.distinct(guess)
    if len(first) < len(pattern):  # a sample repeating the one before has its solution
        return _solve(robot, pattern.take(first), None if guess is None else guess[first])[inverse]
    return _solve(robot, pattern, guess)


def configurations(robot, pattern: GaitPattern, legs: dict | None = None, templates: np.ndarray | None = None
                   ) -> np.ndarray:
    """Configurations (N, nq): the root at the pattern's body pose, the non-leg joints as
    :func:`joint_templates` (or ``templates`` (N, nq) if given), the legs at ``legs`` (side to (N, 6)
    [rad]) if given."""
    q = joint_templates(robot, pattern) if templates is None else templates.copy()
    q[:, :7] = base_configuration(pattern.body_position, pattern.body_rpy)
    for side, angles in (legs or {}).items():
        q[:, robot.legs[side].idx_q] = angles
    return q


def _solve(robot, pattern: GaitPattern, guess: np.ndarray | None) -> np.ndarray:
    """:func:`joint_trajectory` of every sample."""
    q = configurations(robot, pattern)
    body_transposed = np.swapaxes(rpy_matrix(pattern.body_rpy), 1, 2)
    targets = {}
    for side, leg in robot.legs.items():
        foot = pattern.foot(side)
        rotation = body_transposed @ rpy_matrix(foot.rpy)
        translation = np.einsum("nij,nj->ni", body_transposed, foot.position - pattern.body_position)
        start = guess[:, leg.idx_q] if guess is not None else start_angles(robot, pattern, leg, (rotation, translation))
        targets[side] = rotation, translation, start
    for side, angles in solve_legs_bent(robot, targets, pattern.source, pattern.t, pattern.row_numbers()).items():
        q[:, robot.legs[side].idx_q] = angles
    return q
