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

The loop asks one polygon for a chord at every sample: :class:`PreparedPolygon`
answers with the same floats as :func:`chord` from a table made once per polygon.
"""

from __future__ import annotations

import math
from bisect import bisect_left
from functools import partial

import numpy as np


def friction_boxes(force_s: float, force_l: float, mu_fz: float) -> tuple[float, float]:
    """Half-widths [N] of the sagittal and lateral force intervals for the asked force (F_s, F_l).

    ``|F| = √(F_s² + F_l²)`` as written, not ``math.hypot`` (whose own algorithm C's ``hypot`` does not
    repeat to the last bit): the compiled loop (``_loop.c``) computes the same floats."""
    norm = math.sqrt(force_s * force_s + force_l * force_l)
    if norm == 0.0:
        return mu_fz * math.sqrt(0.5), mu_fz * math.sqrt(0.5)
    return mu_fz * abs(force_s) / norm, mu_fz * abs(force_l) / norm


def shrink_polygon(polygon: np.ndarray, margin: float) -> np.ndarray:
    """A convex polygon (M, 2), either orientation, shrunk by ``margin`` [m] (its inner parallel body).

    Clips the polygon by each edge moved inward (Sutherland–Hodgman); empty
    result (shape (0, 2)) when the polygon is narrower than 2 · margin. In Python floats (a
    polygon has a few vertices: ~10 × faster than numpy scalars, and no BLAS dot products).
    """
    vertices = np.asarray(polygon, dtype=float).reshape(-1, 2).tolist()
    count = len(vertices)
    area2 = sum(vertices[i][0] * vertices[(i + 1) % count][1] - vertices[(i + 1) % count][0] * vertices[i][1]
                for i in range(count))
    if area2 < 0:  # clockwise: the inward normals below assume counter-clockwise
        vertices = vertices[::-1]
    result = [tuple(p) for p in vertices]
    for i in range(count):
        (ax, ay), (bx, by) = vertices[i], vertices[(i + 1) % count]
        length = math.hypot(bx - ax, by - ay)
        if not length > 0.0:  # a repeated vertex (a one-point polygon): nothing is inside its edge
            return np.zeros((0, 2))
        nx, ny = -(by - ay) / length, (bx - ax) / length  # inward for CCW
        offset = (nx * ax + ny * ay) + margin
        clipped = []
        for j in range(len(result)):
            (px, py), (qx, qy) = result[j], result[(j + 1) % len(result)]
            dp, dq = (nx * px + ny * py) - offset, (nx * qx + ny * qy) - offset
            if dp >= 0:
                clipped.append((px, py))
            if dp * dq < 0:
                s = dp / (dp - dq)
                clipped.append((px + (qx - px) * s, py + (qy - py) * s))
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


def coordinate_bounds(vertices: list) -> tuple[tuple[float, float], tuple[float, float]]:
    """``((min x, min y), (max x, max y))`` [m] of vertices given as ``[x, y]`` floats (NaN without any)."""
    xs, ys = zip(*vertices) if vertices else ((math.nan,), (math.nan,))
    return (min(xs), min(ys)), (max(xs), max(ys))


class PreparedPolygon:
    """A support polygon (M, 2) prepared for the loop's per-sample limits: Python floats, coordinate
    ranges, and its chords tabulated (:class:`ChordTable`) when it serves many samples (a polygon
    with a non-finite vertex is not tabulated: its chords are :func:`chord`'s).

    Args:
        polygon: The vertices (M, 2) [m].
        tabulate: Tabulate its chords (worth it beyond :data:`TABULATE_AFTER` lookups: a turning
            walk's heading polygons serve a sample each, where building the table costs more).

    Attributes:
        vertices: The vertices as a list of ``[x, y]`` floats [m].
        low, high: ``(min x, min y)`` and ``(max x, max y)`` [m].
        along_x: ``along_x(y)`` is ``chord(vertices, 0, y)``: the x interval [m] at height y (or None).
        along_y: ``along_y(x)`` is ``chord(vertices, 1, x)``: the y interval [m] at abscissa x (or None).
    """

    __slots__ = ("along_x", "along_y", "high", "low", "vertices")

    def __init__(self, polygon: np.ndarray, tabulate: bool = True):
        self.vertices = np.asarray(polygon, dtype=float).reshape(-1, 2).tolist()
        self.low, self.high = coordinate_bounds(self.vertices)
        if tabulate and self.vertices and all(math.isfinite(c) for vertex in self.vertices for c in vertex):
            self.along_x, self.along_y = ChordTable(self.vertices, 0).at, ChordTable(self.vertices, 1).at
        else:
            self.along_x, self.along_y = partial(chord, self.vertices, 0), partial(chord, self.vertices, 1)


TABULATE_AFTER = 4
"""A polygon serving more samples than this has its chords tabulated (:func:`prepare_polygons`)."""


class ChordTable:
    """:func:`chord` of one polygon (finite vertices) and axis, bit for bit, without a pass over the edges.

    Let ``b_0 < … < b_r`` be the vertices' distinct ``other`` coordinates. :func:`chord`
    collects, in edge order, a value from every edge whose ``other`` range holds ``at``.
    For ``at`` strictly between ``b_i`` and ``b_{i+1}`` that set is fixed: the edges whose
    range holds the whole interval (none parallel to the line), each giving
    ``p_a + s (q_a − p_a)`` with ``s = (at − p_o) / (q_o − p_o)``. The table keeps them per
    interval, with their differences, and :meth:`at` evaluates the same expression in the
    same order. Where every such edge has ``q_a = p_a`` (a rectangle's sides) the values do
    not depend on ``at``: there ``s ≥ +0`` (``at − p_o`` and ``q_o − p_o`` have one sign), so
    ``s (q_a − p_a)`` is a zero and the value is ``p_a + 0.0``, stored. At ``at = b_i`` (the
    line through a vertex) :meth:`at` calls :func:`chord` itself; outside ``[b_0, b_r]`` and
    for NaN it is None, as :func:`chord`'s.
    """

    __slots__ = ("axis", "breaks", "constant", "crossed", "vertices")

    def __init__(self, vertices: list, axis: int):
        other = 1 - axis
        self.vertices, self.axis = vertices, axis
        self.breaks = sorted({vertex[other] for vertex in vertices})
        edges = [(p, vertices[(i + 1) % len(vertices)]) for i, p in enumerate(vertices)]
        self.crossed, self.constant = [], []
        for below, above in zip(self.breaks, self.breaks[1:]):
            crossed = [(p[other], q[other] - p[other], p[axis], q[axis] - p[axis]) for p, q in edges
                       if min(p[other], q[other]) <= below and above <= max(p[other], q[other])]
            self.crossed.append(crossed)
            constant = None
            if crossed and all(d_a == 0.0 for *_, d_a in crossed):
                values = [p_a + 0.0 for _, _, p_a, _ in crossed]
                constant = min(values), max(values)
            self.constant.append(constant)

    def at(self, value: float) -> tuple[float, float] | None:
        """``chord(vertices, axis, value)``: the interval [m] of coordinate ``axis`` on the line ``other = value``."""
        breaks = self.breaks
        i = bisect_left(breaks, value)
        if i < len(breaks) and breaks[i] == value:
            return chord(self.vertices, self.axis, value)
        if i == 0 or i == len(breaks):  # outside the polygon's range, or NaN (bisect_left gives 0)
            return None
        span = self.constant[i - 1]
        if span is not None:
            return span
        values = [p_a + (value - p_o) / d_o * d_a for p_o, d_o, p_a, d_a in self.crossed[i - 1]]
        return min(values), max(values)


def prepare_polygons(polygons: list) -> list:
    """:class:`PreparedPolygon` per sample (None in flight) of the loop's ``polygons``: one per distinct
    polygon (a walk has a few dozen), found by object, then by value, its chords tabulated when it
    serves more than :data:`TABULATE_AFTER` samples."""
    keys: dict = {}  # polygon object to its value; id() is safe: ``polygons`` holds every object meanwhile
    uses: dict = {}  # value to the samples it serves
    for polygon in polygons:
        if polygon is not None:
            if id(polygon) not in keys:
                array = np.asarray(polygon, dtype=float)
                keys[id(polygon)] = (array.shape, array.tobytes())
            uses[keys[id(polygon)]] = uses.get(keys[id(polygon)], 0) + 1
    by_value: dict = {}
    prepared = []
    for polygon in polygons:
        if polygon is None:
            prepared.append(None)
            continue
        key = keys[id(polygon)]
        if key not in by_value:
            by_value[key] = PreparedPolygon(np.asarray(polygon, dtype=float), tabulate=uses[key] > TABULATE_AFTER)
        prepared.append(by_value[key])
    return prepared
