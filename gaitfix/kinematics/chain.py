"""Pose and LOCAL Jacobian of one chain of 1-DoF joints (a leg), for N samples at once, in numpy.

The legs' inverse kinematics (:mod:`gaitfix.kinematics.ik`, :mod:`gaitfix.kinematics.both_legs`) needs, per
Newton iteration and sample, the pose of the sole frame relative to the root link and its Jacobian
in the frame's own axes. The chain's first joint hangs from the root through a fixed placement
``(R_0, p_0)`` (the joints in between held at a reference configuration); down the chain, by the
recursion of :meth:`~gaitfix.kinematics.tree.BatchKinematics.child_columns`,

    R_i = R_{i−1} X_i(q_i),    p_i = p_{i−1} + R_{i−1} t_i (+ R_i a_i q_i, prismatic),

and the end frame, of placement ``(X_f, t_f)`` in the last joint's, is at ``R = R_m X_f``,
``p = p_m + R_m t_f``. With ``a_i`` joint ``i``'s axis in the root's axes (``R_i`` times its axis in its
own frame), column ``i`` of the LOCAL Jacobian (``pin.LOCAL``, ``[linear; angular]``) is

    revolute:  Rᵀ [a_i × (p − p_i);  a_i],      prismatic:  Rᵀ [a_i;  0]

(``tests/kinematics/test_chain.py`` checks them against Pinocchio to 1e-12). Several chains
alike (mirrored legs, differing only in their joints' placement translations) are posed as one
over their samples side by side (:func:`stack_chains`). Arrays carry the samples last
(:class:`ChainPose`); a sample's result does not depend, even in its last bit, on the others.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from gaitfix.geometry.columns import cross_columns, right_times, rotated, times_columns, transposed_times
from gaitfix.geometry.lie import sin_cos
from gaitfix.kinematics.tree import BatchKinematics


class ChainKinematics:
    """Pose and LOCAL Jacobian of a frame at the end of a chain of 1-DoF joints, for N samples.

    The chain's first joint hangs from the root through a fixed placement (the joints in between
    held at a reference configuration), so poses are relative to the root link. Column ``i`` of
    the Jacobian, in the frame's own axes (``pin.LOCAL``), for joint ``i`` with world axis ``a_i``
    and origin ``p_i`` and the frame at ``(R, p)``:

        revolute:  Rᵀ [a_i × (p − p_i);  a_i],      prismatic:  Rᵀ [a_i;  0]

    Args:
        batch: The :class:`BatchKinematics` of the model.
        joint_ids: The chain's joints, from the root outwards; each the parent of the next.
        frame_id: The end frame (carried by the last joint).
        reference: Configuration (nq,) giving the joints between the root and the chain.
    """

    def __init__(self, batch: BatchKinematics, joint_ids, frame_id: int, reference: np.ndarray):
        model = batch.model
        self.batch, self.joint_ids = batch, tuple(joint_ids)
        q = reference.copy()
        q[:7] = (0, 0, 0, 0, 0, 0, 1)
        data = model.createData()
        pin.forwardKinematics(model, data, q)
        base = data.oMi[batch.parents[self.joint_ids[0]]]
        self.base_rotation, self.base_translation = np.array(base.rotation), np.array(base.translation)
        placement = model.frames[frame_id].placement
        self.frame_rotation, self.frame_translation = np.array(placement.rotation), np.array(placement.translation)
        self.revolute = np.array([batch.revolute[j] for j in self.joint_ids])
        self.parts, self.translations = 1, {}  # one chain (a stack: stack_chains)

    def pose(self, angles: np.ndarray, jacobian: bool = True, rotations=None, vectors: np.ndarray | None = None,
             chains: np.ndarray | None = None) -> ChainPose:
        """Every chain joint's pose, the end frame's pose and its LOCAL Jacobian, relative to the root link,
        samples last (:class:`ChainPose`).

        Args:
            angles: The chain's joint angles [rad] (or positions [m]), samples last: shape (len(joint_ids), N).
            jacobian: Whether to compute the Jacobian.
            rotations: The chain indices of the joints whose rotations to keep (None: all).
            vectors: Per joint a vector in its own frame, shape (3, m) or (3, m, N), to express in the root frame.
            chains: For a stack of chains (:func:`stack_chains`), the chain of each column (N,) (None: the
                chains' samples in equal blocks, in order); ignored for one chain.
        """
        batch, (m, n) = self.batch, angles.shape
        kept = tuple(range(m)) if rotations is None else tuple(rotations)
        origins, axes, kept_rotations = np.empty((3, m, n)), np.empty((3, m, n)), np.empty((3, 3, len(kept), n))
        turned = None if vectors is None else np.empty((3, m, n))
        turning = (np.empty((3, 3, n)), np.empty((3, 3, n)))  # a joint's rotation, from its parent's (the other)
        rotation, origin = self.base_rotation[:, :, None], self.base_translation[:, None]  # broadcast over samples
        sines, cosines = sin_cos(angles)
        for i, j in enumerate(self.joint_ids):
            child = kept_rotations[:, :, kept.index(i)] if i in kept else turning[i % 2]
            translation = self.translations.get(i)
            if translation is not None:  # the stacked chains' own placements, each over its samples
                if chains is None:
                    chains = np.repeat(np.arange(self.parts), n // self.parts)
                translation = np.ascontiguousarray(translation[chains].T)
            rotation, origin = batch.child_columns(j, rotation, origin, angles[i], (child, origins[:, i]),
                                                   (sines[i], cosines[i]), translation)
            batch.axis_columns(j, rotation, axes[:, i])
            if vectors is not None:
                times_columns(rotation, vectors[:, i], out=turned[:, i])
        frame_origin = origin + rotated(rotation, self.frame_translation)
        frame_rotation = right_times(rotation, self.frame_rotation)
        local = None
        if jacobian:  # in the frame's axes: b_i = Rᵀ a_i, and b_i × Rᵀ (p − p_i) = Rᵀ (a_i × (p − p_i))
            local = np.empty((6, m, n))
            transposed_times(frame_rotation, axes, out=local[3:])
            offset = transposed_times(frame_rotation, frame_origin[:, None] - origins)
            cross_columns(local[3:], offset, out=local[:3])
            if not self.revolute.all():  # a prismatic joint: [Rᵀ a_i; 0]
                local[:3, ~self.revolute] = local[3:, ~self.revolute]
                local[3:, ~self.revolute] = 0.0
        return ChainPose(kept_rotations, kept, origins, axes, turned, frame_rotation, frame_origin, local)


def stack_chains(chains) -> ChainKinematics | None:
    """One :class:`ChainKinematics` for several chains of the same shape (a robot's legs), whose
    :meth:`~ChainKinematics.pose` takes their samples side by side: angles (m, P·N), chain ``p``'s
    samples in columns ``p·N … (p+1)·N − 1`` (or any columns, with its ``chains``).

    One pass over P·N samples costs much less than P passes over N (numpy's cost per operation;
    docs/performance.md, "Kinematics"). The chains may differ only in the
    translations of their joints' placements (mirrored legs: the hips' lateral offsets), which
    become per-column; every column's result is then the one its own chain gives, bit for bit
    (the same products in the same order). None when they differ in anything else (axes,
    rotations, joint kinds, the base or the end frame's placement).
    """
    first, batch = chains[0], chains[0].batch
    same = (all(c.batch is batch and len(c.joint_ids) == len(first.joint_ids) for c in chains)
            and all(np.array_equal(getattr(c, name), getattr(first, name)) for c in chains
                    for name in ("base_rotation", "base_translation", "frame_rotation", "frame_translation")))
    if not same:
        return None
    translations = {}
    for i, joints in enumerate(zip(*(c.joint_ids for c in chains))):
        j = joints[0]
        for other in joints[1:]:
            if (batch.revolute[other] != batch.revolute[j] or batch.aligned.get(other) != batch.aligned.get(j)
                    or not np.array_equal(batch.rotation[other], batch.rotation[j])
                    or not np.array_equal(batch.axis[other], batch.axis[j])):
                return None
        placements = np.array([batch.translation[joint] for joint in joints])  # (P, 3)
        if not (placements == placements[0]).all():
            translations[i] = placements
    stacked = copy.copy(first)
    stacked.parts, stacked.translations = len(chains), translations
    return stacked


@dataclass(frozen=True)
class ChainPose:
    """:meth:`ChainKinematics.pose` of N samples of a chain of m joints, relative to the root link, samples
    last (each entry a contiguous row of N values, numpy's fast case).

    Attributes:
        rotations: The kept joints' rotations, shape (3, 3, k, N).
        kept: Their indices in the chain (k,).
        origins: Joint origins [m], shape (3, m, N).
        axes: Joint axes (unit), shape (3, m, N).
        vectors: The vectors asked for, in the root frame, shape (3, m, N) (or None).
        frame_rotation: End frame's rotation, shape (3, 3, N).
        frame_origin: End frame's origin [m], shape (3, N).
        jacobian: End frame's LOCAL Jacobian ``[linear; angular]`` (6, m, N), or None if not asked for.
    """

    rotations: np.ndarray
    kept: tuple
    origins: np.ndarray
    axes: np.ndarray
    vectors: np.ndarray | None
    frame_rotation: np.ndarray
    frame_origin: np.ndarray
    jacobian: np.ndarray | None

    def columns(self, start: int, stop: int) -> "ChainPose":
        """The samples ``start … stop − 1`` (views): one chain's share of a stack's pose."""
        def cut(a):
            return None if a is None else a[..., start:stop]

        return ChainPose(cut(self.rotations), self.kept, cut(self.origins), cut(self.axes), cut(self.vectors),
                         cut(self.frame_rotation), cut(self.frame_origin), cut(self.jacobian))
