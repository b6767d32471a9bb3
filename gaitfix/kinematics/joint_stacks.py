"""Joints alike stacked: the whole-tree passes of :mod:`gaitfix.kinematics.tree`, stack by stack.

numpy's cost per operation on rows of a few thousand values is much less than twice that of
half the rows, so joints alike (a biped's mirrored legs and arms) are computed as one joint over
their samples side by side. The two passes over the tree (parent before child, ``λ(j)`` the
parent of joint ``j``, world frame, ``a_j`` the joint's axis in its frame),

    placements (:meth:`Stacks.placements`):
        R_j = R_λ(j) X_j(q_j),    p_j = p_λ(j) + R_λ(j) t_j (+ R_j a_j q_j, prismatic)
    velocities (:meth:`Stacks.velocities`, of the joints' origins):
        ω_j = ω_λ(j) + R_j a_j q̇_j (revolute),
        v_j = v_λ(j) + ω_λ(j) × (p_j − p_λ(j)) (+ R_j a_j q̇_j, prismatic)

take a stack of w joints ``j_1 … j_w`` in one product over arrays (…, w, N) of their parents'
values: the members share their kind, axis ``a`` and placement rotation ``X`` (the translations
``t`` may differ: per member, (3, w, 1)). Joints are alike when their subtrees are (the same
kinds, axes and placement rotations down to the leaves); the children of a stack's members,
position by position, form the next stacks. The whole-tree arrays have one slot per joint, in
the stacks' order (:class:`Stacks`: each stack's members side by side); every sample's result is
the one the joint-by-joint recursion gives, bit for bit (the same products per sample).

The bodies' constants (mass ``m_j``, lever ``l_j``, inertia ``I_j``) in slot order broadcast
against those arrays (:class:`Bodies`); their sums ``Σ_j`` are added in the joints' order, and
the terms of ``R_j l_j`` and ``I_j (R_jᵀ ω_j)`` whose constant is zero in every body are left out
(:func:`nonzero_terms`: they would add zeros).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import TYPE_CHECKING

import numpy as np

from gaitfix.geometry.columns import cross_columns, times_columns
from gaitfix.geometry.lie import quaternion_matrix_columns, sin_cos

if TYPE_CHECKING:
    from gaitfix.kinematics.tree import BatchKinematics


@dataclass(frozen=True)
class Stack:
    """Joints alike computed as one over their samples side by side (:meth:`Stacks.placements`).

    Attributes:
        members: The joints (w of them).
        slots: Their slots in the whole-tree arrays (a slice of width w).
        parent: The slots of their parents: one (the same parent for all, broadcast) or a stack's w.
        translation: The members' placement translations (3, w, 1) [m] if they differ, else None.
        rates: The members' indices in the velocity vector.
    """

    members: tuple
    slots: slice
    parent: slice
    translation: np.ndarray | None
    rates: list


@dataclass(frozen=True)
class Stacks:
    """The joints of a model in stacks (:meth:`of`, :attr:`BatchKinematics._stacks`).

    Attributes:
        stacks: The stacks (:class:`Stack`) of joints 2…, parents' before children's.
        joints: The joint in each slot (J,): the universe, the root, then the stacks' members.
        slots: The slot of each joint (J,).
    """

    stacks: tuple
    joints: tuple
    slots: np.ndarray

    @classmethod
    def of(cls, batch: BatchKinematics) -> Stacks:
        """The joints 2… of ``batch``'s model in stacks, breadth first from the root: the children of one joint
        whose subtrees are alike (joint kinds, placement rotations, axes; the translations may differ)
        form a stack, and the children of a stack's members, position by position, the next ones."""
        children = {j: [k for k in range(2, batch.njoints) if batch.parents[k] == j] for j in range(batch.njoints)}

        @lru_cache(maxsize=None)
        def shape(j: int) -> tuple:
            still = bool(batch.revolute[j] and not batch.translation_terms[j])
            return (batch.revolute[j], batch.aligned.get(j), batch.rotation[j].tobytes(), batch.axis[j].tobytes(),
                    j in batch.unbounded, still, tuple(shape(k) for k in children[j]))

        joints, stacks, pending = [0, 1], [], [(1,)]
        while pending:
            group = pending.pop(0)
            kids = [children[g] for g in group]
            first = slice(joints.index(group[0]), joints.index(group[0]) + len(group))  # the group's slots
            if len(group) == 1:  # siblings alike stack; children of a stack, position by position
                kinds = list(dict.fromkeys(shape(k) for k in kids[0]))
                classes = [[c for c, k in enumerate(kids[0]) if shape(k) == kind] for kind in kinds]
            else:
                classes = [[c] for c in range(len(kids[0]))]
            for positions in classes:
                members = tuple(kid[c] for c in positions for kid in kids)
                placements = np.array([batch.translation[m] for m in members])  # (w, 3)
                translation = None if (placements == placements[0]).all() else placements.T[:, :, None]
                stacks.append(Stack(members, slice(len(joints), len(joints) + len(members)), first, translation,
                                    [batch.idx_v[m] for m in members]))
                joints.extend(members)
                pending.append(members)
        slots = np.empty(batch.njoints, dtype=int)
        slots[joints] = np.arange(batch.njoints)
        return cls(tuple(stacks), tuple(joints), slots)

    def placements(self, batch: BatchKinematics, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World rotations (3, 3, J, N) and origins (3, J, N) of every joint of ``batch``'s model for q (N, nq),
        samples last, the joints in the order of their slots (slot 0 the universe): each stack of joints
        computed as one joint over their samples side by side."""
        n, columns = len(q), np.ascontiguousarray(q.T)  # (nq, N): each entry a contiguous row
        rotations, origins = np.empty((3, 3, batch.njoints, n)), np.empty((3, batch.njoints, n))
        rotations[:, :, 0], origins[:, 0] = np.eye(3)[:, :, None], 0.0
        root = quaternion_matrix_columns(columns[3:7])
        if batch.plain_root:  # X_1 = I, t_1 = 0: R_1 and p_1 as they are (the products would add zeros)
            rotations[:, :, 1], origins[:, 1] = root, columns[:3]
        else:
            times_columns(batch.rotation[1][:, :, None], root, out=rotations[:, :, 1])
            origins[:, 1] = batch.translation[1][:, None] + times_columns(batch.rotation[1][:, :, None], columns[:3])
        angles = np.array([batch.angle(columns.T, j) for j in self.joints[2:]])
        sines, cosines = sin_cos(angles)
        for stack in self.stacks:
            here, parent = stack.slots, stack.parent
            rows = slice(here.start - 2, here.stop - 2)
            batch.child_columns(stack.members[0], rotations[:, :, parent], origins[:, parent], angles[rows],
                                (rotations[:, :, here], origins[:, here]), (sines[rows], cosines[rows]),
                                stack.translation)
        return rotations, origins

    def velocities(self, batch: BatchKinematics, rotations: np.ndarray, origins: np.ndarray,
                   v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World angular velocities ``ω_j`` [rad/s] and origin velocities ``v_j`` [m/s], each (3, J, N), of the
        joints at placements (3, 3, J, N), (3, J, N) from :meth:`placements` (slot order) and velocities
        v (N, nv), by the recursion of the module docstring, stack by stack (slot 0, the universe, left
        undefined); a revolute joint at its parent's origin (no translation) moves it
        as the parent: ``v_j = v_λ(j)``."""
        n, count = len(v), batch.njoints
        rates = np.ascontiguousarray(v.T)  # (nv, N)
        omega, velocity = np.empty((3, count, n)), np.empty((3, count, n))
        times_columns(rotations[:, :, 1], rates[3:6], out=omega[:, 1])
        times_columns(rotations[:, :, 1], rates[:3], out=velocity[:, 1])
        for stack in self.stacks:
            here, parent, j = stack.slots, stack.parent, stack.members[0]
            w, moved = omega[:, parent], velocity[:, here]
            if batch.revolute[j] and not batch.translation_terms[j]:
                np.copyto(moved, velocity[:, parent])
            else:  # v_λ(j) + ω_λ(j) × (p_j − p_λ(j))
                cross_columns(w, origins[:, here] - origins[:, parent], out=moved)
                moved += velocity[:, parent]
            turn = batch.axis_columns(j, rotations[:, :, here], np.empty(moved.shape))
            turn *= rates[stack.rates]  # a_j q̇_j
            if batch.revolute[j]:
                np.add(w, turn, out=omega[:, here])
            else:
                np.copyto(omega[:, here], w)
                moved += turn
        return omega, velocity


@dataclass(frozen=True)
class Bodies:
    """Constants of the bodies of joints 1… (B of them), shaped to broadcast against arrays (…, B, N).

    Attributes:
        levers: CoMs in the joint frames ``l_j`` [m], shape (3, B, 1).
        inertias: Rotational inertias about the CoMs ``I_j`` [kg·m²], entry (i, k) at ``[i, k]``, shape (3, 3, B, 1).
        masses: ``m_j`` [kg], shape (B, 1).
        order: The bodies' indices in the order of their joints (the bodies are in slot order).
        runs: The root's body, then the others, each ``(slice of the bodies, the components of the lever
            not zero in all of them, per row i of the inertia its columns not zero in all of them)``: the
            root's body is often full (of a reduced model, with the locked joints' bodies merged into
            it, entries of 1e-18 where the others' are zero), the others' sparse.
    """

    levers: np.ndarray
    inertias: np.ndarray
    masses: np.ndarray
    runs: tuple
    order: tuple

    @classmethod
    def of(cls, batch: BatchKinematics, stacks: Stacks) -> Bodies:
        """The bodies of ``batch``'s joints 1… in the slot order of ``stacks``."""
        joints = stacks.joints[1:]
        levers = np.array([batch.lever[j] for j in joints]).T  # (3, B)
        inertias = np.array([batch.inertia[j] for j in joints]).transpose(1, 2, 0)  # (3, 3, B)

        def nonzero(values: np.ndarray) -> tuple:  # the entries k of values (K, b) not zero in every body
            return tuple(int(k) for k in np.flatnonzero(np.any(values != 0.0, axis=-1)))

        runs = tuple((run, nonzero(levers[:, run]), tuple(nonzero(row) for row in inertias[:, :, run]))
                     for run in (slice(0, 1), slice(1, None)))
        return cls(levers=levers[:, :, None], inertias=inertias[:, :, :, None],
                   masses=batch.mass[list(joints), None], runs=runs, order=tuple(np.argsort(joints)))

    def in_joint_order(self, values: np.ndarray) -> np.ndarray:
        """``Σ_b values[:, b]`` (3, …) of values (3, B, …) per body, added one body after the other in the order
        of their joints (whatever their slots), as a loop adding ``values[:, b]`` to the running sum would."""
        out = values[:, self.order[0]].copy()
        for b in self.order[1:]:
            out += values[:, b]
        return out


def nonzero_terms(columns: np.ndarray, coefficients: np.ndarray, terms: tuple, out: np.ndarray) -> np.ndarray:
    """``Σ_k columns[k] c_k`` over the ``terms`` k (in order, one after the other) of arrays ``columns[k]`` and
    per-body constants ``c_k`` (``coefficients[k]``, broadcast against them), written to ``out``: the
    terms left out are those whose ``c_k`` is zero, which would add zeros (the same sum, bit for bit,
    of finite values)."""
    if not terms:
        out[...] = 0.0
        return out
    np.multiply(columns[terms[0]], coefficients[terms[0]], out=out)
    term = np.empty(out.shape) if len(terms) > 1 else None
    for k in terms[1:]:
        out += np.multiply(columns[k], coefficients[k], out=term)
    return out
