"""Force and moment limits of one sample, as per-plane intervals (method.md, "Limits").

The limiter of Fig. 10 works on one plane at a time, with an interval for
the horizontal force and one for the moment. The real limits are 2D:

- **Friction**: ``|F_xy| ≤ μ' F_z`` (a disc, ``μ' = (1 − margin) μ``). Per
  plane it becomes ``|F_s| ≤ μ' F_z |cos φ|``, ``|F_l| ≤ μ' F_z |sin φ|``,
  with φ the direction of the force the compensation asks for: the box is
  inscribed in the disc (so any limited pair stays inside the cone), and a
  force inside the disc is inside its box (so nothing is limited needlessly).
- **Support polygon**: the modified ZMP ``p' = p − (M_s, M_l) / F_z`` (heading
  frame) must stay inside the support polygon shrunk by a margin. The
  sagittal moment interval is the polygon's chord along the heading x axis
  through the lateral coordinate asked for (clamped into the polygon); the
  lateral interval is the chord along y through the sagittal coordinate the
  limiter returned. The combined point is then inside the polygon, corners
  included.

In flight (no foot in contact by the flags) both intervals are ``{0}``.
"""

from __future__ import annotations

import math

import numpy as np


def friction_boxes(force_s: float, force_l: float, mu_fz: float) -> tuple[float, float]:
    """Half-widths [N] of the sagittal and lateral force intervals for the asked force (F_s, F_l)."""
    norm = math.hypot(force_s, force_l)
    if norm == 0.0:
        return mu_fz * math.sqrt(0.5), mu_fz * math.sqrt(0.5)
    return mu_fz * abs(force_s) / norm, mu_fz * abs(force_l) / norm


def shrink_polygon(polygon: np.ndarray, margin: float) -> np.ndarray:
    """A convex polygon (M, 2), either orientation, shrunk by ``margin`` [m] (its inner parallel body).

    Clips the polygon by each edge moved inward (Sutherland–Hodgman); empty
    result (shape (0, 2)) when the polygon is narrower than 2 · margin.
    """
    area2 = np.sum(polygon[:, 0] * np.roll(polygon[:, 1], -1) - np.roll(polygon[:, 0], -1) * polygon[:, 1])
    if area2 < 0:  # clockwise: the inward normals below assume counter-clockwise
        polygon = polygon[::-1]
    result = [tuple(p) for p in polygon]
    count = len(polygon)
    for i in range(count):
        a, b = polygon[i], polygon[(i + 1) % count]
        edge = b - a
        normal = np.array([-edge[1], edge[0]]) / np.hypot(*edge)  # inward for CCW
        offset = float(normal @ a) + margin
        clipped = []
        for j in range(len(result)):
            p, q = np.array(result[j]), np.array(result[(j + 1) % len(result)])
            dp, dq = float(normal @ p) - offset, float(normal @ q) - offset
            if dp >= 0:
                clipped.append(tuple(p))
            if dp * dq < 0:
                clipped.append(tuple(p + (q - p) * (dp / (dp - dq))))
        result = clipped
        if not result:
            break
    return np.array(result, dtype=float).reshape(-1, 2)


def chord(polygon: np.ndarray, axis: int, at: float) -> tuple[float, float] | None:
    """Interval of coordinate ``axis`` (0: x, 1: y) where the line ``other = at`` meets the polygon.

    Args:
        polygon: Convex polygon (M, 2), any orientation.
        axis: Coordinate whose interval is returned.
        at: Value of the other coordinate.

    Returns:
        ``(low, high)`` or None when the line misses the polygon.
    """
    other = 1 - axis
    values = []
    count = len(polygon)
    for i in range(count):
        p, q = polygon[i], polygon[(i + 1) % count]
        lo, hi = sorted((p[other], q[other]))
        if lo <= at <= hi:
            if q[other] == p[other]:
                values.extend((p[axis], q[axis]))
            else:
                s = (at - p[other]) / (q[other] - p[other])
                values.append(p[axis] + s * (q[axis] - p[axis]))
    if not values:
        return None
    return min(values), max(values)


def clamp_into(polygon: np.ndarray, axis: int, value: float) -> float:
    """``value`` clamped into the polygon's range of coordinate ``axis``."""
    return min(max(value, float(polygon[:, axis].min())), float(polygon[:, axis].max()))
