"""Vectors and rotations of N samples at once, stored components first, samples last.

A vector array is (3, …, N), a rotation array (3, 3, …, N): each component is a contiguous
row of N values, numpy's fast case (docs/performance.md). Products are written term by term, without BLAS and without pairwise sums, so that
a sample's result does not depend, even in its last bit, on the other samples in the batch
(:mod:`gaitfix.kinematics.tree` and the stages built on it rely on it).
"""

from __future__ import annotations

import numpy as np


def cross_columns(a: np.ndarray, b: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """``a × b`` of vectors stored components first, samples last: shapes (3, …) (broadcast)."""
    shape = np.broadcast_shapes(a.shape[1:], b.shape[1:])
    out = np.empty((3,) + shape) if out is None else out
    term = np.empty(shape)
    for i in range(3):
        j, k = (i + 1) % 3, (i + 2) % 3
        np.multiply(a[j], b[k], out=out[i])
        out[i] -= np.multiply(a[k], b[j], out=term)
    return out


def times_columns(rotation: np.ndarray, vector: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """``R v`` of rotations (3, 3, N) (or (3, 3, …, N)) and vectors (3, …, N), components first."""
    return _combine(_spread(rotation, vector), vector, out, transposed=False)


def transposed_times(rotation: np.ndarray, vector: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """``Rᵀ v`` of rotations (3, 3, N) (or (3, 3, …, N)) and vectors (3, …, N), components first."""
    return _combine(_spread(rotation, vector), vector, out, transposed=True)


def _combine(rotation: np.ndarray, vector: np.ndarray, out, transposed: bool) -> np.ndarray:
    """``Σ_k R[:, k] v[k]`` (or ``Σ_k R[k] v[k]``), the three components at once, term after term."""
    shape = np.broadcast_shapes(rotation.shape[2:], vector.shape[1:])
    out = np.empty((3,) + shape) if out is None else out
    term = np.empty((3,) + shape)
    matrix = rotation.swapaxes(0, 1) if transposed else rotation
    np.multiply(matrix[:, 0], vector[0], out=out)
    for k in (1, 2):
        np.multiply(matrix[:, k], vector[k], out=term)
        out += term
    return out


def rotated(rotation: np.ndarray, vector: np.ndarray) -> np.ndarray:
    """``R v`` of rotations (3, 3, …) and one vector (3,), components first: ``Σ_k R[:, k] v_k``, term by term
    (BLAS would round a sample differently with the size of the batch around it)."""
    terms = np.flatnonzero(vector)
    if not len(terms):
        return np.zeros(rotation.shape[:1] + rotation.shape[2:])
    out = rotation[:, terms[0]] * vector[terms[0]]
    for k in terms[1:]:
        out += rotation[:, k] * vector[k]
    return out


def right_times(rotation: np.ndarray, constant: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """``R X`` of rotations (3, 3, …) and one matrix X (3, 3), components first, term by term."""
    out = np.empty(rotation.shape) if out is None else out
    for k in range(3):
        out[:, k] = rotated(rotation, constant[:, k])
    return out


def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``Σ_k a_k b_k`` (…) of two arrays (m, …) (broadcast), one term after the other."""
    out = a[0] * b[0]
    for k in range(1, len(a)):
        out += a[k] * b[k]
    return out


def _spread(rotation: np.ndarray, vector: np.ndarray) -> np.ndarray:
    """``rotation`` with axes of length 1 inserted before its last so that it broadcasts against ``vector``."""
    extra = vector.ndim + 1 - rotation.ndim
    return rotation.reshape(rotation.shape[:-1] + (1,) * extra + rotation.shape[-1:]) if extra > 0 else rotation
