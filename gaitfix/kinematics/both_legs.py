"""Both legs at once: their chains as one stacked chain, for the IK and every pass over the legs.

A leg's chain pass (:meth:`~gaitfix.kinematics.chain.ChainKinematics.pose`, the sole
Jacobian's solve) over 2N samples costs much less than two over N: numpy's cost per operation
does not shrink with N (docs/performance.md, "Kinematics"). Mirrored
legs differ only in their hips' placements, so they stack
(:func:`~gaitfix.kinematics.chain.stack_chains`): :func:`solve_legs` runs one Newton iteration
over both legs' targets, :func:`legs_pose` and :func:`legs_solve` one pose and one solve. Every
sample's result is the one its own leg gives, bit for bit (the same operations per column); legs
that do not stack are taken one by one.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from gaitfix.kinematics.chain import stack_chains
from gaitfix.kinematics.ik import CHUNK, LegSolutions, leg_ik, newton_many
from gaitfix.kinematics.tree import UnsupportedModel
from gaitfix.numerics import batch_solve
from gaitfix.numerics.chunks import chunks
from gaitfix.timing import timed


@timed("ik")
def solve_legs(robot, targets: dict, polish: bool = True) -> dict:
    """:meth:`~gaitfix.kinematics.ik.LegIK.solve_many` of several legs, in one Newton iteration over all
    their targets when the legs' chains stack (:func:`~gaitfix.kinematics.chain.stack_chains`:
    mirrored legs) and share a pivot order; else leg by leg. Each target's result is the same, bit
    for bit.

    Args:
        robot: The :class:`~gaitfix.model.robot.Robot`.
        targets: Side to ``(rotation (N, 3, 3), translation (N, 3) [m], guess (N, 6) [rad])`` as
            :meth:`~gaitfix.kinematics.ik.LegIK.solve_many` takes them, the same N for every side.

    Returns:
        Side to its :class:`~gaitfix.kinematics.ik.LegSolutions`.

    Raises:
        UnsupportedModel: the model is not one :mod:`gaitfix.kinematics.tree` handles.
    """
    sides = tuple(targets)
    stack = legs_stack(robot) if sides == tuple(robot.legs) else None
    sizes = {len(target[2]) for target in targets.values()}
    if stack is None or len(sizes) != 1:
        return {side: leg_ik(robot, side).solve_many(*target, polish) for side, target in targets.items()}
    parts = [_solve_stacked(stack, {side: tuple(a[rows] for a in target) for side, target in targets.items()}, polish)
             for rows in chunks(sizes.pop(), CHUNK // len(sides))]  # CHUNK targets per pass, as solve_many
    return {side: LegSolutions.joined([part[side] for part in parts]) for side in sides}


def _solve_stacked(stack: tuple, targets: dict, polish: bool) -> dict:
    """:func:`solve_legs` of one chunk in one Newton iteration over the stacked chain ``stack`` (:func:`legs_stack`)."""
    (chain, order), sides = stack, tuple(targets)
    n = len(targets[sides[0]][2])
    solution = newton_many(chain, order, *(np.concatenate([targets[side][k] for side in sides]) for k in range(3)),
                           polish, np.repeat(np.arange(len(sides)), n))
    return {side: solution.rows(i * n, (i + 1) * n) for i, side in enumerate(sides)}


@dataclass(frozen=True)
class LegPoses:
    """:func:`legs_pose` of the legs at n samples each.

    Attributes:
        sides: Side to its chain's :class:`~gaitfix.kinematics.chain.ChainPose` (n samples).
        stacked: The one pass the sides' poses are views of (the sides' samples side by side, in
            ``sides``' order), or None when the legs were posed one by one.
    """

    sides: dict
    stacked: object | None


def legs_pose(robot, angles: dict, jacobian: bool = True) -> LegPoses:
    """Every leg's chain pose (every joint's rotation kept) at its angles (side to (6, n), samples last),
    in one pass where the legs stack (:func:`legs_stack`, the same n for every side): each leg's pose
    is the one its own chain gives, bit for bit."""
    stack, sides = legs_stack(robot), tuple(angles)
    if stack is None or sides != tuple(robot.legs) or len({a.shape[1] for a in angles.values()}) != 1:
        return LegPoses({side: leg_ik(robot, side).chain().pose(a, jacobian) for side, a in angles.items()}, None)
    n = angles[sides[0]].shape[1]
    stacked = stack[0].pose(np.concatenate([angles[side] for side in sides], axis=1), jacobian)
    return LegPoses({side: stacked.columns(i * n, (i + 1) * n) for i, side in enumerate(sides)}, stacked)


def legs_solve(robot, poses: LegPoses, rhs: dict, where: np.ndarray | None = None) -> dict:
    """Side to ``x`` (6, k, n) of ``J_s x = b_s`` with each leg's sole Jacobian in ``poses`` and ``b_s``
    (6, k, n) in ``rhs`` (:func:`~gaitfix.numerics.batch_solve.solve`), in one solve over the stacked
    Jacobian when the poses are one pass (bit for bit the same per sample). With ``where`` (a mask
    or indices over a leg's columns), only those columns of each leg's Jacobian: ``b_s`` and ``x``
    then have as many columns as ``where`` selects."""
    if poses.stacked is None:
        return {side: batch_solve.solve(pose.jacobian if where is None else pose.jacobian[..., where], rhs[side],
                                        leg_ik(robot, side).pivots)
                for side, pose in poses.sides.items()}
    sides = tuple(poses.sides)
    n = poses.sides[sides[0]].frame_origin.shape[-1]
    jacobian = poses.stacked.jacobian
    if where is not None:  # the same columns of each leg's block
        picked = np.flatnonzero(where) if np.asarray(where).dtype == bool else np.asarray(where)
        jacobian = jacobian[..., np.concatenate([picked + i * n for i in range(len(sides))])]
        n = len(picked)
    x = batch_solve.solve(jacobian, np.concatenate([rhs[side] for side in sides], axis=-1), legs_stack(robot)[1])
    return {side: x[..., i * n:(i + 1) * n] for i, side in enumerate(sides)}


@lru_cache(maxsize=16)
def legs_stack(robot):
    """``(chain, pivots)``: the robot's legs as one stacked chain and their common pivot order, or None
    when they do not stack (:func:`~gaitfix.kinematics.chain.stack_chains`) or pivot differently."""
    iks = [leg_ik(robot, side) for side in robot.legs]
    try:
        chains = [ik.chain() for ik in iks]
    except UnsupportedModel:
        return None
    if any(not np.array_equal(ik.pivots, iks[0].pivots) for ik in iks):
        return None
    stacked = stack_chains(chains)
    return None if stacked is None else (stacked, iks[0].pivots)
