"""Where FF-3's limiter puts the ZMP (:func:`~gaitfix.compensation.loop.limiter.limit_support`): the point
of a convex support polygon P nearest to a point.

Plain Python floats, a polygon given as :func:`~gaitfix.compensation.loop.limits.polygon_shape` gives it
(counter-clockwise ``(x, y)`` vertices [m], twice its area). ``_loop.c`` repeats these functions
operation by operation.
"""

from __future__ import annotations

import math


def contains(vertices: list, area2: float, x: float, y: float) -> bool:
    """Whether ``(x, y)`` is in the polygon (boundary included): ``(b − a) × (p − a) ≥ 0`` on every
    counter-clockwise edge ``a → b``; never for a polygon without interior (``area2 = 0``)."""
    if not area2 > 0.0:
        return False
    count = len(vertices)
    for i in range(count):
        (ax, ay), (bx, by) = vertices[i], vertices[(i + 1) % count]
        if (bx - ax) * (y - ay) - (by - ay) * (x - ax) < 0.0:
            return False
    return True


def _project(ax: float, ay: float, dx: float, dy: float, x: float, y: float) -> float:
    """``t ∈ [0, 1]`` of the point ``a + t d`` of a segment nearest to ``(x, y)`` (0 for a point)."""
    length2 = dx * dx + dy * dy
    if not length2 > 0.0:
        return 0.0
    t = ((x - ax) * dx + (y - ay) * dy) / length2
    return 0.0 if t < 0.0 else 1.0 if t > 1.0 else t


def nearest_point(vertices: list, area2: float, x: float, y: float) -> tuple[float, float]:
    """The point of the polygon nearest to ``(x, y)``: the point itself when inside, else the nearest
    point of its edges (the first edge's on ties)."""
    if contains(vertices, area2, x, y):
        return x, y
    count, best, point = len(vertices), math.inf, (x, y)
    for i in range(count):
        (ax, ay), (bx, by) = vertices[i], vertices[(i + 1) % count]
        dx, dy = bx - ax, by - ay
        t = _project(ax, ay, dx, dy, x, y)
        px, py = ax + t * dx, ay + t * dy
        d2 = (px - x) * (px - x) + (py - y) * (py - y)
        if d2 < best:
            best, point = d2, (px, py)
    return point
