"""Where the legs' IK starts for a pattern without leg joint columns: the standard posture bent in its
sagittal plane towards each target.

Newton's method from the standard posture needs up to 7 steps for a swing leg (the knee bent far
more, the thigh swung forward). Before it, per sample and leg, with the hip centre ``H`` (fixed in
the root, on the hip pitch axis) and the ankle point ``A`` (the last joint's origin, fixed in the sole):

- the knee: ``|A − H|`` depends only on the knee angle when the hip's axes meet at ``H`` and the
  ankle's at ``A``: the angle that gives the target's ``|A* − H|``, from a table of the standard
  posture with the knee turned (on the standard knee's side, where the distance is monotonic);
- the hip pitch turns ``H → A`` onto ``H → A*`` about the knee's axis (both projected on the plane
  normal to it), and the ankle pitch turns back by the hip's and the knee's changes, so that the
  sole keeps its orientation about that axis.

That needs the joints just before and after the knee to turn about axes parallel to the knee's
(a yaw–roll–pitch hip, a pitch–roll ankle); for any other leg :func:`leg_start` is None and the IK
starts from the standard posture. The lateral and heading errors left are small: on the 4 km/h walk
Newton then takes 2–3 steps instead of 3–7. Only a start: the IK converges to the same solution.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import pinocchio as pin

from gaitfix.geometry.columns import cross_columns, dot, times_columns
from gaitfix.kinematics.ik import leg_ik
from gaitfix.kinematics.standard_posture import standard_posture
from gaitfix.kinematics.tree import UnsupportedModel
from gaitfix.model.robot import hip_centre

TABLE = 2001
"""Knee angles tabulated over the half turn on the standard knee's side."""
PARALLEL = 1e-9
"""Largest ``|a × b|`` of unit axes taken as parallel."""


@dataclass(frozen=True)
class SagittalStart:
    """One leg's start (module docstring); vectors in the root frame, angles [rad].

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
def leg_start(robot, side: str) -> SagittalStart | None:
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
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, standard_posture(robot).q)
    hip = hip_centre(robot, leg, data) - standard_posture(robot).body_position  # the standard body is upright
    ankle = robot.model.frames[leg.sole_frame].placement.inverse().translation
    sign = standard_posture(robot).knee_sign[side]
    grid = sign * np.linspace(0.0, np.pi, TABLE)
    turned = np.tile(standard[:, None], (1, TABLE))
    turned[k] = grid
    distance = np.linalg.norm(chain.pose(turned, False).origins[:, -1] - hip[:, None], axis=0)
    straightest = int(np.argmax(distance))  # from there the leg shortens as the knee bends
    shorter = np.flatnonzero(np.diff(distance[straightest:]) >= 0.0)
    end = straightest + (int(shorter[0]) + 1 if len(shorter) else TABLE - straightest)
    distance, grid = distance[straightest:end][::-1], grid[straightest:end][::-1]  # increasing distances
    return SagittalStart(hip, np.array(ankle), axis, distance, grid, standard, k,
                         (float(np.sign(axes[:, k - 1] @ axis)), float(np.sign(axes[:, k + 1] @ axis))), chain)
