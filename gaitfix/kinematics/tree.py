"""Forward kinematics, CoM and centroidal momentum of N configurations at once, in numpy.

Pinocchio evaluates one configuration per call, with Python and binding overhead each
(docs/performance.md, "Kinematics"); a gait pattern has thousands. Here every joint's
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
(``tests/kinematics/test_tree.py`` checks them to 1e-12). The root must be a
free flyer (``[x, y, z, qx, qy, qz, qw]``, velocity ``(v, ω)`` in its own
frame) and every other joint 1-DoF revolute (bounded or continuous) or prismatic; otherwise
:class:`UnsupportedModel` is raised and callers use Pinocchio per sample.
Long patterns are processed in chunks of :data:`CHUNK` samples. Joints alike (a biped's mirrored
legs and arms: the same kinds, axes and placement rotations down their subtrees) are computed as one
joint over their samples side by side (:mod:`gaitfix.kinematics.joint_stacks`), with the same products
per sample. Joints a pattern holds still can be locked into their parents first (:func:`moving_part`).
One chain's pose and Jacobian (the legs' IK) are in :mod:`gaitfix.kinematics.chain`.

Inside, arrays carry the samples last, with the products of
:mod:`gaitfix.geometry.columns` (term by term: a sample's result does not depend,
even in its last bit, on the other samples in the batch).
"""

from __future__ import annotations

from functools import cached_property, lru_cache

import numpy as np
import pinocchio as pin

from gaitfix.geometry.columns import cross_columns, right_times, rotated, times_columns, transposed_times
from gaitfix.geometry.lie import skew
from gaitfix.kinematics.joint_stacks import Bodies, Stacks, nonzero_terms
from gaitfix.model.robot import joint_motions
from gaitfix.numerics.chunks import chunks

CHUNK = 4096
"""Samples per chunk: bounds the memory of the per-joint arrays (3, 3, J, N)."""


class UnsupportedModel(Exception):
    """The model has a joint the batched kinematics does not handle (not a free-flyer root, not 1-DoF)."""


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
        self.plain_root = bool(np.array_equal(self.rotation[1], np.eye(3)) and not self.translation[1].any())
        """Whether the root joint's placement is the identity."""

    def child_columns(self, j: int, rotation: np.ndarray, origin: np.ndarray, angle: np.ndarray,
                      out: tuple[np.ndarray, np.ndarray], sines: tuple,
                      translation: np.ndarray | None = None):
        """World rotation and origin of joint ``j`` at angles (…, N), its parent's rotation (3, 3, …, N) and
        origin (3, …, N) given (samples last; ``…``: the members of a stack of joints,
        :mod:`gaitfix.kinematics.joint_stacks`); written to ``out`` (rotation, origin) and returned. ``sines``:
        the angles' ``(sin, cos)``; ``translation``: the placement's translation (3, N) per sample (a
        stack of chains, :func:`~gaitfix.kinematics.chain.stack_chains`) or (3, w, 1) per member of
        a stack of joints, instead of the joint's own."""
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

    def placements_columns(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World rotations (3, 3, J, N) and origins (3, J, N) of every joint (index 0: the universe) for
        q (N, nq), samples last."""
        rotations, origins = self._stacks.placements(self, q)
        slots = self._stacks.slots
        if np.array_equal(slots, np.arange(self.njoints)):
            return rotations, origins
        return rotations[:, :, slots], origins[:, slots]

    @cached_property
    def _stacks(self) -> Stacks:
        """The joints in stacks of joints alike (:meth:`~gaitfix.kinematics.joint_stacks.Stacks.of`)."""
        return Stacks.of(self)

    @cached_property
    def _bodies(self) -> Bodies:
        """The bodies' constants in the shapes the batched sums take (:class:`~gaitfix.kinematics.joint_stacks.Bodies`)."""
        return Bodies.of(self, self._stacks)

    def com(self, q: np.ndarray) -> np.ndarray:
        """Centre of mass [m] (N, 3), as ``pin.centerOfMass``."""
        return np.concatenate([self._com(q[rows]) for rows in chunks(len(q), CHUNK)])

    def _com(self, q: np.ndarray) -> np.ndarray:
        rotations, origins = self._stacks.placements(self, q)
        return self._centres(rotations, origins)[1].T

    def _centres(self, rotations: np.ndarray, origins: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The bodies' CoMs ``c_j = p_j + R_j l_j`` (3, J − 1, N) of the joints in slots 1… and the whole CoM (3, N)
        (summed in the joints' order), samples last, from :meth:`~gaitfix.kinematics.joint_stacks.Stacks.placements`
        (slot order); the lever's zero components left out, run by run of bodies
        (:class:`~gaitfix.kinematics.joint_stacks.Bodies`)."""
        bodies, centres = self._bodies, np.empty(origins[:, 1:].shape)
        columns = rotations[:, :, 1:].swapaxes(0, 1)  # columns[k]: the bodies' k-th columns R_j e_k
        for run, levers, _ in bodies.runs:
            nonzero_terms(columns[:, :, run], bodies.levers[:, run], levers, centres[:, run])
        centres += origins[:, 1:]
        return centres, bodies.in_joint_order(bodies.masses * centres) / self.total_mass

    def centroidal(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """CoM [m] and centroidal angular momentum [kg·m²/s], each (N, 3), for q (N, nq) and v (N, nv)."""
        parts = [self._centroidal(q[rows], v[rows]) for rows in chunks(len(q), CHUNK)]
        return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])

    def _centroidal(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        rotations, origins = self._stacks.placements(self, q)
        omega, velocity = self._stacks.velocities(self, rotations, origins, v)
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


def moving_part(robot, q: np.ndarray, lockable: np.ndarray | None = None
                ) -> tuple[BatchKinematics | None, np.ndarray, np.ndarray]:
    """The robot's model with the joints that ``q`` (N, nq) holds still locked, for kinematics over ``q``.

    A joint whose angle is the same in every sample (an arm at its nominal posture) moves with its
    parent as one rigid body (``pin.buildReducedModel``), which gives the same CoM and momentum
    with fewer joints to compute. Returns its :class:`BatchKinematics` (None if unsupported) and
    the indices of its configuration and velocity entries in the full ``q`` and ``v``.
    ``lockable`` (nq,) bool, if given, limits the locked joints to those it marks (a stretch of a
    longer trajectory locks only what the whole holds still: which joints are locked changes the
    last bits).
    """
    model = robot.model
    still = np.all(q == q[:1], axis=0)
    if lockable is not None:
        still &= lockable
    joints = tuple(j for j in range(2, model.njoints) if model.nqs[j] == 1 and still[model.idx_qs[j]])
    values = q[0, [model.idx_qs[j] for j in joints]].tobytes()
    return _locked(robot, joints, values)
