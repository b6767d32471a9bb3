"""Where the legs' IK starts and what it falls back to: the one policy of every stage that solves legs.

A leg's solution is accepted when its IK converges (:data:`~gaitfix.kinematics.ik.TOLERANCE`) with the
knee bent to the standard posture's side (:func:`knee_bent_as_standard`; the other side reaches the
same sole pose too). Per stage:

- **Start** (:func:`start_angles`): the angles the caller knows (a previous solution, a previous
  stage's), else the pattern's leg ``q_<joint>`` columns with the standard posture's angles for the
  joints they do not give, else, for a pattern without leg columns and sole targets known, the
  standard posture bent in its sagittal plane towards each target (:class:`SagittalStart`), else the
  standard posture (:func:`standard_angles`).
- **Batch** (:func:`solve_legs_bent`): all samples' targets in one Newton iteration
  (:func:`~gaitfix.kinematics.both_legs.solve_legs`, both legs together where they stack).
- **Fallback** (:func:`solve_bent`): a sample not accepted is solved alone by
  :meth:`~gaitfix.kinematics.ik.LegIK.solve`, warm-started from the previous sample's solution along
  a trajectory (the first sample: the standard posture) or from its own start, then from the standard
  posture; neither accepted: :class:`~gaitfix.errors.UnreachableError`, with how far the foot is out
  of reach.

The sagittal start. Newton's method from the standard posture needs up to 7 steps for a swing leg (the
knee bent far more, the thigh swung forward). Before it, per sample and leg, with the hip centre ``H``
and the ankle point ``A`` (:attr:`~gaitfix.kinematics.standard_posture.StandardPosture.hip_in_body`,
:attr:`~gaitfix.kinematics.standard_posture.StandardPosture.ankle_in_sole`):

- the knee: ``|A − H|`` depends only on the knee angle when the hip's axes meet at ``H`` and the
  ankle's at ``A``: the angle that gives the target's ``|A* − H|``, from a table of the standard
  posture with the knee turned (on the standard knee's side, where the distance is monotonic);
- the hip pitch turns ``H → A`` onto ``H → A*`` about the knee's axis (both projected on the plane
  normal to it), and the ankle pitch turns back by the hip's and the knee's changes, so that the
  sole keeps its orientation about that axis.

That needs the joints just before and after the knee to turn about axes parallel to the knee's
(a yaw–roll–pitch hip, a pitch–roll ankle); for any other leg :func:`sagittal_start` is None and the
IK starts from the standard posture. Only a start: the IK converges to the same solution, in fewer
steps (docs/performance.md, "Kinematics").
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import pinocchio as pin

from gaitfix.errors import UnreachableError
from gaitfix.geometry.columns import cross_columns, dot, times_columns
from gaitfix.kinematics.both_legs import solve_legs
from gaitfix.kinematics.ik import LegIK, leg_ik
from gaitfix.kinematics.standard_posture import standard_posture
from gaitfix.kinematics.tree import UnsupportedModel

TABLE = 2001
"""Knee angles tabulated over the half turn on the standard knee's side."""
PARALLEL = 1e-9
"""Largest ``|a × b|`` of unit axes taken as parallel."""
STRAIGHT = 1e-9
"""[rad] How far past straight, to the other side, the knee of a sample solved alone may be."""


def standard_angles(robot, side: str, samples: int) -> np.ndarray:
    """The standard posture's angles of a leg [rad] for ``samples`` samples, shape (samples, 6) (a copy)."""
    return np.tile(standard_posture(robot).q[robot.legs[side].idx_q], (samples, 1))


def start_angles(robot, pattern, leg, targets: tuple | None = None) -> np.ndarray:
    """Starting leg angles (N, 6) of ``leg`` over ``pattern`` (module docstring): the pattern's ``q_<joint>``
    columns of the leg, the standard posture's for the joints they do not give, or where the pattern has
    none of the leg's and its sole ``targets`` in the root frame are given (rotations (N, 3, 3),
    translations (N, 3) [m]), the standard posture bent towards them (:func:`sagittal_start`, for the
    legs it applies to)."""
    columns = pattern.joint_columns
    given = [name in columns for name in leg.joint_names]
    bent = sagittal_start(robot, leg.side) if targets is not None and not any(given) else None
    if bent is not None:
        return bent.angles(*targets)
    start = standard_angles(robot, leg.side, len(pattern))
    for i, name in enumerate(leg.joint_names):
        if given[i]:
            start[:, i] = columns[name]
    return start


def knee_bent_as_standard(robot, side: str, angles: np.ndarray) -> np.ndarray:
    """Per sample (N,), whether the knee of leg angles (N, 6) [rad] is bent to the standard posture's side
    (or straight)."""
    return angles[:, robot.legs[side].knee_index] * standard_posture(robot).knee_sign[side] >= 0.0


def solve_legs_bent(robot, targets: dict, source: str, t: np.ndarray, rows: np.ndarray,
                    consecutive: bool = True) -> dict:
    """Side to the leg angles [rad] (n, 6) putting each sole on its targets with the knee bent the standard
    way: all in one pass, a sample not accepted solved alone (module docstring).

    Args:
        robot: The :class:`~gaitfix.model.robot.Robot`.
        targets: Side to ``(rotation (n, 3, 3), translation (n, 3) [m], start (n, 6) [rad])``, the sole's
            targets in the root frame and where the IK starts, as
            :func:`~gaitfix.kinematics.both_legs.solve_legs` takes them.
        source: The pattern's source, for messages.
        t: The samples' times [s] (n,), for messages.
        rows: The samples' 1-based rows in ``source`` (n,), for messages.
        consecutive: The samples follow one another in time: a sample solved alone starts from the
            previous sample's solution (the first: the standard posture); else from its own start.

    Raises:
        UnreachableError: a sample's target out of its leg's reach (:func:`solve_bent`).
    """
    try:
        solutions = solve_legs(robot, targets)  # both legs in one pass where they stack
    except UnsupportedModel:
        solutions = {}
    out = {}
    for side, (rotation, translation, start) in targets.items():
        solution, ik = solutions.get(side), leg_ik(robot, side)
        if solution is None:
            angles, good = np.empty((len(start), 6)), np.zeros(len(start), dtype=bool)
        else:
            angles = solution.angles
            good = solution.converged & knee_bent_as_standard(robot, side, angles)
        for k in np.flatnonzero(~good):
            if consecutive:
                warm = angles[k - 1] if k > 0 else standard_posture(robot).q[robot.legs[side].idx_q]
            else:
                warm = start[k]
            angles[k] = solve_bent(ik, pin.SE3(rotation[k], translation[k]), warm, source, float(t[k]), int(rows[k]))
        out[side] = angles
    return out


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
    if not solution.converged or solution.angles[leg.knee_index] * sign < -STRAIGHT:
        excess, length = ik.reach(target_in_body)
        raise UnreachableError(source, t, leg.side, max(excess, 0.0), solution.residual, row, length)
    return solution.angles


@dataclass(frozen=True)
class SagittalStart:
    """One leg's sagittal start (module docstring); vectors in the root frame, angles [rad].

    Attributes:
        hip: ``H``, the hip centre [m], shape (3,).
        ankle: ``A`` in the sole frame [m], shape (3,).
        axis: The knee's axis at the standard posture, shape (3,).
        distance, knee: The table: ``|A − H|`` [m] increasing (T,) and the knee angles giving it (T,).
        standard: The standard posture's leg angles (6,).
        knee_index: The knee's index in the chain; the hip pitch is the joint before it, the ankle
            pitch the one after.
        signs: The hip pitch's and the ankle pitch's axis along :attr:`axis` (±1 each).
        chain: The leg's :class:`~gaitfix.kinematics.chain.ChainKinematics`.
    """

    hip: np.ndarray
    ankle: np.ndarray
    axis: np.ndarray
    distance: np.ndarray
    knee: np.ndarray
    standard: np.ndarray
    knee_index: int
    signs: tuple[float, float]
    chain: object

    def angles(self, rotation: np.ndarray, translation: np.ndarray) -> np.ndarray:
        """Start angles (N, 6) for sole targets in the root frame: rotations (N, 3, 3), translations (N, 3) [m]."""
        k = self.knee_index
        target = np.ascontiguousarray(translation.T) + times_columns(np.moveaxis(rotation, 0, -1), self.ankle[:, None])
        reach = target - self.hip[:, None]  # A* − H (3, N)
        start = np.tile(self.standard[:, None], (1, reach.shape[1]))
        start[k] = np.interp(np.sqrt(dot(reach, reach)), self.distance, self.knee)
        bent = self.chain.pose(start, False).origins[:, -1] - self.hip[:, None]  # A − H with the knee bent
        now, wanted = (v - self.axis[:, None] * dot(v, self.axis[:, None]) for v in (bent, reach))
        turn = np.arctan2(dot(cross_columns(now, wanted), self.axis[:, None]), dot(now, wanted))
        start[k - 1] += self.signs[0] * turn
        start[k + 1] -= self.signs[1] * (turn + start[k] - self.standard[k])
        return start.T


@lru_cache(maxsize=16)
def sagittal_start(robot, side: str) -> SagittalStart | None:
    """The (cached) :class:`SagittalStart` of a robot's leg, or None where the joints around the knee do
    not turn about axes parallel to it (or the model has no batched kinematics)."""
    leg, ik = robot.legs[side], leg_ik(robot, side)
    k = leg.knee_index
    if not 0 < k < 5:
        return None
    try:
        chain = ik.chain()
    except UnsupportedModel:
        return None
    standard = standard_posture(robot).q[leg.idx_q]
    axes = chain.pose(standard[:, None], False).axes[:, :, 0]  # root frame (3, 6)
    axis = axes[:, k]
    if not all(np.linalg.norm(np.cross(axes[:, j], axis)) < PARALLEL for j in (k - 1, k + 1)):
        return None
    posture = standard_posture(robot)
    hip, ankle, sign = posture.hip_in_body[side], posture.ankle_in_sole[side], posture.knee_sign[side]
    grid = sign * np.linspace(0.0, np.pi, TABLE)
    turned = np.tile(standard[:, None], (1, TABLE))
    turned[k] = grid
    distance = np.linalg.norm(chain.pose(turned, False).origins[:, -1] - hip[:, None], axis=0)
    straightest = int(np.argmax(distance))  # from there the leg shortens as the knee bends
    shorter = np.flatnonzero(np.diff(distance[straightest:]) >= 0.0)
    end = straightest + (int(shorter[0]) + 1 if len(shorter) else TABLE - straightest)
    distance, grid = distance[straightest:end][::-1], grid[straightest:end][::-1]  # increasing distances
    return SagittalStart(hip, ankle, axis, distance, grid, standard, k,
                         (float(np.sign(axes[:, k - 1] @ axis)), float(np.sign(axes[:, k + 1] @ axis))), chain)
