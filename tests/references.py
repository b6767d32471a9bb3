"""Forms of gaitfix's batched helpers that only the tests use: one value at a time, samples first, or
sums in a stated order. Each is the reference a test compares the production form against (or a
convenience of the tests); none has a caller in ``gaitfix/``."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from gaitfix.geometry.lie import (
    log3_columns,
    log6_columns,
    matrix_rpy_columns,
    quaternion_matrix_columns,
    relative_columns,
    rpy_matrix,
)
from gaitfix.geometry.polygons import margins


def in_order(values: np.ndarray) -> np.ndarray:
    """``Σ_j values[:, j]`` of an array (3, J, …), added one j after the other: numpy's ``sum`` adds a long
    axis pairwise when it is contiguous (a batch of one sample), which rounds differently."""
    out = values[:, 0].copy()
    for j in range(1, values.shape[1]):
        out += values[:, j]
    return out


def log3(rotation: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotation vectors ω (N, 3) [rad] of rotations (N, 3, 3), and their angles θ (N,)
    (:func:`~gaitfix.geometry.lie.log3_columns` samples first)."""
    omega, theta = log3_columns(np.moveaxis(rotation, 0, -1))
    return omega.T, theta


def quaternion_matrix(quaternion: np.ndarray) -> np.ndarray:
    """Rotation matrices (N, 3, 3) of quaternions (N, 4) ``(x, y, z, w)``
    (:func:`~gaitfix.geometry.lie.quaternion_matrix_columns` samples first)."""
    return np.moveaxis(quaternion_matrix_columns(quaternion.T), -1, 0)


def matrix_rpy(rotation: np.ndarray) -> np.ndarray:
    """Roll-pitch-yaw (N, 3) [rad] of rotations (N, 3, 3) (:func:`~gaitfix.geometry.lie.matrix_rpy_columns`
    samples first)."""
    return np.moveaxis(matrix_rpy_columns(np.moveaxis(rotation, 0, -1)), 0, -1)


def free_flyer_difference(q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
    """``pin.difference`` of free-flyer configurations (N, 7) ``[x, y, z, qx, qy, qz, qw]``: log6(M0⁻¹ M1), (N, 6)
    (what :func:`~gaitfix.geometry.lie.free_flyer_steps_columns` takes between samples ``lag`` apart)."""
    rotation, translation = relative(quaternion_matrix(q0[:, 3:]), q0[:, :3], quaternion_matrix(q1[:, 3:]), q1[:, :3])
    return log6(rotation, translation)


def poses_to_se3(position: np.ndarray, rpy: np.ndarray) -> list[pin.SE3]:
    """World poses from positions (N, 3) [m] and roll-pitch-yaw (N, 3) [rad]."""
    return [pin.SE3(r, p) for p, r in zip(position, rpy_matrix(rpy))]


def frame_placement(batch, rotations: list, origins: list, frame_id: int) -> tuple[np.ndarray, np.ndarray]:
    """World rotation (N, 3, 3) and origin (N, 3) of a frame, from
    :meth:`~gaitfix.kinematics.tree.BatchKinematics.placements` of ``batch``."""
    frame = batch.model.frames[frame_id]
    j = frame.parentJoint
    return (np.einsum("nij,jk->nik", rotations[j], np.array(frame.placement.rotation)),
            origins[j] + np.einsum("nij,j->ni", rotations[j], np.array(frame.placement.translation)))


def signed_distances(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Signed distances [m] of many points (K, 2) to one convex CCW polygon (M, 2), shape (K,): positive
    inside, negative outside (:func:`~gaitfix.geometry.polygons.margins` with the one polygon for each)."""
    return margins([polygon] * len(points), np.asarray(points, dtype=float))[0]


def signed_distance(point: np.ndarray, polygon: np.ndarray) -> float:
    """Distance [m] from ``point`` (2,) to the edge of a convex CCW ``polygon`` (M, 2): positive inside,
    negative outside, zero on the edge."""
    return float(signed_distances(np.asarray(point, dtype=float)[None], polygon)[0])


def log6(rotation: np.ndarray, translation: np.ndarray) -> np.ndarray:
    """Twists ``(v, ω)`` (N, 6) of rigid motions (R (N, 3, 3), p (N, 3)), as ``pin.log6(M).vector``
    (:func:`~gaitfix.geometry.lie.log6_columns` samples first)."""
    return log6_columns(np.moveaxis(rotation, 0, -1), translation.T).T


def relative(rotation0, translation0, rotation1, translation1) -> tuple[np.ndarray, np.ndarray]:
    """``M0⁻¹ M1`` of two batches of rigid motions: rotation (N, 3, 3) and translation (N, 3)
    (:func:`~gaitfix.geometry.lie.relative_columns` samples first)."""
    rotation, translation = relative_columns(np.moveaxis(rotation0, 0, -1), translation0.T,
                                             np.moveaxis(rotation1, 0, -1), translation1.T)
    return np.moveaxis(rotation, -1, 0), translation.T


def placements(batch, q: np.ndarray) -> tuple[list, list]:
    """World rotations (N, 3, 3) and origins (N, 3) of every joint (index 0: the universe) for q (N, nq)
    (views of :meth:`~gaitfix.kinematics.tree.BatchKinematics.placements_columns` of ``batch``)."""
    rotations, origins = batch.placements_columns(q)
    return ([np.moveaxis(rotations[:, :, j], -1, 0) for j in range(batch.njoints)],
            [origins[:, j].T for j in range(batch.njoints)])


def forward(chain, angles: np.ndarray, jacobian: bool = True):
    """Frame rotation (N, 3, 3), origin (N, 3) in the root frame, and its LOCAL Jacobian (N, 6, 6) or None,
    of a :class:`~gaitfix.kinematics.chain.ChainKinematics` at angles (N, joints) [rad]
    (:meth:`~gaitfix.kinematics.chain.ChainKinematics.pose` samples first)."""
    pose = chain.pose(np.ascontiguousarray(angles.T), jacobian)
    return (pose.frame_rotation.transpose(2, 0, 1), pose.frame_origin.T,
            None if pose.jacobian is None else pose.jacobian.transpose(2, 0, 1))
