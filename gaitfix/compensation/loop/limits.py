"""Force and moment limits of one sample: friction boxes, the shrunk support polygon and its per-run table.

- **Friction**: ``|F_xy| ≤ μ' F_z`` (a disc, ``μ' = (1 − margin) μ``). Per
  plane it becomes ``|F_s| ≤ μ' F_z |cos φ|``, ``|F_l| ≤ μ' F_z |sin φ|``,
  with φ the direction of the force the compensation asks for (FF-2 and FF-3,
  :func:`~gaitfix.compensation.loop.limiter.limit_support`): the box is
  inscribed in the disc (so any limited pair stays inside the cone), and a
  force inside the disc is inside its box (so nothing is limited needlessly).
- **Support polygon**: the modified ZMP ``p' = p − (M_s, M_l) / F_z`` (heading
  frame) must stay inside the support polygon shrunk by a margin
  (:func:`~gaitfix.geometry.polygons.shrink_polygon`); FF-3's limiter takes both planes at once against it
  (:func:`~gaitfix.compensation.loop.limiter.limit_support`). A run's polygons are one
  :class:`PolygonTable`, built once (:func:`polygon_table`): the compiled loop reads its arrays, the
  Python reference its :class:`PreparedPolygon` entries.

In flight (no foot in contact by the flags) the limits are {0}: nothing is declared.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np


def friction_boxes(force_s: float, force_l: float, mu_fz: float) -> tuple[float, float]:
    """Half-widths [N] of the sagittal and lateral force intervals for the asked force (F_s, F_l):
    ``μ F_z |F_s| / |F|`` and ``μ F_z |F_l| / |F|`` with ``|F| = √(F_s² + F_l²)``; ``μ F_z / √2`` each
    for ``F = 0``."""
    norm = math.sqrt(force_s * force_s + force_l * force_l)
    if norm == 0.0:
        return mu_fz * math.sqrt(0.5), mu_fz * math.sqrt(0.5)
    return mu_fz * abs(force_s) / norm, mu_fz * abs(force_l) / norm


def polygon_shape(vertices: list) -> tuple[list, float]:
    """A polygon's vertices (``[x, y]`` floats [m]) as the limiter takes them.

    Returns:
        ``(vertices, area2)``: the vertices as ``(x, y)`` tuples in counter-clockwise
        order (reversed when clockwise) and twice the area
        ``Σ x_i y_{i+1} − x_{i+1} y_i`` [m²] (``≥ 0``; 0 for a segment, a point or no vertex: no interior).
    """
    count = len(vertices)
    area2 = 0.0
    for i in range(count):
        (ax, ay), (bx, by) = vertices[i], vertices[(i + 1) % count]
        area2 += ax * by - bx * ay
    ordered = [(float(x), float(y)) for x, y in (vertices[::-1] if area2 < 0.0 else vertices)]
    return ordered, (-area2 if area2 < 0.0 else area2)


class PreparedPolygon:
    """A support polygon (M, 2) as the limiter takes it (:func:`polygon_shape`).

    Args:
        polygon: The vertices (M, 2) [m], convex, either orientation.

    Attributes:
        vertices: The vertices as ``(x, y)`` floats [m], counter-clockwise.
        area2: Twice its area [m²], 0 without interior.
    """

    __slots__ = ("area2", "vertices")

    def __init__(self, polygon: np.ndarray):
        self.vertices, self.area2 = polygon_shape(np.asarray(polygon, dtype=float).reshape(-1, 2).tolist())

    @classmethod
    def of_shape(cls, vertices: list, area2: float) -> "PreparedPolygon":
        """The polygon of a :func:`polygon_shape` already computed."""
        prepared = cls.__new__(cls)
        prepared.vertices, prepared.area2 = vertices, area2
        return prepared


@dataclass(frozen=True)
class PolygonTable:
    """A run's support polygons, per sample one of P distinct entries (or none, in flight).

    As a sequence it is the per-sample polygons as given (arrays (M, 2) [m], or None).

    Attributes:
        index: Per sample its entry, −1 in flight (no polygon), shape (N,) int64.
        polygons: The entries as given, arrays (M_i, 2) [m], heading frame.
        vertices: The entries' vertices (x, y) [m], counter-clockwise, one entry after the other, shape (V, 2).
        offsets: Entry i's vertices are ``vertices[offsets[i]:offsets[i + 1]]``, shape (P + 1,) int64.
        areas: Per entry twice its area [m²] (:func:`polygon_shape`), shape (P,).
    """

    index: np.ndarray
    polygons: list
    vertices: np.ndarray
    offsets: np.ndarray
    areas: np.ndarray
    _prepared: list = field(default_factory=list, compare=False, repr=False)

    def __len__(self) -> int:
        return len(self.index)

    def __getitem__(self, rows):
        """Sample ``rows``' polygon (an int: its array or None), or the table of the samples ``rows`` (a slice)."""
        if isinstance(rows, slice):
            return PolygonTable(self.index[rows], self.polygons, self.vertices, self.offsets, self.areas,
                                self._prepared)
        entry = int(self.index[rows])
        return None if entry < 0 else self.polygons[entry]

    def __iter__(self) -> Iterator:
        for entry in self.index.tolist():
            yield None if entry < 0 else self.polygons[entry]

    def prepared(self, entry: int) -> PreparedPolygon:
        """Entry ``entry`` as the limiter takes it (made once, on first use)."""
        if not self._prepared:
            self._prepared.extend([None] * len(self.polygons))
        if self._prepared[entry] is None:
            begin, end = self.offsets[entry], self.offsets[entry + 1]
            self._prepared[entry] = PreparedPolygon.of_shape(
                [tuple(vertex) for vertex in self.vertices[begin:end].tolist()], float(self.areas[entry]))
        return self._prepared[entry]


def polygon_table(polygons: list, index: np.ndarray | None = None) -> PolygonTable:
    """The :class:`PolygonTable` of distinct ``polygons`` (arrays (M, 2) [m]) and per sample its ``index``
    into them (−1: none); without ``index``, ``polygons`` are per sample (or None) and samples sharing a
    polygon object share its entry. A :class:`PolygonTable` is returned as it is."""
    if isinstance(polygons, PolygonTable):
        return polygons
    if index is None:
        numbers: dict = {}  # id() is safe: ``polygons`` holds every object meanwhile
        distinct = []
        index = np.full(len(polygons), -1, dtype=np.int64)
        for k, polygon in enumerate(polygons):
            if polygon is not None:
                if id(polygon) not in numbers:
                    numbers[id(polygon)] = len(distinct)
                    distinct.append(polygon)
                index[k] = numbers[id(polygon)]
        polygons = distinct
    shapes = [polygon_shape(np.asarray(p, dtype=float).reshape(-1, 2).tolist()) for p in polygons]
    offsets = np.zeros(len(shapes) + 1, dtype=np.int64)
    np.cumsum([len(vertices) for vertices, _ in shapes], out=offsets[1:])
    vertices = np.array([v for vertices, _ in shapes for v in vertices], dtype=float).reshape(-1, 2)
    return PolygonTable(np.asarray(index, dtype=np.int64), list(polygons), np.ascontiguousarray(vertices),
                        offsets, np.array([area2 for _, area2 in shapes], dtype=float))
