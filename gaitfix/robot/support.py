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
    start = polygon[None, :, :]
    edge = np.roll(polygon, -1, axis=0)[None] - start
    length = np.linalg.norm(edge, axis=2)
    offset = points[:, None, :] - start
    inside = (edge[..., 0] * offset[..., 1] - edge[..., 1] * offset[..., 0]) / length
    out = np.min(inside, axis=1)
    away = np.flatnonzero(~np.all(inside >= 0, axis=1))  # the boundary's nearest point only for these
    if away.size:
        offset = offset[away]
        along = np.clip(np.einsum("kij,kij->ki", offset, np.broadcast_to(edge, offset.shape)) / length**2, 0.0, 1.0)
        nearest = start + along[..., None] * edge
        out[away] = -np.min(np.linalg.norm(points[away, None, :] - nearest, axis=2), axis=1)
    return out


def margins(polygons: list[np.ndarray | None], *points: np.ndarray) -> tuple[np.ndarray, ...]:
    """Signed distance [m] of each point to its sample's polygon, shape (N,) per point set (N, 2) of
    ``points``; NaN in flight. The samples sharing a polygon object are measured together, every
    point set at once (:func:`signed_distances` is per point)."""
    out = tuple(np.full(len(p), np.nan) for p in points)
    for indices in _groups(polygons):
        distances = signed_distances(np.concatenate([p[indices] for p in points]), polygons[indices[0]])
        for part, values in zip(out, np.split(distances, len(points))):
            part[indices] = values
    return out


def _groups(polygons: list) -> list[np.ndarray]:
    """The samples (index arrays, increasing) sharing each polygon object, flight samples left out."""
    ids = np.fromiter((0 if polygon is None else id(polygon) for polygon in polygons), dtype=np.int64,
                      count=len(polygons))  # no object has the id 0
    order = np.argsort(ids, kind="stable")
    ordered = ids[order]
    starts = np.flatnonzero(np.concatenate([[True], ordered[1:] != ordered[:-1]]))
    return [group for group, first in zip(np.split(order, starts[1:]), ordered[starts]) if first != 0]
