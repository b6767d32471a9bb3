"""Force and moment limits of one sample (method.md, "Limits"): friction boxes, the shrunk support polygon.

- **Friction**: ``|F_xy| ≤ μ' F_z`` (a disc, ``μ' = (1 − margin) μ``). Per
  plane it becomes ``|F_s| ≤ μ' F_z |cos φ|``, ``|F_l| ≤ μ' F_z |sin φ|``,
  with φ the direction of the force the compensation asks for (FF-2; FF-3 takes
  the force its ZMP needs, :func:`~gaitfix.compensation.loop.limiter.limit_planes`): the box is
  inscribed in the disc (so any limited pair stays inside the cone), and a
  force inside the disc is inside its box (so nothing is limited needlessly).
- **Support polygon**: the modified ZMP ``p' = p − (M_s, M_l) / F_z`` (heading
  frame) must stay inside the support polygon shrunk by a margin
  (:func:`~gaitfix.geometry.polygons.shrink_polygon`); FF-3's limiter takes both planes at once against it
  (:func:`~gaitfix.compensation.loop.limiter.limit_planes`), the polygon prepared once
  per value (:class:`PreparedPolygon`, :func:`polygon_shape`).

In flight (no foot in contact by the flags) the limits are {0}: nothing is declared.
"""

from __future__ import annotations

import math

import numpy as np


def friction_boxes(force_s: float, force_l: float, mu_fz: float) -> tuple[float, float]:
    """Half-widths [N] of the sagittal and lateral force intervals for the asked force (F_s, F_l).

    ``|F| = √(F_s² + F_l²)`` as written, not ``math.hypot`` (whose own algorithm C's ``hypot`` does not
    repeat to the last bit): the compiled loop (``_loop.c``) computes the same floats."""
    norm = math.sqrt(force_s * force_s + force_l * force_l)
    if norm == 0.0:
        return mu_fz * math.sqrt(0.5), mu_fz * math.sqrt(0.5)
    return mu_fz * abs(force_s) / norm, mu_fz * abs(force_l) / norm


SLACK = 1e-14
"""Relative slack of the limiter's ties (:func:`~gaitfix.geometry.nearest.zmp_target`): a polygon's ties
are taken to ``ε = SLACK · max(1 m, its largest |coordinate|)`` [m], ≥ 45 ulps of its coordinates (and
some 1000 times the rounding :func:`~gaitfix.geometry.polygons.shrink_polygon` leaves in a sole's edges)."""


def polygon_shape(vertices: list) -> tuple[list, float, float]:
    """A polygon's vertices (``[x, y]`` floats [m]) as the limiter takes them.

    Returns:
        ``(vertices, area2, slack)``: the vertices as ``(x, y)`` tuples in counter-clockwise
        order (reversed when clockwise), twice the area
        ``Σ x_i y_{i+1} − x_{i+1} y_i`` [m²] (``≥ 0``; 0 for a segment, a point or no vertex: no interior),
        and the ties' slack ``ε`` [m] (:data:`SLACK`).
    """
    count = len(vertices)
    area2 = 0.0
    for i in range(count):
        (ax, ay), (bx, by) = vertices[i], vertices[(i + 1) % count]
        area2 += ax * by - bx * ay
    ordered = [(float(x), float(y)) for x, y in (vertices[::-1] if area2 < 0.0 else vertices)]
    scale = 1.0
    for x, y in ordered:
        scale = max(scale, abs(x), abs(y))
    return ordered, (-area2 if area2 < 0.0 else area2), SLACK * scale


class PreparedPolygon:
    """A support polygon (M, 2) prepared for the loop's per-sample limits (:func:`polygon_shape`).

    Args:
        polygon: The vertices (M, 2) [m], convex, either orientation.

    Attributes:
        vertices: The vertices as ``(x, y)`` floats [m], counter-clockwise.
        area2: Twice its area [m²], 0 without interior.
        slack: The ties' slack ``ε`` [m].
    """

    __slots__ = ("area2", "slack", "vertices")

    def __init__(self, polygon: np.ndarray):
        self.vertices, self.area2, self.slack = polygon_shape(
            np.asarray(polygon, dtype=float).reshape(-1, 2).tolist())


def prepare_polygons(polygons: list) -> list:
    """:class:`PreparedPolygon` per sample (None in flight) of the loop's ``polygons``: one per distinct
    polygon (a walk has a few dozen), found by object, then by value."""
    keys: dict = {}  # polygon object to its value; id() is safe: ``polygons`` holds every object meanwhile
    by_value: dict = {}
    prepared = []
    for polygon in polygons:
        if polygon is None:
            prepared.append(None)
            continue
        if id(polygon) not in keys:
            array = np.asarray(polygon, dtype=float)
            keys[id(polygon)] = (array.shape, array.tobytes())
        key = keys[id(polygon)]
        if key not in by_value:
            by_value[key] = PreparedPolygon(np.asarray(polygon, dtype=float))
        prepared.append(by_value[key])
    return prepared
