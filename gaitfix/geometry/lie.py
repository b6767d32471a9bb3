"""Rotations and rigid motions of N samples at once, as Pinocchio computes them one at a time.

The ``*_columns`` functions carry the samples last (rotations (3, 3, N), vectors (3, N): each entry
a contiguous row of N values, which numpy processes several times faster than rows of 3);
:func:`skew`, :func:`rpy_matrix` and :func:`matrix_quaternion` carry them first (rotations (N, 3, 3),
vectors (N, 3), quaternions (N, 4) in Pinocchio's order ``(x, y, z, w)``). The formulas are
Pinocchio's (``pin.log3``, ``pin.log6``, ``Quaternion.toRotationMatrix``, ``pin.difference`` of a
free flyer), so results agree to rounding (``tests/geometry/test_lie.py``).

    exp:   R(a, θ) = I + sin θ [a]ₓ + (1 − cos θ) [a]ₓ²           (unit axis a)
    log3:  ω = θ s / |s|,  s = vee(R − Rᵀ) / 2,  θ = atan2(|s|, (tr R − 1) / 2)
    log6:  v = α p − ½ ω × p + β (ω·p) ω,   α = θ sin θ / (2 (1 − cos θ)) = (θ/2) / tan(θ/2),
           β = 1/θ² − sin θ / (2 θ (1 − cos θ)) = (1 − α) / θ²   (Taylor series below θ = ε^⅓)
"""

from __future__ import annotations

import numpy as np

from gaitfix.geometry.columns import transposed_times

TAYLOR = float(np.finfo(float).eps) ** (1.0 / 3.0)
"""Below this angle [rad] log6 uses the Taylor series of α, β (Pinocchio's threshold)."""
NEAR_PI = 1e-2
"""[rad] log3 is not used this close to π (its axis is ill-conditioned there); callers fall back."""


def sin_cos(angles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(sin θ, cos θ)`` of angles θ [rad] (an array of any shape), from the half-angle tangent ``t = tan(θ/2)``:

        sin θ = 2t / (1 + t²),      cos θ = (1 − t²) / (1 + t²)

    One vectorised ``tan`` in place of ``sin`` and ``cos`` (why: docs/performance.md, "Kinematics").
    Within 4 ε (8.9e-16) of ``np.sin`` and ``np.cos`` (``tests/geometry/test_lie.py``), exact at 0, and
    elementwise like them: a value's result does not depend on the array around it.
    """
    t = np.tan(0.5 * angles)
    square = t * t
    denominator = 1.0 + square
    return (t + t) / denominator, (1.0 - square) / denominator


def skew(axis: np.ndarray) -> np.ndarray:
    """``[a]ₓ`` of vectors (…, 3), shape (…, 3, 3)."""
    x, y, z = axis[..., 0], axis[..., 1], axis[..., 2]
    zero = np.zeros_like(x)
    return np.stack([np.stack([zero, -z, y], -1), np.stack([z, zero, -x], -1), np.stack([-y, x, zero], -1)], -2)


def quaternion_matrix_columns(quaternion: np.ndarray) -> np.ndarray:
    """Rotations (3, 3, N) of quaternions (4, N) ``(x, y, z, w)``, samples last (Eigen's formula, not normalised)."""
    x, y, z, w = quaternion
    tx, ty, tz = 2 * x, 2 * y, 2 * z
    twx, twy, twz = tx * w, ty * w, tz * w
    txx, txy, txz = tx * x, ty * x, tz * x
    tyy, tyz, tzz = ty * y, tz * y, tz * z
    out = np.empty((3, 3) + x.shape)
    out[0, 0], out[0, 1], out[0, 2] = 1 - (tyy + tzz), txy - twz, txz + twy
    out[1, 0], out[1, 1], out[1, 2] = txy + twz, 1 - (txx + tzz), tyz - twx
    out[2, 0], out[2, 1], out[2, 2] = txz - twy, tyz + twx, 1 - (txx + tyy)
    return out


def log3_columns(rotation: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotation vectors ω (3, N) [rad] of rotations (3, 3, N), samples last, and their angles θ (N,).

    Accurate for θ up to π − :data:`NEAR_PI`; callers check ``θ`` for the rest.
    """
    s = 0.5 * np.stack([rotation[2, 1] - rotation[1, 2], rotation[0, 2] - rotation[2, 0],
                        rotation[1, 0] - rotation[0, 1]])
    sine = np.sqrt(s[0] * s[0] + s[1] * s[1] + s[2] * s[2])
    cosine = 0.5 * (rotation[0, 0] + rotation[1, 1] + rotation[2, 2] - 1.0)
    theta = np.arctan2(sine, cosine)
    safe = np.where(sine > 0.0, sine, 1.0)
    factor = np.where(theta > TAYLOR, theta / safe, 1.0 + theta * theta / 6.0)
    return factor * s, theta


def log6_columns(rotation: np.ndarray, translation: np.ndarray) -> np.ndarray:
    """Twists ``(v, ω)`` (6, N) of rigid motions (R (3, 3, N), p (3, N)), samples last, as ``pin.log6(M).vector``."""
    omega, theta = log3_columns(rotation)
    t2 = theta * theta
    large = theta >= TAYLOR
    half = np.where(large, 0.5 * theta, 1.0)
    exact = half / np.tan(half)  # θ sin θ / (2 (1 − cos θ)) without the cancellation in 1 − cos θ
    alpha = np.where(large, exact, 1.0 - t2 / 12.0 - t2 * t2 / 720.0)
    beta = np.where(large, (1.0 - exact) / np.where(large, t2, 1.0), 1.0 / 12.0 + t2 / 720.0)
    p, w = translation, omega
    dot = beta * (w[0] * p[0] + w[1] * p[1] + w[2] * p[2])
    out = np.empty((6,) + theta.shape)
    out[0] = alpha * p[0] - 0.5 * (w[1] * p[2] - w[2] * p[1]) + dot * w[0]
    out[1] = alpha * p[1] - 0.5 * (w[2] * p[0] - w[0] * p[2]) + dot * w[1]
    out[2] = alpha * p[2] - 0.5 * (w[0] * p[1] - w[1] * p[0]) + dot * w[2]
    out[3:] = omega
    return out


def relative_columns(rotation0, translation0, rotation1, translation1) -> tuple[np.ndarray, np.ndarray]:
    """``M0⁻¹ M1`` of two batches of rigid motions, samples last: rotations (3, 3, N), translations (3, N)."""
    return transposed_times(rotation0, rotation1), transposed_times(rotation0, translation1 - translation0)


def free_flyer_steps_columns(q: np.ndarray, lag: int) -> np.ndarray:
    """``pin.difference`` of each free-flyer configuration and the one ``lag`` samples later, ``log6(M_k⁻¹ M_k+lag)``,
    samples last: twists (6, N − lag) of configurations (7, N) ``[x, y, z, qx, qy, qz, qw]`` (each quaternion's
    matrix computed once)."""
    rotations, start, end = quaternion_matrix_columns(q[3:]), slice(None, -lag), slice(lag, None)
    return log6_columns(*relative_columns(rotations[..., start], q[:3, start], rotations[..., end], q[:3, end]))


def rpy_matrix(rpy: np.ndarray) -> np.ndarray:
    """``Rz(yaw) Ry(pitch) Rx(roll)`` (N, 3, 3) of roll-pitch-yaw angles (N, 3) [rad], as ``pin.rpy.rpyToMatrix``."""
    return np.stack(_rpy_entries(rpy.T), axis=-1).reshape(len(rpy), 3, 3)


def rpy_matrix_columns(rpy: np.ndarray) -> np.ndarray:
    """:func:`rpy_matrix` samples last: rotations (3, 3, N) of angles (3, N)."""
    return np.stack(_rpy_entries(rpy)).reshape((3, 3) + rpy.shape[1:])


def _rpy_entries(rpy: np.ndarray) -> list:
    """The nine entries (row by row) of ``Rz Ry Rx`` of angles (3, N), each (N,)."""
    (sr, sp, sy), (cr, cp, cy) = sin_cos(rpy)
    return [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr,
            sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr,
            -sp, cp * sr, cp * cr]


def matrix_quaternion(rotation: np.ndarray) -> np.ndarray:
    """Quaternions (N, 4) ``(x, y, z, w)`` of rotations (N, 3, 3), by Eigen's algorithm (so with its signs)."""
    out = np.empty((len(rotation), 4))
    trace = np.trace(rotation, axis1=1, axis2=2)
    positive = trace > 0.0
    r = rotation[positive]
    t = np.sqrt(trace[positive] + 1.0)
    half = 0.5 / t
    out[positive] = np.stack([(r[:, 2, 1] - r[:, 1, 2]) * half, (r[:, 0, 2] - r[:, 2, 0]) * half,
                              (r[:, 1, 0] - r[:, 0, 1]) * half, 0.5 * t], axis=1)
    for k in np.flatnonzero(~positive):
        m = rotation[k]
        i = 1 if m[1, 1] > m[0, 0] else 0
        i = 2 if m[2, 2] > m[i, i] else i
        j, l = (i + 1) % 3, (i + 2) % 3
        t = np.sqrt(m[i, i] - m[j, j] - m[l, l] + 1.0)
        out[k, i], half = 0.5 * t, 0.5 / t
        out[k, 3] = (m[l, j] - m[j, l]) * half
        out[k, j] = (m[j, i] + m[i, j]) * half
        out[k, l] = (m[l, i] + m[i, l]) * half
    return out


def matrix_rpy_columns(rotation: np.ndarray) -> np.ndarray:
    """Roll-pitch-yaw (3, …) [rad] of rotations (3, 3, …), samples last, pitch in [−π/2, π/2] (``pin.rpy.matrixToRpy``
    away from pitch = ±π/2, where roll and yaw are not defined apart)."""
    return np.stack(_rpy_angles(rotation))


def _rpy_angles(rotation: np.ndarray) -> tuple:
    """Roll, pitch, yaw of rotations (3, 3, …), each (…)."""
    pitch = np.arctan2(-rotation[2, 0], np.hypot(rotation[2, 1], rotation[2, 2]))
    roll = np.arctan2(rotation[2, 1], rotation[2, 2])
    yaw = np.arctan2(rotation[1, 0], rotation[0, 0])
    return roll, pitch, yaw
