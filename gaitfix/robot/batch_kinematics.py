"""Forward kinematics, CoM and centroidal momentum of N configurations at once, in numpy.

Pinocchio evaluates one configuration per call, ~10–50 µs of Python and
binding overhead each; a gait pattern has thousands. Here every joint's
world pose is computed for all samples together, by the recursion over the
tree (parent before child, ``λ(j)`` the parent of joint ``j``):

    R_j = R_λ(j) X_j(q_j),    p_j = p_λ(j) + R_λ(j) t_j (+ R_j a_j q_j for a prismatic joint)

with ``(X_j, t_j)`` the joint placement in its parent and, for a revolute
joint of unit axis ``a`` (any direction), ``X_j(θ) = X_j (I + sin θ [a]ₓ + (1 − cos θ)[a]ₓ²)``.
Velocities follow the same recursion (world frame, ``v_j`` the velocity of
joint j's origin): ``ω_j = ω_λ(j) + R_j a_j q̇_j`` (revolute),
``v_j = v_λ(j) + ω_λ(j) × (p_j − p_λ(j))`` (+ ``R_j a_j q̇_j``, prismatic).
With body masses ``m_j``, CoMs ``c_j = p_j + R_j l_j`` and rotational
inertias ``I_j`` about them (in the joint frame), the CoM ``c`` and the
centroidal angular momentum (about ``c``, world axes) are

    c = Σ m_j c_j / Σ m_j,     L_c = Σ R_j I_j R_jᵀ ω_j + m_j (c_j − c) × ċ_j,   ċ_j = v_j + ω_j × R_j l_j

— ``pin.centerOfMass`` and ``pin.computeCentroidalMomentum(...).angular``
(``tests/test_batch_kinematics.py`` checks them to 1e-12). The root must be a
free flyer (``[x, y, z, qx, qy, qz, qw]``, velocity ``(v, ω)`` in its own
frame) and every other joint 1-DoF revolute (bounded or continuous) or prismatic; otherwise
:class:`UnsupportedModel` is raised and callers use Pinocchio per sample.
Long patterns are processed in chunks of :data:`CHUNK` samples. Joints alike (a biped's mirrored
legs and arms: the same kinds, axes and placement rotations down their subtrees) are computed as one
joint over their samples side by side (:class:`Stacks`: numpy's cost per operation on rows of a few
thousand values is much less than twice that of half the rows), with the same products per sample.

Inside, arrays carry the samples last, with the products of
:mod:`gaitfix.robot.columns` (term by term: a sample's result does not depend,
even in its last bit, on the other samples in the batch).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np
import pinocchio as pin

from gaitfix.robot.columns import (
    cross_columns,
    right_times,
    rotated,
    times_columns,
    transposed_times,
)
from gaitfix.robot.lie import quaternion_matrix_columns, sin_cos, skew
from gaitfix.robot.model import joint_motions

CHUNK = 4096
"""Samples per chunk: bounds the memory of the per-joint arrays (3, 3, J, N)."""


class UnsupportedModel(Exception):
    """The model has a joint the batched kinematics does not handle (not a free-flyer root, not 1-DoF)."""


def times(rotation: np.ndarray, constant: np.ndarray) -> np.ndarray:
    """``R C`` for rotations (N, 3, 3) and one matrix (3, 3) → (N, 3, 3), or one vector (3,) → (N, 3)."""
    n = len(rotation)
    product = rotation.reshape(3 * n, 3) @ constant
    return product.reshape(n, 3, 3) if constant.ndim == 2 else product.reshape(n, 3)


def apply(rotation: np.ndarray, vector: np.ndarray) -> np.ndarray:
    """``R_k v_k`` per sample: rotations (N, 3, 3), vectors (N, 3)."""
    return np.einsum("nij,nj->ni", rotation, vector)


class BatchKinematics:
    """Batched kinematics of a Pinocchio model (module docstring).

    Args:
        model: A model whose joint 1 is a free flyer and all others 1-DoF.

    Raises:
        UnsupportedModel: any other joint.
    """

    def __init__(self, model: pin.Model):
        if model.njoints < 2 or model.joints[1].shortname() != "JointModelFreeFlyer":
            raise UnsupportedModel("the root joint is not a free flyer")
        self.model, self.njoints = model, model.njoints
        self.parents = [int(model.parents[j]) for j in range(model.njoints)]
        self.rotation = [np.array(model.jointPlacements[j].rotation) for j in range(model.njoints)]
        self.translation = [np.array(model.jointPlacements[j].translation) for j in range(model.njoints)]
        self.translation_terms = [tuple(int(k) for k in np.flatnonzero(t)) for t in self.translation]
        self.axis, self.revolute, self.sin_term, self.cos_term, self.aligned = {}, {}, {}, {}, {}
        self.unbounded = set()  # continuous joints: q = (cos θ, sin θ)
        motions = joint_motions(model, range(2, model.njoints))
        for j in range(2, model.njoints):
            kind = model.joints[j].shortname()
            if kind.startswith("JointModelRUB") and model.joints[j].nq == 2:
                self.unbounded.add(j)
            elif model.joints[j].nq != 1 or model.joints[j].nv != 1:
                raise UnsupportedModel(f"joint {model.names[j]!r} ({kind}) is not 1-DoF")
            axis, revolute = motions[j]
            k = skew(axis)
            self.axis[j], self.revolute[j] = axis, revolute
            self.sin_term[j], self.cos_term[j] = self.rotation[j] @ k, self.rotation[j] @ k @ k
            along = np.flatnonzero(np.abs(axis) > 1e-15)
            if revolute and len(along) == 1:  # about ±x, ±y or ±z: rotate two columns (the common case)
                self.aligned[j] = (int(along[0]), float(np.sign(axis[along[0]])),
                                   bool(np.array_equal(self.rotation[j], np.eye(3))))
        self.idx_q = [int(model.idx_qs[j]) for j in range(model.njoints)]
        self.idx_v = [int(model.idx_vs[j]) for j in range(model.njoints)]
        inertias = model.inertias
        self.mass = np.array([inertias[j].mass for j in range(model.njoints)])
        self.lever = [np.array(inertias[j].lever) for j in range(model.njoints)]
        self.inertia = [np.array(inertias[j].inertia) for j in range(model.njoints)]
        self.total_mass = float(self.mass[1:].sum())

    def child_columns(self, j: int, rotation: np.ndarray, origin: np.ndarray, angle: np.ndarray,
                      out: tuple[np.ndarray, np.ndarray], sines: tuple,
                      translation: np.ndarray | None = None):
        """World rotation and origin of joint ``j`` at angles (N,), its parent's rotation (3, 3, N) and origin
        (3, N) given (samples last); written to ``out`` (rotation, origin) and returned. ``sines``: the
        angles' ``(sin, cos)``; ``translation``: the placement's translation per sample (3, N) instead
        of the joint's own (a stack of chains, :func:`stack_chains`)."""
        child, child_origin = out
        t = self.translation[j] if translation is None else translation
        terms = self.translation_terms[j] if translation is None else np.flatnonzero(np.any(t != 0.0, axis=1))
        if len(terms):  # + R t, term by term
            np.add(origin, rotation[:, terms[0]] * t[terms[0]], out=child_origin)
            for k in terms[1:]:
                child_origin += rotation[:, k] * t[k]
        else:
            np.copyto(child_origin, origin)
        if not self.revolute[j]:
            right_times(rotation, self.rotation[j], out=child)
            child_origin += rotated(child, self.axis[j]) * angle
            return child, child_origin
        s, c = sines
        if j in self.aligned:
            axis, sign, plain = self.aligned[j]
            if not plain:
                rotation = right_times(rotation, self.rotation[j])
            a, b = (axis + 1) % 3, (axis + 2) % 3
            s = s if sign > 0 else -s
            child[:, axis] = rotation[:, axis]
            np.multiply(rotation[:, a], c, out=child[:, a])
            child[:, a] += rotation[:, b] * s
            np.multiply(rotation[:, b], c, out=child[:, b])
            child[:, b] -= rotation[:, a] * s
            return child, child_origin
        right_times(rotation, self.rotation[j], out=child)
        child += right_times(rotation, self.sin_term[j]) * s
        child += right_times(rotation, self.cos_term[j]) * (1.0 - c)
        return child, child_origin

    def axis_columns(self, j: int, rotation: np.ndarray, out: np.ndarray) -> np.ndarray:
        """Joint ``j``'s axis (3, N) in the frame its rotation (3, 3, N) is relative to, written to ``out``."""
        if j in self.aligned:  # revolute joints only
            axis, sign, _ = self.aligned[j]
            return np.multiply(rotation[:, axis], sign, out=out)
        out[...] = rotated(rotation, self.axis[j])
        return out

    def angle(self, q: np.ndarray, j: int) -> np.ndarray:
        """Joint ``j``'s angle [rad] (or position [m]) in configurations q (N, nq), shape (N,)."""
        i = self.idx_q[j]
        return np.arctan2(q[:, i + 1], q[:, i]) if j in self.unbounded else q[:, i]

    def placements(self, q: np.ndarray) -> tuple[list, list]:
        """World rotations (N, 3, 3) and origins (N, 3) of every joint (index 0: the universe) for q (N, nq)
        (views of :meth:`placements_columns`)."""
        rotations, origins = self.placements_columns(q)
        return ([np.moveaxis(rotations[:, :, j], -1, 0) for j in range(self.njoints)],
                [origins[:, j].T for j in range(self.njoints)])

    def placements_columns(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World rotations (3, 3, J, N) and origins (3, J, N) of every joint (index 0: the universe) for
        q (N, nq), samples last."""
        rotations, origins = self._slot_placements(q)
        slots = self._stacks.slots
        if np.array_equal(slots, np.arange(self.njoints)):
            return rotations, origins
        return rotations[:, :, slots], origins[:, slots]

    def _slot_placements(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`placements_columns` with the joints in the order of their slots (:class:`Stacks`): each
        stack of joints is computed as one joint over their samples side by side."""
        n, columns = len(q), np.ascontiguousarray(q.T)  # (nq, N): each entry a contiguous row
        rotations, origins = np.empty((3, 3, self.njoints, n)), np.empty((3, self.njoints, n))
        rotations[:, :, 0], origins[:, 0] = np.eye(3)[:, :, None], 0.0
        root = quaternion_matrix_columns(columns[3:7])
        if self._plain_root:  # X_1 = I, t_1 = 0: R_1 and p_1 as they are (the products would add zeros)
            rotations[:, :, 1], origins[:, 1] = root, columns[:3]
        else:
            times_columns(self.rotation[1][:, :, None], root, out=rotations[:, :, 1])
            origins[:, 1] = self.translation[1][:, None] + times_columns(self.rotation[1][:, :, None], columns[:3])
        stacks = self._stacks
        angles = np.array([self.angle(columns.T, j) for j in stacks.joints[2:]])
        sines, cosines = sin_cos(angles)
        for stack in stacks.stacks:
            here, parent = stack.slots, stack.parent
            rows = slice(here.start - 2, here.stop - 2)
            self.child_columns(stack.members[0], rotations[:, :, parent], origins[:, parent], angles[rows],
                               (rotations[:, :, here], origins[:, here]), (sines[rows], cosines[rows]),
                               stack.translation)
        return rotations, origins

    @cached_property
    def _stacks(self) -> Stacks:
        """The joints 2… in stacks (:class:`Stacks`), breadth first from the root: the children of one joint
        whose subtrees are alike (joint kinds, placement rotations, axes; the translations may differ)
        form a stack, and the children of a stack's members, position by position, the next ones."""
        children = {j: [k for k in range(2, self.njoints) if self.parents[k] == j] for j in range(self.njoints)}

        @lru_cache(maxsize=None)
        def shape(j: int) -> tuple:
            still = bool(self.revolute[j] and not self.translation_terms[j])
            return (self.revolute[j], self.aligned.get(j), self.rotation[j].tobytes(), self.axis[j].tobytes(),
                    j in self.unbounded, still, tuple(shape(k) for k in children[j]))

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
                placements = np.array([self.translation[m] for m in members])  # (w, 3)
                translation = None if (placements == placements[0]).all() else placements.T[:, :, None]
                stacks.append(Stack(members, slice(len(joints), len(joints) + len(members)), first, translation,
                                    [self.idx_v[m] for m in members]))
                joints.extend(members)
                pending.append(members)
        slots = np.empty(self.njoints, dtype=int)
        slots[joints] = np.arange(self.njoints)
        return Stacks(tuple(stacks), tuple(joints), slots)

    def frame_placement(self, rotations: list, origins: list, frame_id: int) -> tuple[np.ndarray, np.ndarray]:
        """World rotation (N, 3, 3) and origin (N, 3) of a frame, from :meth:`placements`."""
        frame = self.model.frames[frame_id]
        j = frame.parentJoint
        return (times(rotations[j], np.array(frame.placement.rotation)),
                origins[j] + times(rotations[j], np.array(frame.placement.translation)))

    def com(self, q: np.ndarray) -> np.ndarray:
        """Centre of mass [m] (N, 3), as ``pin.centerOfMass``."""
        return np.concatenate([self._com(q[i:i + CHUNK]) for i in range(0, len(q), CHUNK)])

    def _com(self, q: np.ndarray) -> np.ndarray:
        rotations, origins = self._slot_placements(q)
        return self._centres(rotations, origins)[1].T

    def _centres(self, rotations: np.ndarray, origins: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The bodies' CoMs ``c_j = p_j + R_j l_j`` (3, J − 1, N) of the joints in slots 1… and the whole CoM (3, N)
        (summed in the joints' order), samples last, from :meth:`_slot_placements`; the lever's zero
        components left out, run by run of bodies (:class:`Bodies`)."""
        bodies, centres = self._bodies, np.empty(origins[:, 1:].shape)
        columns = rotations[:, :, 1:].swapaxes(0, 1)  # columns[k]: the bodies' k-th columns R_j e_k
        for run, levers, _ in bodies.runs:
            nonzero_terms(columns[:, :, run], bodies.levers[:, run], levers, centres[:, run])
        centres += origins[:, 1:]
        return centres, bodies.in_joint_order(bodies.masses * centres) / self.total_mass

    @cached_property
    def _plain_root(self) -> bool:
        """Whether the root joint's placement is the identity."""
        return bool(np.array_equal(self.rotation[1], np.eye(3)) and not self.translation[1].any())

    @cached_property
    def _bodies(self) -> Bodies:
        """The bodies' constants in the shapes the batched sums take (:class:`Bodies`)."""
        joints = self._stacks.joints[1:]
        levers = np.array([self.lever[j] for j in joints]).T  # (3, B)
        inertias = np.array([self.inertia[j] for j in joints]).transpose(1, 2, 0)  # (3, 3, B)

        def nonzero(values: np.ndarray) -> tuple:  # the entries k of values (K, b) not zero in every body
            return tuple(int(k) for k in np.flatnonzero(np.any(values != 0.0, axis=-1)))

        runs = tuple((run, nonzero(levers[:, run]), tuple(nonzero(row) for row in inertias[:, :, run]))
                     for run in (slice(0, 1), slice(1, None)))
        return Bodies(levers=levers[:, :, None], inertias=inertias[:, :, :, None],
                      masses=self.mass[list(joints), None], runs=runs, order=tuple(np.argsort(joints)))

    def centroidal(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """CoM [m] and centroidal angular momentum [kg·m²/s], each (N, 3), for q (N, nq) and v (N, nv)."""
        parts = [self._centroidal(q[i:i + CHUNK], v[i:i + CHUNK]) for i in range(0, len(q), CHUNK)]
        return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])

    def _velocities(self, rotations: np.ndarray, origins: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World angular velocities ``ω_j`` [rad/s] and origin velocities ``v_j`` [m/s], each (3, J, N), of the
        joints at placements (3, 3, J, N), (3, J, N) from :meth:`_slot_placements` (slot order) and
        velocities v (N, nv), by the recursion of the module docstring, stack by stack (slot 0, the
        universe, left undefined); a revolute joint at its parent's origin (no translation) moves it
        as the parent: ``v_j = v_λ(j)``."""
        n, count = len(v), self.njoints
        rates = np.ascontiguousarray(v.T)  # (nv, N)
        omega, velocity = np.empty((3, count, n)), np.empty((3, count, n))
        times_columns(rotations[:, :, 1], rates[3:6], out=omega[:, 1])
        times_columns(rotations[:, :, 1], rates[:3], out=velocity[:, 1])
        for stack in self._stacks.stacks:
            here, parent, j = stack.slots, stack.parent, stack.members[0]
            w, moved = omega[:, parent], velocity[:, here]
            if self.revolute[j] and not self.translation_terms[j]:
                np.copyto(moved, velocity[:, parent])
            else:  # v_λ(j) + ω_λ(j) × (p_j − p_λ(j))
                cross_columns(w, origins[:, here] - origins[:, parent], out=moved)
                moved += velocity[:, parent]
            turn = self.axis_columns(j, rotations[:, :, here], np.empty(moved.shape))
            turn *= rates[stack.rates]  # a_j q̇_j
            if self.revolute[j]:
                np.add(w, turn, out=omega[:, here])
            else:
                np.copyto(omega[:, here], w)
                moved += turn
        return omega, velocity

    def _centroidal(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        rotations, origins = self._slot_placements(q)
        omega, velocity = self._velocities(rotations, origins, v)
        centres, com = self._centres(rotations, origins)
        rotations, omega, velocity, origins = rotations[:, :, 1:], omega[:, 1:], velocity[:, 1:], origins[:, 1:]
        local = transposed_times(rotations, omega)  # R_jᵀ ω_j, (3, J − 1, N)
        spun, inertias = np.empty(local.shape), self._bodies.inertias
        for run, _, rows in self._bodies.runs:  # I_j R_jᵀ ω_j
            for i, terms in enumerate(rows):
                nonzero_terms(local[:, run], inertias[i][:, run], terms, spun[i, run])
        angular = times_columns(rotations, spun)
        arm = np.subtract(centres, origins, out=local)
        moving = cross_columns(omega, arm)
        moving += velocity  # ċ_j
        np.subtract(centres, com[:, None], out=arm)
        transfer = cross_columns(arm, moving, out=spun)
        transfer *= self._bodies.masses
        angular += transfer
        return com.T, self._bodies.in_joint_order(angular).T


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

    def in_joint_order(self, values: np.ndarray) -> np.ndarray:
        """``Σ_b values[:, b]`` (3, …) of values (3, B, …) per body, added one body after the other in the order
        of their joints (as :func:`~gaitfix.robot.columns.in_order` adds them, whatever their slots)."""
        out = values[:, self.order[0]].copy()
        for b in self.order[1:]:
            out += values[:, b]
        return out


@dataclass(frozen=True)
class Stack:
    """Joints alike computed as one over their samples side by side (:meth:`BatchKinematics._slot_placements`).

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
    """The joints of a model in stacks (:attr:`BatchKinematics._stacks`).

    Attributes:
        stacks: The stacks (:class:`Stack`) of joints 2…, parents' before children's.
        joints: The joint in each slot (J,): the universe, the root, then the stacks' members.
        slots: The slot of each joint (J,).
    """

    stacks: tuple
    joints: tuple
    slots: np.ndarray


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

    def forward(self, angles: np.ndarray, jacobian: bool = True):
        """Frame rotation (N, 3, 3), origin (N, 3) in the root frame, and its LOCAL Jacobian (N, 6, 6) or None.

        Args:
            angles: The chain's joint angles [rad] (or positions [m]), shape (N, len(joint_ids)).
        """
        pose = self.pose(np.ascontiguousarray(angles.T), jacobian)
        return (pose.frame_rotation.transpose(2, 0, 1), pose.frame_origin.T,
                None if pose.jacobian is None else pose.jacobian.transpose(2, 0, 1))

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

    One pass over P·N samples costs much less than P passes over N (a leg's pose over 2391 samples
    0.65 ms, over 4782 0.87 ms: numpy's cost per operation). The chains may differ only in the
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


@lru_cache(maxsize=16)
def for_robot(robot) -> BatchKinematics | None:
    """The (cached) :class:`BatchKinematics` of a robot's model, or None if the model is unsupported."""
    try:
        return BatchKinematics(robot.model)
    except UnsupportedModel:
        return None


@lru_cache(maxsize=32)
def _locked(robot, joints: tuple[int, ...], values: bytes):
    model = robot.model
    reference = pin.neutral(model)
    reference[[model.idx_qs[j] for j in joints]] = np.frombuffer(values)
    reduced = pin.buildReducedModel(model, list(joints), reference) if joints else model
    kept = [j for j in range(1, model.njoints) if j not in joints]
    idx_q = np.concatenate([np.arange(model.idx_qs[j], model.idx_qs[j] + model.nqs[j]) for j in kept])
    idx_v = np.concatenate([np.arange(model.idx_vs[j], model.idx_vs[j] + model.nvs[j]) for j in kept])
    try:
        return BatchKinematics(reduced), idx_q, idx_v
    except UnsupportedModel:
        return None, idx_q, idx_v


def moving_part(robot, q: np.ndarray) -> tuple[BatchKinematics | None, np.ndarray, np.ndarray]:
    """The robot's model with the joints that ``q`` (N, nq) holds still locked, for kinematics over ``q``.

    A joint whose angle is the same in every sample (an arm at its nominal posture) moves with its
    parent as one rigid body (``pin.buildReducedModel``), which gives the same CoM and momentum
    with fewer joints to compute. Returns its :class:`BatchKinematics` (None if unsupported) and
    the indices of its configuration and velocity entries in the full ``q`` and ``v``.
    """
    model = robot.model
    still = np.all(q == q[:1], axis=0)
    joints = tuple(j for j in range(2, model.njoints) if model.nqs[j] == 1 and still[model.idx_qs[j]])
    values = q[0, [model.idx_qs[j] for j in joints]].tobytes()
    return _locked(robot, joints, values)
