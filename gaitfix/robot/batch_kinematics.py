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
Long patterns are processed in chunks of :data:`CHUNK` samples.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import pinocchio as pin

from gaitfix.robot.lie import quaternion_matrix, skew

CHUNK = 4096
"""Samples per chunk: bounds the memory of the per-joint arrays (N, 3, 3)."""


class UnsupportedModel(Exception):
    """The model has a joint the batched kinematics does not handle (not a free-flyer root, not 1-DoF)."""


def _axis(model: pin.Model, joint_id: int) -> tuple[np.ndarray, bool]:
    """Unit axis of a 1-DoF joint in its own frame, and whether it is revolute."""
    from gaitfix.robot.model import joint_axis

    data = model.createData()
    pin.computeJointJacobians(model, data, pin.neutral(model))
    jac = pin.getJointJacobian(model, data, joint_id, pin.LOCAL)[:, model.idx_vs[joint_id]]
    return joint_axis(model, joint_id), bool(np.linalg.norm(jac[3:]) > 1e-9)


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a × b`` of vectors (N, 3) (``np.cross`` without its axis handling)."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    out[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    out[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    return out


def times(rotation: np.ndarray, constant: np.ndarray) -> np.ndarray:
    """``R C`` for rotations (N, 3, 3) and one matrix (3, 3) → (N, 3, 3), or one vector (3,) → (N, 3)."""
    n = len(rotation)
    product = rotation.reshape(3 * n, 3) @ constant
    return product.reshape(n, 3, 3) if constant.ndim == 2 else product.reshape(n, 3)


def apply(rotation: np.ndarray, vector: np.ndarray) -> np.ndarray:
    """``R_k v_k`` per sample: rotations (N, 3, 3), vectors (N, 3)."""
    return np.einsum("nij,nj->ni", rotation, vector)


def apply_transposed(rotation: np.ndarray, vector: np.ndarray) -> np.ndarray:
    """``R_kᵀ v_k`` per sample: rotations (N, 3, 3), vectors (N, 3)."""
    return np.einsum("nji,nj->ni", rotation, vector)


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
        self.axis, self.revolute, self.sin_term, self.cos_term, self.aligned = {}, {}, {}, {}, {}
        self.unbounded = set()  # continuous joints: q = (cos θ, sin θ)
        for j in range(2, model.njoints):
            kind = model.joints[j].shortname()
            if kind.startswith("JointModelRUB") and model.joints[j].nq == 2:
                self.unbounded.add(j)
            elif model.joints[j].nq != 1 or model.joints[j].nv != 1:
                raise UnsupportedModel(f"joint {model.names[j]!r} ({kind}) is not 1-DoF")
            axis, revolute = _axis(model, j)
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

    def child_pose(self, j: int, rotation: np.ndarray, origin: np.ndarray, angle: np.ndarray):
        """World rotation (N, 3, 3) and origin (N, 3) of joint ``j`` at angles (N,), its parent at ``(rotation, origin)``."""
        origin = origin + times(rotation, self.translation[j])
        if not self.revolute[j]:
            rotation = times(rotation, self.rotation[j])
            return rotation, origin + times(rotation, self.axis[j]) * angle[:, None]
        if j in self.aligned:
            return self._aligned_child(j, rotation, angle), origin
        s, c = np.sin(angle)[:, None, None], (1.0 - np.cos(angle))[:, None, None]
        flat = rotation.reshape(-1, 3)
        child = (flat @ self.rotation[j]).reshape(rotation.shape)
        child += s * (flat @ self.sin_term[j]).reshape(rotation.shape)
        child += c * (flat @ self.cos_term[j]).reshape(rotation.shape)
        return child, origin

    def _aligned_child(self, j: int, rotation: np.ndarray, angle: np.ndarray) -> np.ndarray:
        """``R X_j(θ)`` for a joint about a coordinate axis ``σ e_i``: columns i+1, i+2 turn by σθ."""
        axis, sign, plain = self.aligned[j]
        if not plain:
            rotation = times(rotation, self.rotation[j])
        s, c = (sign * np.sin(angle))[:, None], np.cos(angle)[:, None]
        a, b = (axis + 1) % 3, (axis + 2) % 3
        column_a, column_b = rotation[:, :, a], rotation[:, :, b]
        child = np.empty((len(angle), 3, 3))
        child[:, :, axis] = rotation[:, :, axis]
        np.multiply(c, column_a, out=child[:, :, a])
        child[:, :, a] += s * column_b
        np.multiply(c, column_b, out=child[:, :, b])
        child[:, :, b] -= s * column_a
        return child

    def angle(self, q: np.ndarray, j: int) -> np.ndarray:
        """Joint ``j``'s angle [rad] (or position [m]) in configurations q (N, nq), shape (N,)."""
        i = self.idx_q[j]
        return np.arctan2(q[:, i + 1], q[:, i]) if j in self.unbounded else q[:, i]

    def placements(self, q: np.ndarray) -> tuple[list, list]:
        """World rotations (N, 3, 3) and origins (N, 3) of every joint (index 0: the universe) for q (N, nq)."""
        n = len(q)
        rotations, origins = [np.broadcast_to(np.eye(3), (n, 3, 3))], [np.zeros((n, 3))]
        rotations.append(self.rotation[1] @ quaternion_matrix(q[:, 3:7]))
        origins.append(self.translation[1] + q[:, :3] @ self.rotation[1].T)
        for j in range(2, self.njoints):
            parent = self.parents[j]
            rotation, origin = self.child_pose(j, rotations[parent], origins[parent], self.angle(q, j))
            rotations.append(rotation)
            origins.append(origin)
        return rotations, origins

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
        rotations, origins = self.placements(q)
        first = sum(self.mass[j] * (origins[j] + times(rotations[j], self.lever[j])) for j in range(1, self.njoints))
        return first / self.total_mass

    def centroidal(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """CoM [m] and centroidal angular momentum [kg·m²/s], each (N, 3), for q (N, nq) and v (N, nv)."""
        parts = [self._centroidal(q[i:i + CHUNK], v[i:i + CHUNK]) for i in range(0, len(q), CHUNK)]
        return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])

    def _centroidal(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        rotations, origins = self.placements(q)
        n = len(q)
        omega, velocity = [np.zeros((n, 3))], [np.zeros((n, 3))]
        omega.append(apply(rotations[1], v[:, 3:6]))
        velocity.append(apply(rotations[1], v[:, :3]))
        for j in range(2, self.njoints):
            parent, rate = self.parents[j], v[:, self.idx_v[j], None]
            axis = times(rotations[j], self.axis[j])
            w = omega[parent]
            lin = velocity[parent] + cross(w, origins[j] - origins[parent])
            if self.revolute[j]:
                w = w + axis * rate
            else:
                lin = lin + axis * rate
            omega.append(w)
            velocity.append(lin)
        bodies = range(1, self.njoints)
        centres = {j: origins[j] + times(rotations[j], self.lever[j]) for j in bodies}
        com = sum(self.mass[j] * centres[j] for j in bodies) / self.total_mass
        angular = np.zeros((n, 3))
        for j in bodies:
            r = rotations[j]
            angular += apply(r, apply_transposed(r, omega[j]) @ self.inertia[j])
            com_velocity = velocity[j] + cross(omega[j], centres[j] - origins[j])
            angular += self.mass[j] * cross(centres[j] - com, com_velocity)
        return com, angular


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

    def forward(self, angles: np.ndarray, jacobian: bool = True):
        """Frame rotation (N, 3, 3), origin (N, 3) in the root frame, and its LOCAL Jacobian (N, 6, 6) or None.

        Args:
            angles: The chain's joint angles [rad] (or positions [m]), shape (N, len(joint_ids)).
        """
        n, batch = len(angles), self.batch
        rotation = np.broadcast_to(self.base_rotation, (n, 3, 3))
        origin = np.broadcast_to(self.base_translation, (n, 3))
        axes, origins = [], []
        for i, j in enumerate(self.joint_ids):
            rotation, origin = batch.child_pose(j, rotation, origin, angles[:, i])
            axes.append(times(rotation, batch.axis[j]))
            origins.append(origin)
        frame_origin = origin + times(rotation, self.frame_translation)
        frame_rotation = times(rotation, self.frame_rotation)
        if not jacobian:
            return frame_rotation, frame_origin, None
        m = len(self.joint_ids)
        world = np.zeros((n, 3, 2 * m))  # columns: linear parts, then angular parts
        for i, j in enumerate(self.joint_ids):
            if batch.revolute[j]:
                world[:, :, i] = cross(axes[i], frame_origin - origins[i])
                world[:, :, m + i] = axes[i]
            else:
                world[:, :, i] = axes[i]
        local = np.einsum("nji,njk->nik", frame_rotation, world)
        return frame_rotation, frame_origin, np.concatenate([local[:, :, :m], local[:, :, m:]], axis=1)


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
