"""The pipeline's input stage: what every run of the stages first computes from the rows it is given.

Per sample the soles' support polygon, the same shrunk by the margin in heading coordinates (the loops'
limits), its prepared form for the loops, and the detailed model's dynamics of the rows as given (the
legs' IK included). None of it depends on the run's options, so the two candidates of an ``auto`` knee
choice (:mod:`gaitfix.compensation.knee.choice`), which run the same rows, share it: within :func:`shared`,
:func:`input_stage` computes it once per distinct rows (by content: every column's bytes) and hands the
same objects to the next run of the same rows. The stages only read them.
"""

from __future__ import annotations

import hashlib
from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from gaitfix.compensation.loop.feedforward import prepare_loop_polygons
from gaitfix.compensation.loop.limits import PolygonTable, polygon_table
from gaitfix.compensation.planes import world_to_heading
from gaitfix.dynamics.centroidal import Dynamics, evaluate
from gaitfix.dynamics.support import support_polygons
from gaitfix.geometry.polygons import shrink_polygon
from gaitfix.pattern.gait_pattern import GaitPattern

_memo: ContextVar[dict | None] = ContextVar("gaitfix_input_stages", default=None)


@dataclass
class InputStage:
    """The input stage of some rows (module docstring).

    Attributes:
        support: Per sample the support polygon of the soles in contact (world frame), or None in flight.
        polygons: Per sample that polygon shrunk by the margin [m], heading frame (:func:`heading_polygons`).
        dynamics: The detailed model's dynamics of the rows.
    """

    support: list
    polygons: list
    dynamics: Dynamics

    @cached_property
    def prepared(self):
        """``polygons`` prepared for the loops, once (:func:`~gaitfix.compensation.loop.feedforward.prepare_loop_polygons`)."""
        return prepare_loop_polygons(self.polygons)


@contextmanager
def shared() -> Iterator[None]:
    """Within: :func:`input_stage` computes each distinct rows' input stage once (nested: the outer memo)."""
    if _memo.get() is not None:
        yield
        return
    token = _memo.set({})
    try:
        yield
    finally:
        _memo.reset(token)


def input_stage(robot, pattern: GaitPattern, margin: float) -> InputStage:
    """The :class:`InputStage` of ``pattern``'s rows, polygons shrunk by ``margin`` [m]; within :func:`shared`
    the one already computed for rows of the same content, if any."""
    memo = _memo.get()
    key = None if memo is None else (_content(pattern), margin, id(robot))
    if key is not None and key in memo:
        return memo[key]
    support = support_polygons(robot, pattern)  # the stages move the body, not the feet
    polygons = heading_polygons(pattern, margin, support)
    stage = InputStage(support, polygons, evaluate(robot, pattern))
    if key is not None:
        memo[key] = stage
    return stage


def _content(pattern: GaitPattern) -> bytes:
    """A digest of every column's name and values (the rows' content, whatever object holds them)."""
    digest = hashlib.blake2b(digest_size=32)
    for name in sorted(pattern.columns):
        digest.update(name.encode())
        digest.update(np.ascontiguousarray(pattern.columns[name], dtype=float).tobytes())
    return digest.digest()


def heading_polygons(pattern: GaitPattern, margin: float, support: list) -> PolygonTable:
    """Per sample the support polygon (``support``) shrunk by ``margin`` [m], in heading coordinates (or None),
    as the run's :class:`~gaitfix.compensation.loop.limits.PolygonTable` (the loops' limits read it).

    Each polygon is shrunk once and turned once per distinct yaw, all the yaws of its samples in one go
    (a turning walk has a yaw per sample): one table entry per polygon and yaw. A polygon narrower than
    two margins stands as its centre.
    """
    yaw = pattern.columns["body_yaw"]
    groups: dict[int, list[int]] = {}  # samples per polygon object (the support list holds them)
    for k, polygon in enumerate(support):
        if polygon is not None:
            groups.setdefault(id(polygon), []).append(k)
    entries: list = []
    index = np.full(len(support), -1, dtype=np.int64)
    for samples in groups.values():
        polygon = support[samples[0]]
        small = shrink_polygon(polygon, margin)
        small = small if len(small) else polygon.mean(axis=0, keepdims=True)  # narrower than 2 margins: its centre
        angles, which = np.unique(yaw[samples], return_inverse=True)
        corners = np.repeat(small[None], len(angles), axis=0).reshape(-1, 2)
        index[samples] = len(entries) + which.reshape(-1)
        entries += list(world_to_heading(corners, np.repeat(angles, len(small))).reshape(len(angles), len(small), 2))
    return polygon_table(entries, index)
