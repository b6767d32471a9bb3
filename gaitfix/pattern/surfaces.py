"""The contact surfaces of a gait pattern: where the soles in contact are, and the desired ZMP's height.

The ground is where the soles in contact are (docs/gait-pattern.md, "Frames and units"): a sole in
contact lies flat on a plane through its sole frame origin ``o_i`` with the sole frame's z axis as
normal,

    n_i = R_i e_z = (cψ sθ cφ + sψ sφ,  sψ sθ cφ − cψ sφ,  cθ cφ)     (R_i = Rz(ψ) Ry(θ) Rx(φ)),

tilted by ``acos(n_i,z) = acos(cos θ cos φ)`` from the horizontal. The height of that plane above a
point ``(x, y)`` is

    h_i(x, y) = o_i,z − (n_i,x (x − o_i,x) + n_i,y (y − o_i,y)) / n_i,z.

:func:`zmp_height` is the desired ZMP's height when a pattern has no ``zmp_z``: the height of the
surface under the ZMP. One sole in contact: ``h_i(p)``. Both: ``h_l(p) + s (h_r(p) − h_l(p))`` with
``s ∈ [0, 1]`` the position of ``p`` projected on the segment from the left sole frame origin to the
right one (continuous as the ZMP moves across in double support; exactly the common height when the
soles are level at one height). In flight: linear in time between the last height before the flight
and the first after it (held at the pattern's ends). On level ground at ``z = z_0`` it is ``z_0``
exactly, bit for bit, whatever the ZMP: a flat walk lifted by 1 m keeps its moments about ``p``.
"""

from __future__ import annotations

import numpy as np

from gaitfix.pattern.columns import FOOT_PREFIX


def sole_normals(columns, prefix: str) -> np.ndarray:
    """The sole frame's z axis ``n = R e_z`` in the world of foot ``prefix`` (``lfoot``, ``rfoot``), shape (N, 3).

    ``columns``: the pattern's columns (``<prefix>_roll``, ``_pitch``, ``_yaw`` [rad]). Exactly
    ``(0, 0, 1)`` for zero roll and pitch.
    """
    roll, pitch, yaw = (np.asarray(columns[f"{prefix}_{a}"]) for a in ("roll", "pitch", "yaw"))
    cr, sr, cp, sp, cy, sy = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch), np.cos(yaw), np.sin(yaw)
    return np.stack([cy * sp * cr + sy * sr, sy * sp * cr - cy * sr, cp * cr], axis=1)


def sole_slope(columns, prefix: str) -> np.ndarray:
    """The tilt ``acos(cos θ cos φ)`` [rad] of foot ``prefix``'s sole from the horizontal, shape (N,)."""
    cosine = np.cos(np.asarray(columns[f"{prefix}_roll"])) * np.cos(np.asarray(columns[f"{prefix}_pitch"]))
    return np.arccos(np.clip(cosine, -1.0, 1.0))


def surface_height(columns, prefix: str, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """``h_i(x, y)`` [m]: the height of foot ``prefix``'s sole plane above the points ``(x, y)`` (N,) [m]."""
    n = sole_normals(columns, prefix)
    ox, oy, oz = (np.asarray(columns[f"{prefix}_{a}"]) for a in "xyz")
    with np.errstate(divide="ignore", invalid="ignore"):
        return oz - (n[:, 0] * (x - ox) + n[:, 1] * (y - oy)) / n[:, 2]


def zmp_height(columns) -> np.ndarray:
    """The desired ZMP's default height [m], shape (N,): the surface under ``(zmp_x, zmp_y)`` (module docstring)."""
    x, y = np.asarray(columns["zmp_x"]), np.asarray(columns["zmp_y"])
    left, right = (FOOT_PREFIX[side] for side in ("left", "right"))
    on_left = np.asarray(columns[f"{left}_contact"]) > 0.5
    on_right = np.asarray(columns[f"{right}_contact"]) > 0.5
    h_left, h_right = surface_height(columns, left, x, y), surface_height(columns, right, x, y)
    dx = np.asarray(columns[f"{right}_x"]) - np.asarray(columns[f"{left}_x"])
    dy = np.asarray(columns[f"{right}_y"]) - np.asarray(columns[f"{left}_y"])
    span = dx * dx + dy * dy
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.clip(np.where(span > 0, ((x - np.asarray(columns[f"{left}_x"])) * dx
                                        + (y - np.asarray(columns[f"{left}_y"])) * dy) / span, 0.0), 0.0, 1.0)
    both = on_left & on_right
    height = np.where(on_left, h_left, h_right)
    height = np.where(both, h_left + s * (h_right - h_left), height)
    supported = on_left | on_right
    if supported.all():
        return height
    t = np.asarray(columns["t"])
    if not supported.any():
        return np.zeros(len(t))
    return np.where(supported, height, np.interp(t, t[supported], height[supported]))
