"""Where FF-3's limiter puts the ZMP (:func:`~gaitfix.compensation.loop.limiter.limit_planes`): nearest points
between a convex support polygon P and the axis-aligned box B of ZMPs the pendulum reaches.

Plain Python floats, a polygon given as :func:`~gaitfix.compensation.loop.limits.polygon_shape` gives it
(counter-clockwise ``(x, y)`` vertices [m], twice its area, the ties' slack ε); a box as
``(lo_x, lo_y, hi_x, hi_y)`` [m], finite, ``lo ≤ hi``. ``_loop.c`` repeats these functions operation by
operation (the same floats). With ``gap(q) = min_{b ∈ B} ‖q − b‖`` (0 inside B):

    zmp_target(P, B, z) = argmin { ‖q − z‖ : q ∈ P, gap(q) ≤ d* + ε },   d* = min_{q ∈ P} gap(q)

computed as the nearest point to z of P when it is within d* + ε of B (within ε: before d* is computed),
else as the nearest to z of the candidates
``∂P ∩ {gap ≤ d* + ε}`` (every edge's sub-segment, found by bisection on the convex ``gap``) and, when
P has an interior, B's edges moved out by d* + ε, clipped to P. Every candidate is in P (up to
rounding) with ``gap ≤ d* + ε``; the exact minimisers ``{q ∈ P : gap(q) = d*}`` lie among them (on
∂P when d* > 0; on ∂B ∩ P or ∂P when d* = 0), so the point taken is at least as near to z as the
nearest of those (within rounding). The rounded corners of ``{gap ≤ d* + ε}`` inside P are left out: a
point there is within ``√(2 ε d*)`` of a candidate.
"""

from __future__ import annotations

import math

BISECTIONS = 64
"""Halvings of an edge's parameter interval at most (:func:`_edge_candidate`): 2⁻⁶⁴ of the edge."""


def box_gap(x: float, y: float, box: tuple) -> float:
    """``min_{b ∈ B} ‖(x, y) − b‖`` [m]: the distance from a point to the box (0 inside)."""
    lo_x, lo_y, hi_x, hi_y = box
    dx = lo_x - x if x < lo_x else x - hi_x if x > hi_x else 0.0
    dy = lo_y - y if y < lo_y else y - hi_y if y > hi_y else 0.0
    return math.sqrt(dx * dx + dy * dy)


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


def _least_gap(ax: float, ay: float, dx: float, dy: float, box: tuple) -> tuple[float, float]:
    """``(t, gap)`` of the point ``a + t d`` of a segment nearest to the box: among its ends, the box
    corners' nearest points and where it enters the box (Liang–Barsky), the first least."""
    lo_x, lo_y, hi_x, hi_y = box
    ts = [0.0, 1.0] + [_project(ax, ay, dx, dy, cx, cy) for cx, cy in
                       ((lo_x, lo_y), (hi_x, lo_y), (hi_x, hi_y), (lo_x, hi_y))]
    enter, leave = 0.0, 1.0
    for a, d, lo, hi in ((ax, dx, lo_x, hi_x), (ay, dy, lo_y, hi_y)):
        if d == 0.0:
            if a < lo or a > hi:
                enter, leave = 1.0, 0.0
        else:
            t_lo, t_hi = (lo - a) / d, (hi - a) / d
            if t_hi < t_lo:
                t_lo, t_hi = t_hi, t_lo
            enter, leave = max(enter, t_lo), min(leave, t_hi)
    if enter <= leave:
        ts.append(enter)
    best_t, best = 0.0, math.inf
    for t in ts:
        gap = box_gap(ax + t * dx, ay + t * dy, box)
        if gap < best:
            best_t, best = t, gap
    return best_t, best


def _edge_candidate(ax, ay, dx, dy, least, box, reach, x, y):
    """``t`` of the point of the segment ``a + t d`` with ``gap ≤ reach`` nearest to ``(x, y)``, or None.

    ``least`` is its :func:`_least_gap`. ``‖a + t d − p‖`` is convex in t with its least at ``t_p`` and
    ``{t : gap ≤ reach}`` an interval holding ``t_least``: ``t_p`` when inside it, else its end towards
    ``t_p``, found by bisection between ``t_least`` (inside) and ``t_p`` (outside) to the last bit."""
    t_near = _project(ax, ay, dx, dy, x, y)
    if box_gap(ax + t_near * dx, ay + t_near * dy, box) <= reach:
        return t_near
    t_in, gap = least
    if not gap <= reach:
        return None
    t_out = t_near
    for _ in range(BISECTIONS):
        middle = 0.5 * (t_in + t_out)
        if middle == t_in or middle == t_out:
            return t_in
        if box_gap(ax + middle * dx, ay + middle * dy, box) <= reach:
            t_in = middle
        else:
            t_out = middle
    return t_in


def _clip(vertices: list, ax: float, ay: float, dx: float, dy: float) -> tuple[float, float]:
    """``[t_0, t_1]`` of the segment ``a + t d`` inside the polygon (Cyrus–Beck; ``t_0 > t_1``: misses)."""
    count, t0, t1 = len(vertices), 0.0, 1.0
    for i in range(count):
        (px, py), (qx, qy) = vertices[i], vertices[(i + 1) % count]
        ex, ey = qx - px, qy - py
        c0 = ex * (ay - py) - ey * (ax - px)  # (q − p) × (a − p) + t (q − p) × d ≥ 0
        c1 = ex * dy - ey * dx
        if c1 == 0.0:
            if c0 < 0.0:
                return 1.0, 0.0
        elif c1 > 0.0:
            t0 = max(t0, -c0 / c1)
        else:
            t1 = min(t1, -c0 / c1)
    return t0, t1


def zmp_target(vertices: list, area2: float, slack: float, box: tuple, x: float, y: float) -> tuple[float, float]:
    """The module docstring's ``zmp_target(P, B, z)`` for ``z = (x, y)`` [m].

    Args:
        vertices: P's vertices, counter-clockwise ``(x, y)`` [m] (at least one).
        area2: Twice P's area [m²] (0: no interior).
        slack: The ties' slack ε [m].
        box: B as ``(lo_x, lo_y, hi_x, hi_y)`` [m], finite.
        x, y: The asked ZMP z [m].

    Returns:
        The ZMP ``q`` [m].
    """
    near_x, near_y = nearest_point(vertices, area2, x, y)
    near_gap = box_gap(near_x, near_y, box)
    if near_gap <= slack:
        return near_x, near_y
    count = len(vertices)
    edges = []
    for i in range(count):
        (ax, ay), (bx, by) = vertices[i], vertices[(i + 1) % count]
        edges.append((ax, ay, bx - ax, by - ay))
    leasts = [_least_gap(*edge, box) for edge in edges]
    lo_x, lo_y, hi_x, hi_y = box
    apart = 0.0 if contains(vertices, area2, 0.5 * (lo_x + hi_x), 0.5 * (lo_y + hi_y)) else min(
        gap for _, gap in leasts)
    reach = apart + slack
    if near_gap <= reach:
        return near_x, near_y
    best, point = math.inf, (near_x, near_y)
    for (ax, ay, dx, dy), least in zip(edges, leasts):
        t = _edge_candidate(ax, ay, dx, dy, least, box, reach, x, y)
        if t is not None:
            px, py = ax + t * dx, ay + t * dy
            d2 = (px - x) * (px - x) + (py - y) * (py - y)
            if d2 < best:
                best, point = d2, (px, py)
    if area2 > 0.0:
        for ax, ay, dx, dy in ((lo_x - reach, lo_y, 0.0, hi_y - lo_y), (hi_x + reach, lo_y, 0.0, hi_y - lo_y),
                               (lo_x, lo_y - reach, hi_x - lo_x, 0.0), (lo_x, hi_y + reach, hi_x - lo_x, 0.0)):
            t0, t1 = _clip(vertices, ax, ay, dx, dy)
            if t0 <= t1:
                t = _project(ax, ay, dx, dy, x, y)
                t = t0 if t < t0 else t1 if t > t1 else t
                px, py = ax + t * dx, ay + t * dy
                d2 = (px - x) * (px - x) + (py - y) * (py - y)
                if d2 < best:
                    best, point = d2, (px, py)
    return point
