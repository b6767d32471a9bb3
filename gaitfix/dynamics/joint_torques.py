"""Joint torques of the detailed model following a pattern, the ground reaction shared by the feet.

Per sample ``k`` the motion's velocity and acceleration are differences of the configurations
(``pin.difference``, the trajectory padded at rest at its ends, as :mod:`gaitfix.dynamics.centroidal`):

    d_k = difference(q_k, q_{k+1}),    v_k = (d_{k−1} + d_k) / 2Δt,    a_k = (d_k − d_{k−1}) / Δt²

and inverse dynamics gives the generalised forces ``rnea(q, v, a)``, whose free-flyer rows are the
ground-reaction wrench ``(F, M)`` the motion needs. That wrench is shared by the feet in contact (by
the flags): all of it on the one foot in single support (unique); in double support the pattern does
not say how it is shared, and the least-norm split is used,

    min Σ_k |f_k|² + |m_k|² / ρ²   s.t.  Σ f_k = F,  Σ (m_k + s_k × f_k) = M

with ``m_k`` the moment about sole frame ``s_k`` and ``ρ`` = :data:`MOMENT_SCALE`: it shifts vertical
force between the feet rather than pushing each foot's centre of pressure off its sole, needs nothing
beyond the flags and the soles (no model of the contact's stiffness), and is the wrench the replay's
servos are fed, so the report's torques are those the replay asks. Each foot's wrench acts on its sole:

    τ = rnea(q, v, a) − Σ_feet J_footᵀ (f_k, m_k)        [N·m, N]

whose free-flyer rows vanish; in flight (no foot in contact) ``τ`` is ``rnea`` without its
free-flyer rows. The split jumps where a foot touches down or lifts off (its share goes from 0 to
about half in one sample): the torques of a double support's first and last samples show it.

Batched: the recursive Newton–Euler algorithm over all samples at once, in world axes (``λ(j)``
the parent of joint ``j``, ``s_j`` its unit axis in the world, ``r_j = p_j − p_λ(j)``):

    ω_j = ω_λ + s_j q̇_j,    α_j = α_λ + (ω_λ × s_j) q̇_j + s_j q̈_j,
    a_j = a_λ + α_λ × r_j + ω_λ × (ω_λ × r_j)        (origin's acceleration; the root's includes −g)
    f_j = m_j ä_cj,   n_j = I_j α_j + ω_j × I_j ω_j   (at the body's CoM c_j),  N_j = n_j + c_j × f_j

then the wrenches about the world origin summed from the leaves (the feet's ``−(f_k, m_k + s_k × f_k)``
added to their sole's body) and ``τ_j = s_j · (N_j − p_j × F_j)``. The root must be a free flyer and the
other joints 1-DoF revolute; other models are computed by Pinocchio sample by sample.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import pinocchio as pin

from gaitfix.geometry.columns import cross_columns, dot, right_times, rotated, times_columns, transposed_times
from gaitfix.geometry.lie import free_flyer_steps_columns, quaternion_matrix_columns, sin_cos, skew
from gaitfix.model.config import SIDES
from gaitfix.model.robot import joint_motions

MOMENT_SCALE = 0.02
"""[m] ρ: a moment of ρ·f about a sole costs as much as a force f in the double-support split."""


def contact_flags(pattern) -> np.ndarray:
    """The feet's contact flags (N, 2) bool in the order of :data:`~gaitfix.model.config.SIDES`."""
    return np.stack([pattern.foot(side).contact for side in SIDES], axis=1)


def joint_torques(robot, q: np.ndarray, contact: np.ndarray, dt: float) -> np.ndarray:
    """The generalised forces minus the ground reaction (module docstring) of the trajectory ``q`` (N, nq),
    padded at rest at both ends, with contact flags ``contact`` (N, 2) and sample period ``dt`` [s]:
    shape (N, nv), free-flyer rows 0, then the joint torques [N·m]."""
    return stretch_torques(robot, q, contact, dt, 0, len(q))


def stretch_torques(robot, q: np.ndarray, contact: np.ndarray, dt: float, start: int, stop: int) -> np.ndarray:
    """Rows ``start`` … ``stop − 1`` of :func:`joint_torques` of a longer trajectory, whose rows around them
    in ``q`` (M, nq) are their neighbours (one each side is needed; where ``q`` ends, the trajectory is
    padded at rest as :func:`joint_torques` pads it); ``contact`` (stop − start, 2) their flags."""
    before, after = int(start == 0), int(stop == len(q))
    rows = q[start - 1 + before:stop + 1 - after]
    rows = np.concatenate([rows[:1]] * before + [rows] + [rows[-1:]] * after)
    steps = _differences(robot.model, rows)
    step = dt if dt > 0 else 1.0  # one sample (dt 0) is at rest: its differences are 0
    v = (steps[:-1] + steps[1:]) / (2.0 * step)
    a = (steps[1:] - steps[:-1]) / step**2
    return inverse_dynamics(robot, rows[1:-1], v, a, contact)


def _differences(model: pin.Model, q: np.ndarray) -> np.ndarray:
    """``pin.difference(q_k, q_{k+1})`` (N − 1, nv), batched for a free flyer and 1-DoF joints."""
    if _batched(model):
        out = np.empty((len(q) - 1, model.nv))
        out[:, :6] = free_flyer_steps_columns(np.ascontiguousarray(q[:, :7].T), 1).T
        np.subtract(q[1:, 7:], q[:-1, 7:], out=out[:, 6:])
        return out
    return np.array([pin.difference(model, q[k], q[k + 1]) for k in range(len(q) - 1)])


@lru_cache(maxsize=16)
def _tree_of(robot) -> "_Tree | None":
    """The (cached) :class:`_Tree` of a robot's model, or None when :func:`_batched` says no."""
    return _Tree(robot.model) if _batched(robot.model) else None


def _batched(model: pin.Model) -> bool:
    """Whether the root is a free flyer and every other joint 1-DoF revolute (what :class:`_Tree` computes)."""
    if model.njoints < 2 or model.joints[1].shortname() != "JointModelFreeFlyer":
        return False
    if not all(model.nqs[j] == 1 and model.nvs[j] == 1 for j in range(2, model.njoints)):
        return False
    return all(revolute for _, revolute in joint_motions(model, range(2, model.njoints)).values())


def inverse_dynamics(robot, q: np.ndarray, v: np.ndarray, a: np.ndarray, contact: np.ndarray) -> np.ndarray:
    """``rnea(q, v, a) − Σ_feet J_footᵀ (f_k, m_k)`` per sample (N, nv), free-flyer rows 0 (module docstring),
    of configurations ``q`` (N, nq), velocities ``v`` and accelerations ``a`` (N, nv), flags ``contact`` (N, 2)."""
    model = robot.model
    if len(q) == 0:
        return np.zeros((0, model.nv))
    tree = _tree_of(robot)
    if tree is None:
        return _per_sample(robot, q, v, a, contact)
    poses = tree.poses(q.T)
    forces, moments = tree.body_wrenches(poses, v.T, a.T)  # (J, 3, N) each, about the world origin
    total_force, total_moment = forces[1:].sum(axis=0), moments[1:].sum(axis=0)
    soles = {}
    for side in SIDES:
        frame = model.frames[robot.legs[side].sole_frame]
        rotation, origin = poses[0][frame.parentJoint], poses[1][frame.parentJoint]
        soles[side] = (frame.parentJoint, origin + rotated(rotation, frame.placement.translation))
    feet = split_wrenches(total_force.T, total_moment.T, [soles[side][1].T for side in SIDES], contact)
    for side, (f, m) in zip(SIDES, feet):
        joint, sole = soles[side]
        forces[joint] -= f.T
        moments[joint] -= m.T + cross_columns(sole, f.T)
    return tree.torques(poses, forces, moments).T


def split_wrenches(force: np.ndarray, moment: np.ndarray, soles: list[np.ndarray],
                   contact: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """Per foot of :data:`~gaitfix.model.config.SIDES`, ``(f [N], m about its sole [N·m])`` (N, 3) each, world
    axes: the ground-reaction ``force`` (N, 3) and ``moment`` about the world origin (N, 3) shared by the feet
    in contact (``contact`` (N, 2)) at sole origins ``soles`` (2 of (N, 3)) [m], as :func:`split_wrench`."""
    n = len(force)
    out = [(np.zeros((n, 3)), np.zeros((n, 3))) for _ in SIDES]
    for i in range(2):
        alone = contact[:, i] & ~contact[:, 1 - i]
        out[i][0][alone] = force[alone]
        out[i][1][alone] = moment[alone] - np.cross(soles[i][alone], force[alone])
    both = contact[:, 0] & contact[:, 1]
    if np.any(both):
        count = int(np.count_nonzero(both))
        rows = np.zeros((count, 6, 12))
        for i in range(2):
            rows[:, :3, 6 * i:6 * i + 3] = np.eye(3)
            rows[:, 3:, 6 * i:6 * i + 3] = skew(soles[i][both])
            rows[:, 3:, 6 * i + 3:6 * i + 6] = np.eye(3)
        weight = np.tile(np.r_[np.ones(3), np.full(3, MOMENT_SCALE**2)], 2)  # inverse cost
        wanted = np.concatenate([force[both], moment[both]], axis=1)
        normal = np.einsum("nij,j,nkj->nik", rows, weight, rows)
        solution = weight * np.einsum("nji,nj->ni", rows, np.linalg.solve(normal, wanted[..., None])[..., 0])
        for i in range(2):
            out[i][0][both] = solution[:, 6 * i:6 * i + 3]
            out[i][1][both] = solution[:, 6 * i + 3:6 * i + 6]
    return out


def split_wrench(force: np.ndarray, moment: np.ndarray, soles: list[np.ndarray]) -> list[np.ndarray]:
    """One sample's least-norm split: per sole, ``(f [N], m about the sole origin [N·m])`` (6,) in world axes.

    They sum to ``force`` (3,) and, about the world origin, to ``moment`` (3,); ``soles`` are 1 or 2 sole origins (3,) [m].
    """
    if len(soles) == 1:
        return [np.concatenate([force, moment - np.cross(soles[0], force)])]
    rows = np.zeros((6, 6 * len(soles)))
    for i, sole in enumerate(soles):
        rows[:3, 6 * i:6 * i + 3] = np.eye(3)
        rows[3:, 6 * i:6 * i + 3] = pin.skew(sole)
        rows[3:, 6 * i + 3:6 * i + 6] = np.eye(3)
    weight = np.tile(np.r_[np.ones(3), np.full(3, MOMENT_SCALE**2)], len(soles))  # inverse cost
    solution = weight * (rows.T @ np.linalg.solve((rows * weight) @ rows.T, np.concatenate([force, moment])))
    return [solution[6 * i:6 * i + 6] for i in range(len(soles))]


def _per_sample(robot, q: np.ndarray, v: np.ndarray, a: np.ndarray, contact: np.ndarray) -> np.ndarray:
    """:func:`inverse_dynamics` by Pinocchio, one sample at a time (any model)."""
    model = robot.model
    data = model.createData()
    tau = np.zeros((len(q), model.nv))
    for k in range(len(q)):
        full = pin.rnea(model, data, q[k], v[k], a[k]).copy()
        sides = [side for side, flag in zip(SIDES, contact[k]) if flag]
        if sides:
            pin.computeJointJacobians(model, data, q[k])
            pin.updateFramePlacements(model, data)
            wrench = data.oMi[1].act(pin.Force(full[:6]))  # needed ground reaction, world axes, about the origin
            soles = [data.oMf[robot.legs[side].sole_frame].translation for side in sides]
            for side, foot_wrench in zip(sides, split_wrench(wrench.linear, wrench.angular, soles)):
                jacobian = pin.getFrameJacobian(model, data, robot.legs[side].sole_frame, pin.LOCAL_WORLD_ALIGNED)
                full -= jacobian.T @ foot_wrench
        full[:6] = 0.0
        tau[k] = full
    return tau


class _Tree:
    """The model's joints as the batched recursion of the module docstring needs them; arrays samples last
    (vectors (3, N), rotations (3, 3, N): :mod:`gaitfix.geometry.columns`, term by term, so that a sample's
    result does not depend on the others in the batch)."""

    def __init__(self, model: pin.Model):
        self.model = model
        motions = joint_motions(model, range(2, model.njoints))
        self.axes = {j: motions[j][0] for j in motions}
        self.turns = {j: (skew(axis), skew(axis) @ skew(axis)) for j, axis in self.axes.items()}  # [a]ₓ, [a]ₓ²
        self.gravity = -np.asarray(model.gravity.linear)[:, None]

    def poses(self, q: np.ndarray) -> tuple[list, list]:
        """World rotations (3, 3, N), origins (3, N) and joint axes (3, N) per joint (index 0 unused; the root
        has no axis) of configurations (nq, N)."""
        model = self.model
        rotations, origins, axes = [None] * model.njoints, [None] * model.njoints, [None] * model.njoints
        rotations[1] = quaternion_matrix_columns(np.ascontiguousarray(q[3:7]))
        origins[1] = q[:3]
        for j in range(2, model.njoints):
            parent, placement = model.parents[j], model.jointPlacements[j]
            cross, square = self.turns[j]
            fixed = right_times(rotations[parent], placement.rotation)  # R_λ X_j
            sin, cos = sin_cos(q[model.idx_qs[j]])
            rotations[j] = fixed + sin * right_times(fixed, cross) + (1.0 - cos) * right_times(fixed, square)
            origins[j] = origins[parent] + rotated(rotations[parent], placement.translation)
            axes[j] = rotated(fixed, self.axes[j])  # R_λ X_j exp(θ[a]ₓ) a = R_λ X_j a
        return rotations, origins, axes

    def body_wrenches(self, poses: tuple[list, list, list], v: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Each body's ``(f_j, N_j)`` about the world origin (J, 3, N) each (index 0 zero), of velocities and
        accelerations (nv, N)."""
        model, (rotations, origins, axes) = self.model, poses
        n = v.shape[1]
        forces, moments = np.zeros((model.njoints, 3, n)), np.zeros((model.njoints, 3, n))
        omega, alpha, accel = [None] * model.njoints, [None] * model.njoints, [None] * model.njoints
        root = rotations[1]
        omega[1] = times_columns(root, v[3:6])
        alpha[1] = times_columns(root, a[3:6])
        accel[1] = times_columns(root, a[:3] + cross_columns(v[3:6], v[:3])) + self.gravity
        for j in range(1, model.njoints):
            if j > 1:
                parent, iv = model.parents[j], model.idx_vs[j]
                axis = axes[j]
                lever = origins[j] - origins[parent]
                omega[j] = omega[parent] + axis * v[iv]
                alpha[j] = alpha[parent] + cross_columns(omega[parent], axis) * v[iv] + axis * a[iv]
                accel[j] = (accel[parent] + cross_columns(alpha[parent], lever)
                            + cross_columns(omega[parent], cross_columns(omega[parent], lever)))
            inertia = model.inertias[j]
            if inertia.mass == 0.0:
                continue
            offset = rotated(rotations[j], inertia.lever)
            centre_accel = (accel[j] + cross_columns(alpha[j], offset)
                            + cross_columns(omega[j], cross_columns(omega[j], offset)))
            omega_body = transposed_times(rotations[j], omega[j])  # body axes: I_j constant there
            spin = _constant_times(inertia.inertia, omega_body)
            moment_body = _constant_times(inertia.inertia, transposed_times(rotations[j], alpha[j]))
            moment_body += cross_columns(omega_body, spin)
            forces[j] = inertia.mass * centre_accel
            moments[j] = times_columns(rotations[j], moment_body) + cross_columns(origins[j] + offset, forces[j])
        return forces, moments

    def torques(self, poses: tuple[list, list, list], forces: np.ndarray, moments: np.ndarray) -> np.ndarray:
        """The joint torques (nv, N), free-flyer rows 0, of the body wrenches summed from the leaves (in place)."""
        model, origins, axes = self.model, poses[1], poses[2]
        tau = np.zeros((model.nv, forces.shape[2]))
        for j in range(model.njoints - 1, 1, -1):
            parent = model.parents[j]
            tau[model.idx_vs[j]] = dot(axes[j], moments[j] - cross_columns(origins[j], forces[j]))
            forces[parent] += forces[j]
            moments[parent] += moments[j]
        return tau


def _constant_times(matrix: np.ndarray, vector: np.ndarray) -> np.ndarray:
    """``X v`` of one matrix (3, 3) and vectors (3, N), term by term."""
    out = matrix[:, :1] * vector[0]
    for k in (1, 2):
        out += matrix[:, k:k + 1] * vector[k]
    return out
