"""Support polygon: the convex hull of the soles in contact, and distances to its edge.

Each sole is the rectangle ``sole_rect`` of its leg in the sole frame; its
corners are placed in the world by the pattern's foot pose and projected on
the ground (z dropped). The support polygon of a sample is the convex hull
of the corners of the feet whose contact flag is 1 (none in flight).
"""

from __future__ import annotations

import numpy as np


from gaitfix.errors import PatternError
from gaitfix.pattern import FOOT_PREFIX, MAX_SOLE_HEIGHT_IN_CONTACT
from gaitfix.robot.lie import rpy_matrix


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Counter-clockwise convex hull of 2D points (Andrew's monotone chain), shape (M, 2)."""
    pts = sorted(set(map(tuple, np.round(points, 15))))
    if len(pts) <= 2:
        return np.array(pts)

    def half(sequence):
        chain = []
        for p in sequence:
            while len(chain) >= 2 and _cross(chain[-2], chain[-1], p) <= 0:
                chain.pop()
            chain.append(p)
        return chain[:-1]

    return np.array(half(pts) + half(reversed(pts)))


def _cross(o, a, b) -> float:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def signed_distance(point: np.ndarray, polygon: np.ndarray) -> float:
    """Distance [m] from ``point`` (2,) to the edge of a convex CCW ``polygon`` (M, 2).

    Positive inside, negative outside, zero on the edge.
    """
    return float(signed_distances(np.asarray(point, dtype=float)[None], polygon)[0])


def sole_corners_world(robot, pattern, side: str) -> np.ndarray:
    """Sole rectangle corners of one foot in the world [m], shape (N, 4, 3)."""
    foot = pattern.foot(side)
    rotation = rpy_matrix(foot.rpy)  # R = Rz(yaw) Ry(pitch) Rx(roll)
    return foot.position[:, None, :] + np.einsum("nij,cj->nci", rotation, robot.legs[side].sole_corners)


def check_soles_on_ground(robot, pattern, tolerance: float = MAX_SOLE_HEIGHT_IN_CONTACT) -> None:
    """Raise PatternError when a sole corner of a foot in contact is off the ground by more than ``tolerance`` [m].

    The pattern itself checks the sole frame origin; this checks the whole
    rectangle, which catches a foot tilted while it supports.
    """
    for start in range(0, len(pattern), CHECK_ROWS):  # in blocks: (N, 4, 3) corners of a long pattern are large
        rows = pattern.rows(start, start + CHECK_ROWS)
        for side, prefix in FOOT_PREFIX.items():
            height = np.max(np.abs(sole_corners_world(robot, rows, side)[:, :, 2]), axis=1)
            bad = np.flatnonzero(rows.foot(side).contact & (height > tolerance))
            if bad.size:
                k = int(bad[0])
                raise PatternError(
                    f"foot in contact but a corner of its sole is {height[k] * 1e3:.1f} mm off the ground "
                    f"(at most {tolerance * 1e3:g} mm; is the foot tilted?)",
                    pattern.source,
                    rows.row(k),
                    f"{prefix}_pitch",
                    float(rows.t[k]),
                )


CHECK_ROWS = 65536
"""Samples :func:`check_soles_on_ground` checks at a time."""


def support_polygons(robot, pattern) -> list[np.ndarray | None]:
    """Per sample the CCW support polygon (M, 2) [m], or None in flight.

    Samples with the same soles in contact at the same places share one polygon object
    (feet in contact do not move, so a pattern has only a few distinct polygons): the
    samples are grouped by the bytes of their corners in contact and contact flags, and
    each group's hull is computed once.
    """
    sides, n = tuple(robot.legs), len(pattern)
    corners = np.stack([sole_corners_world(robot, pattern, side)[:, :, :2] for side in sides], axis=1)  # (N, S, 4, 2)
    contact = np.stack([pattern.foot(side).contact for side in sides], axis=1)  # (N, S)
    key = np.zeros((n, len(sides), 4 * 2 + 1))  # a foot's corners if in contact (else 0) and its flag
    key[contact, :8] = corners[contact].reshape(-1, 8)
    key[:, :, 8] = contact
    rows = np.ascontiguousarray(key.reshape(n, -1))
    _, first, inverse = np.unique(rows.view(np.dtype((np.void, rows.itemsize * rows.shape[1]))).ravel(),
                                  return_index=True, return_inverse=True)
    hulls = [convex_hull(corners[k][contact[k]].reshape(-1, 2)) if contact[k].any() else None for k in first]
    return [hulls[i] for i in inverse.reshape(-1).tolist()]


def signed_distances(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Signed distances [m] of many points (K, 2) to one convex CCW polygon (M, 2), shape (K,).

    Inside: the smallest distance to an edge line along the inward normal (−e_y, e_x) of each
    CCW edge e; outside: minus the distance to the nearest point of the boundary.
    """
    return _edge_distances(points, *_edge_table([polygon]))


def _edge_table(polygons: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The CCW edges of P ``polygons`` of M corners each (M, 2): their starts and vectors [m], each
    (P, M, 2), and their lengths [m] (P, M)."""
    starts = np.array(polygons, dtype=float).reshape(len(polygons), -1, 2)
    edges = np.roll(starts, -1, axis=1) - starts
    return starts, edges, np.linalg.norm(edges, axis=2)


def _edge_distances(points: np.ndarray, start: np.ndarray, edge: np.ndarray, length: np.ndarray) -> np.ndarray:
    """:func:`signed_distances` of points (K, 2), each to the polygon of edges starting at ``start``
    along ``edge`` (K, M, 2) of lengths ``length`` (K, M) [m] (:func:`_edge_table`; or (1, M, 2) and
    (1, M): one polygon for all), shape (K,)."""
    offset = points[:, None, :] - start
    inside = (edge[..., 0] * offset[..., 1] - edge[..., 1] * offset[..., 0]) / length
    out = np.min(inside, axis=1)
    away = np.flatnonzero(~np.all(inside >= 0, axis=1))  # the boundary's nearest point only for these
    if away.size:
        offset = offset[away]
        start, edge, length = (a if len(a) == 1 else a[away] for a in (start, edge, length))
        along = np.clip(np.einsum("kij,kij->ki", offset, np.broadcast_to(edge, offset.shape)) / length**2, 0.0, 1.0)
        nearest = start + along[..., None] * edge
        out[away] = -np.min(np.linalg.norm(points[away, None, :] - nearest, axis=2), axis=1)
    return out


def margins(polygons: list[np.ndarray | None], *points: np.ndarray) -> tuple[np.ndarray, ...]:
    """Signed distance [m] of each point to its sample's polygon, shape (N,) per point set (N, 2) of
    ``points``; NaN in flight.

    The samples whose polygons have the same number of corners are measured together, every point
    set at once, each point against its own polygon's edges (gathered from the :func:`_edge_table`
    of the distinct polygon objects): bit for bit :func:`signed_distances` of each.
    """
    out = tuple(np.full(len(p), np.nan) for p in points)
    ids = np.fromiter(map(id, polygons), dtype=np.int64, count=len(polygons))
    samples = np.flatnonzero(ids != id(None))
    if samples.size == 0:
        return out
    _, first, which = np.unique(ids[samples], return_index=True, return_inverse=True)
    shapes = [polygons[k] for k in samples[first]]  # the distinct polygons: samples[i] has shapes[which[i]]
    which = which.reshape(-1)
    corners = np.array([len(shape) for shape in shapes])
    for count in sorted(set(corners.tolist())):  # not np.unique without return_*: its first call imports numpy.ma
        alike = np.flatnonzero(corners == count)
        table = _edge_table([shapes[i] for i in alike])
        position = np.zeros(len(shapes), dtype=np.intp)  # of each polygon in the table
        position[alike] = np.arange(len(alike))
        mine = np.flatnonzero(corners[which] == count)
        rows, index = samples[mine], np.tile(position[which[mine]], len(points))
        distances = _edge_distances(np.concatenate([p[rows] for p in points]), *(a[index] for a in table))
        for part, values in zip(out, np.split(distances, len(points))):
            part[rows] = values
    return out
