"""The robot's mass as its legs' chains carry it: first moments in the root frame, samples last.

When the body moves with the soles held, only the leg joints move; every other joint is at the
pattern's ``q_<joint>`` column or the nominal posture. So per sample the first moment of the
whole robot about the root origin, in the root frame, is

    F = F_still + Σ_legs Σ_k (m_k o_k + R_k f_k)          [kg·m]

with, per chain joint ``k`` (the leg's six, hip first): ``o_k``, ``R_k`` its pose in the root
frame (:meth:`~gaitfix.kinematics.chain.ChainKinematics.pose`), ``m_k`` the mass of its own
body and of the *branches* hanging from it (joints off the chain whose nearest chain ancestor is
``k``, held at the template's angles), ``f_k`` their first moment about ``o_k`` in ``k``'s frame;
``F_still`` is that of every other body (root, torso, arms, anything between the root and a hip).
With the body at ``(R, p)`` the CoM is ``c = p + R F / m``. Joint ``k`` turns (revolute, axis
``a_k``) or shifts (prismatic) what it carries, first moment ``C_k = Σ_{i ≥ k} (m_i o_i + R_i f_i)``
and mass ``M_k = Σ_{i ≥ k} m_i``:

    ∂F/∂q_k = a_k × (C_k − M_k o_k)   (revolute),      M_k a_k   (prismatic).

Sums are taken one term after the other in a fixed order, so a sample's result does not depend
on the other samples in the batch.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from gaitfix.geometry.columns import cross_columns, rotated, transposed_times
from gaitfix.kinematics.tree import UnsupportedModel, for_robot
from gaitfix.numerics.chunks import chunks

CHUNK = 4096
"""Distinct template rows whose still bodies are computed together at most (memory)."""
CACHED = 8
"""Sets of at most this many distinct template rows have their still bodies kept (the last ones)."""


@dataclass(frozen=True)
class StillBodies:
    """What does not move with the legs, for N samples (samples last).

    Attributes:
        upper: ``F_still``: first moment of the bodies off the legs about the root origin, root frame [kg·m], (3, N).
        first: Side to ``f_k``: per chain joint the first moment of its own body and branches about its
            origin, in its frame [kg·m], shape (3, 6, N).
    """

    upper: np.ndarray
    first: dict


class LegMasses:
    """The mass distribution of ``robot`` over its legs' chains (module docstring).

    Raises:
        UnsupportedModel: the model is not one :mod:`gaitfix.kinematics.tree` handles.
    """

    def __init__(self, robot):
        kinematics = for_robot(robot)
        if kinematics is None:
            raise UnsupportedModel(f"robot {robot.name}: no batched kinematics")
        model = robot.model
        self.robot, self.kinematics = robot, kinematics
        subtrees = {j: set(model.subtrees[j]) for j in range(1, model.njoints)}
        on_legs = set().union(*(subtrees[leg.joint_ids[0]] for leg in robot.legs.values()))
        self.still = [j for j in range(1, model.njoints) if j not in on_legs]
        self.branches, self.mass, self.carried_mass, self.revolute = {}, {}, {}, {}
        for side, leg in robot.legs.items():
            ids = leg.joint_ids
            branches = tuple(tuple(j for j in sorted(subtrees[joint])
                                   if j not in ids and nearest_in_chain(model, j, ids) == joint) for joint in ids)
            mass = np.array([sum((kinematics.mass[j] for j in (joint, *extra)), 0.0)
                             for joint, extra in zip(ids, branches)])
            carried = mass.copy()
            for k in range(len(ids) - 2, -1, -1):
                carried[k] = carried[k + 1] + mass[k]
            self.branches[side], self.mass[side], self.carried_mass[side] = branches, mass, carried
            self.revolute[side] = np.array([kinematics.revolute[j] for j in ids])
        self.total_mass = kinematics.total_mass
        self._cache: dict[bytes, tuple] = {}  # distinct template rows to their (upper, first)

    def still_bodies(self, templates: np.ndarray) -> StillBodies:
        """:class:`StillBodies` of template configurations ``templates`` (N, nq) (the root's entries are
        ignored), computed once per run of equal rows (and kept for the next call when there are at
        most :data:`CACHED` runs: the stages of a pattern share their templates); when all rows are
        equal the arrays are read-only broadcast views of one column."""
        joints = templates[:, 7:]  # the root's entries do not count
        new = np.concatenate([[True], np.any(joints[1:] != joints[:-1], axis=1)])
        distinct = templates[new]
        key = joints[new].tobytes() if len(distinct) <= CACHED else None
        if key is not None and key in self._cache:
            upper, first = self._cache[key]
        else:
            upper = np.empty((3, len(distinct)))
            first = {side: np.empty((3, 6, len(distinct))) for side in self.robot.legs}
            for rows in chunks(len(distinct), CHUNK):
                self._still_of(distinct[rows], upper[:, rows], {side: f[..., rows] for side, f in first.items()})
            for array in (upper, *first.values()):
                array.setflags(write=False)
            if key is not None:
                if len(self._cache) >= CACHED:
                    del self._cache[next(iter(self._cache))]  # the oldest
                self._cache[key] = upper, first
        if len(distinct) == 1:
            n = len(templates)
            return StillBodies(np.broadcast_to(upper, (3, n)),
                               {side: np.broadcast_to(f, (3, 6, n)) for side, f in first.items()})
        index = np.cumsum(new) - 1
        return StillBodies(upper[:, index], {side: f[..., index] for side, f in first.items()})

    def _still_of(self, q: np.ndarray, upper: np.ndarray, first: dict) -> None:
        kinematics, n = self.kinematics, len(q)
        at = q.copy()
        at[:, :7] = (0, 0, 0, 0, 0, 0, 1)  # the root frame
        rotations, origins = kinematics.placements_columns(at)  # (3, 3, J, n), (3, J, n)
        moment = {}  # body j's first moment about the root origin, root frame (3, n)

        def of(j: int) -> np.ndarray:
            if j not in moment:
                moment[j] = kinematics.mass[j] * (origins[:, j] + rotated(rotations[:, :, j], kinematics.lever[j]))
            return moment[j]

        upper[...] = 0.0
        for j in self.still:
            upper += of(j)
        for side, leg in self.robot.legs.items():
            for k, (joint, extra) in enumerate(zip(leg.joint_ids, self.branches[side])):
                about = np.zeros((3, n))  # the branches' first moment about the joint's origin (root axes)
                for j in extra:
                    about += of(j) - kinematics.mass[j] * origins[:, joint]
                own = transposed_times(rotations[:, :, joint], about)  # in the joint's frame
                first[side][:, k] = kinematics.mass[joint] * kinematics.lever[joint][:, None] + own

    def carried(self, side: str, pose, first: np.ndarray) -> np.ndarray:
        """``C_k`` (3, 6, n) [kg·m] of one leg's chain at ``pose`` (a ``ChainPose`` keeping every joint's
        rotation) with the side's :attr:`StillBodies.first` ``f_k`` (3, 6, n); ``C_0`` is the leg's share of ``F``."""
        rotations = pose.rotations  # (3, 3, 6, n)
        own = self.mass[side][:, None] * pose.origins
        for c in range(3):  # + R_k f_k, one column after the other
            own += rotations[:, c] * first[c]
        out = np.empty_like(own)
        out[:, -1] = own[:, -1]
        for k in range(own.shape[1] - 2, -1, -1):
            np.add(out[:, k + 1], own[:, k], out=out[:, k])
        return out

    def rates(self, side: str, pose, carried: np.ndarray, of: int = 0) -> np.ndarray:
        """``∂C_i/∂q_k`` (3, 6, n) [kg·m per rad; kg·m per m for a prismatic ``k``] of one leg at ``pose``
        with its :meth:`carried` moments, for ``i = of`` (default 0, the hip: ``C_0`` is the leg's share of
        ``F``, so these are ``∂F/∂q_k``).

        Joint ``k`` moves all of what ``i`` carries when ``k ≤ i`` and only what it carries itself when
        ``k > i``, so with ``j = max(i, k)``

            ∂C_i/∂q_k = a_k × (C_j − M_j o_k)   (revolute),      M_j a_k   (prismatic).
        """
        index = np.maximum(np.arange(carried.shape[1]), of)  # j = max(i, k)
        mass = self.carried_mass[side][index][:, None]
        out = cross_columns(pose.axes, (carried if of == 0 else carried[:, index]) - mass * pose.origins)
        prismatic = ~self.revolute[side]
        if prismatic.any():
            out[:, prismatic] = mass[prismatic] * pose.axes[:, prismatic]
        return out


@lru_cache(maxsize=16)
def leg_masses(robot) -> LegMasses:
    """The (cached) :class:`LegMasses` of a robot (UnsupportedModel if its model is not batched)."""
    return LegMasses(robot)


def nearest_in_chain(model, joint: int, chain) -> int:
    """The nearest ancestor of ``joint`` (itself included) among the joints ``chain``."""
    while joint not in chain:
        joint = int(model.parents[joint])
    return joint

