"""The compensation loop compiled (``_loop.c``), where the extension was built at install.

The loop of :func:`~gaitfix.compensation.loop.feedforward.run_loop` is sequential — sample k's
moments set the models' state at k + 1 — so it cannot be batched in numpy; in Python it costs
~4 µs a sample and pass, in C ~0.02 µs. ``_loop.c`` transcribes it operation by operation (the
same floats, built without contraction into fused multiply-adds as pyproject.toml says; the tests
compare both to 1e-12 relative, which a build with them also meets), polygons given as a
:class:`PolygonTable`.
The Python loop stays the reference and the fallback: it runs where the extension is not built
(no C compiler at install), with ``GAITFIX_PURE_PYTHON=1`` in the environment, and for a run the
compiled loop stops in (a state beyond its bound, a limit the limiter rejects), so that those
errors are raised by one piece of code, with its messages and partial results.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from gaitfix.compensation.loop.limits import polygon_shape

try:
    from gaitfix.compensation.loop import _loop
except ImportError:  # not built: the Python loop runs
    _loop = None

ENABLED = _loop is not None and not os.environ.get("GAITFIX_PURE_PYTHON")
"""Whether :func:`~gaitfix.compensation.loop.feedforward.run_loop` runs the compiled loop (tests switch it)."""
VARIANT_CODES = {"ff1": 1, "ff2": 2, "ff3": 3}
DONE = 0
"""``_loop.run``'s status when it ran every sample (1: a state beyond its bound, 2: a limit rejected)."""


@dataclass(frozen=True)
class PolygonTable:
    """Per sample its support polygon for the compiled loop: distinct polygons, vertices one after the other.

    Attributes:
        index: Per sample the polygon's number, −1 in flight (no polygon), shape (N,) int64.
        vertices: Every polygon's vertices (x, y) [m], counter-clockwise, shape (V, 2).
        offsets: Polygon i's vertices are ``vertices[offsets[i]:offsets[i + 1]]``, shape (P + 1,) int64.
        shapes: Per polygon twice its area [m²] and its ties' slack [m] as
            :func:`~gaitfix.compensation.loop.limits.polygon_shape` computes them, shape (P, 2).
    """

    index: np.ndarray
    vertices: np.ndarray
    offsets: np.ndarray
    shapes: np.ndarray

    def __getitem__(self, rows: slice) -> "PolygonTable":
        """The table of the samples ``rows`` (a slice, as :meth:`LoopInputs.tail` takes it)."""
        return PolygonTable(self.index[rows], self.vertices, self.offsets, self.shapes)


def polygon_table(polygons: list) -> PolygonTable:
    """The :class:`PolygonTable` of the loop's per-sample polygons (arrays (M, 2), or None in flight);
    samples sharing a polygon object share its entry."""
    index = np.full(len(polygons), -1, dtype=np.int64)
    numbers: dict = {}  # id() is safe: ``polygons`` holds every object meanwhile
    arrays, shapes = [], []
    for k, polygon in enumerate(polygons):
        if polygon is None:
            continue
        number = numbers.get(id(polygon))
        if number is None:
            vertices, area2, slack = polygon_shape(np.asarray(polygon, dtype=float).reshape(-1, 2).tolist())
            number = numbers[id(polygon)] = len(arrays)
            arrays.append(np.array(vertices, dtype=float).reshape(-1, 2))
            shapes.append((area2, slack))
        index[k] = number
    offsets = np.zeros(len(arrays) + 1, dtype=np.int64)
    np.cumsum([len(a) for a in arrays], out=offsets[1:])
    vertices = np.ascontiguousarray(np.concatenate(arrays) if arrays else np.zeros((0, 2)))
    return PolygonTable(index, vertices, offsets, np.array(shapes, dtype=float).reshape(-1, 2))


def run(params: tuple, inputs: np.ndarray, table: PolygonTable, supported: np.ndarray, start: tuple,
        variant: str, snapshot: int | None) -> tuple[np.ndarray, tuple | None] | None:
    """The loop over N samples in C, or None where the Python loop must run it (module docstring).

    Args:
        params: ``(Δt, Δt², m_p, h, I (sagittal), m_p, h, I (lateral), k_p, k_d, k_i, k_θ, k_θ̇,
            max_pendulum, max_flywheel)`` as ``run_loop`` computes them.
        inputs: Rows ``F_z, g, m_p g (s, l), μ F_z, M_err (s, l), M_base (s, l), F (s, l), p (s, l)``,
            shape (13, N).
        table: The samples' polygons; ``supported`` (N,) masks the samples that have limits.
        start: The models' 12 state floats (previous, current, integral of the sagittal and lateral
            pendulums, then flywheels).
        variant: ``"ff1"``, ``"ff2"`` or ``"ff3"``.
        snapshot: The sample before which the state is returned (N: after the last), or None.

    Returns:
        ``(out (8, N): x_s, x_l, θ_s, θ_l, M_s, M_l, F_s, F_l; the snapshot's 12 state floats or None)``.
    """
    n = inputs.shape[1]
    out = np.empty((8, n))
    taken = np.zeros(12)
    status = _loop.run(np.asarray(params, dtype=float), np.ascontiguousarray(inputs, dtype=float),
                          np.where(supported, table.index, -1), table.vertices, table.offsets, table.shapes,
                          np.array(start, dtype=float), out, VARIANT_CODES[variant],
                          -1 if snapshot is None else snapshot, taken)
    if status != DONE:
        return None
    return out, None if snapshot is None else tuple(taken.tolist())
