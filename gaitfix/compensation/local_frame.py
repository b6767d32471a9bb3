"""A pattern's local frame: the world frame moved horizontally to near the pattern, for the arithmetic.

A pattern may be logged in a world frame far from its origin (a one-hour walk covers 4 km; a
robot's log need not start at 0). The pipeline's tolerances are absolute (legs on their soles
to 1e-12 m, a ZMP on the polygon's edge to rounding, …), and at 10 km the spacing of float64 coordinates
is 1.8e-12 m. So the stages run in a local frame: every point column's x, y minus an offset
``o = (o_x, o_y)`` [m], a multiple of :data:`GRID` near the pattern's ZMP, and the results get
``o`` back (:func:`shifted_stages`). Everything the stages compute is invariant under a
horizontal translation (the gravity is vertical, the ground at z = 0), so the results are those
of the pattern near the origin, up to the rounding of the input's own coordinates and of the final
addition.

The offset is a multiple of :data:`GRID` (a power of two), so ``x − o`` is exact for ``|x| ≥ |o|/2``
(both are multiples of the spacing at ``x``), and zero for a pattern whose ZMP lies within
``GRID / 2`` of the origin: such a pattern runs exactly as it would without a local frame.
Points (shifted): ``zmp``, ``zmp0``, ``body``, ``lfoot``, ``rfoot`` (``_x``, ``_y``); vectors (not
shifted): ``pend``, ``mdfd_*``; in the dynamics the root position ``q[:, 0:2]`` and the CoM.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from gaitfix.pattern.gait_pattern import GaitPattern

GRID = 64.0
"""[m] The local frame's offset is a multiple of this (a power of two: ``x − o`` is then exact)."""
POINTS = ("zmp", "zmp0", "body", "lfoot", "rfoot")
"""Column prefixes of points, whose ``_x`` and ``_y`` move with the frame."""


def frame_offset(pattern: GaitPattern) -> np.ndarray:
    """The local frame's offset ``o`` (2,) [m]: the middle of the ZMP's range rounded to a multiple of
    :data:`GRID` (zero within ``GRID / 2`` of the origin)."""
    zmp = [pattern.columns["zmp_x"], pattern.columns["zmp_y"]]
    middle = np.array([0.5 * (float(np.min(v)) + float(np.max(v))) for v in zmp])
    return GRID * np.round(middle / GRID) + 0.0  # + 0.0: no −0.0


def shifted_pattern(pattern: GaitPattern, offset: np.ndarray) -> GaitPattern:
    """``pattern`` with ``offset`` (2,) [m] added to its points' x and y (the same object for a zero offset)."""
    if not np.any(offset):
        return pattern
    updates = {f"{prefix}_{axis}": pattern.columns[f"{prefix}_{axis}"] + value
               for prefix in POINTS for axis, value in zip("xy", offset) if f"{prefix}_{axis}" in pattern.columns}
    return pattern.replaced(**updates)


def shifted_dynamics(dynamics, offset: np.ndarray):
    """:class:`~gaitfix.dynamics.centroidal.Dynamics` with ``offset`` (2,) [m] added to the root position and
    the CoM (the momentum, force and the moment about the ZMP, which moved along, are unchanged)."""
    if not np.any(offset):
        return dynamics
    q, com = dynamics.q.copy(), dynamics.com.copy()
    q[:, :2] += offset
    com[:, :2] += offset
    return replace(dynamics, q=q, com=com)


def shifted_polygons(polygons: list | None, offset: np.ndarray) -> list | None:
    """Support polygons (per sample (M, 2) or None) moved by ``offset`` (2,) [m]; samples that shared a
    polygon object still share one."""
    if polygons is None or not np.any(offset):
        return polygons
    moved: dict[int, np.ndarray] = {}
    return [None if p is None else moved.setdefault(id(p), p + offset) for p in polygons]


def shifted_stages(stages: dict, offset: np.ndarray) -> dict:
    """Each :class:`~gaitfix.compensation.stages.Stage` with its pattern, dynamics and support polygons moved by
    ``offset`` (2,) [m] (its compensation motion, made of vectors, unchanged)."""
    if not np.any(offset):
        return stages
    supports: dict[int, list | None] = {}  # the stages share their support list: moved once
    for stage in stages.values():
        if id(stage.support) not in supports:
            supports[id(stage.support)] = shifted_polygons(stage.support, offset)
    return {name: replace(stage, pattern=shifted_pattern(stage.pattern, offset),
                          dynamics=shifted_dynamics(stage.dynamics, offset), support=supports[id(stage.support)])
            for name, stage in stages.items()}


def shifted_compensation(result, offset: np.ndarray):
    """A :class:`~gaitfix.compensation.stages.Compensation` with its stages moved by ``offset`` (2,) [m]."""
    return result if not np.any(offset) else replace(result, stages=shifted_stages(result.stages, offset))
