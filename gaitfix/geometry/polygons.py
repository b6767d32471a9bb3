"""Convex polygons in the ground plane: hulls, signed distances, shrinking, chords.

Polygons are (M, 2) arrays of vertices [m]; the functions say which orientation they take.
The support polygon of a sample is one (:mod:`gaitfix.dynamics.support`), and so are the soles'
footprints `init-robot` measures (:mod:`gaitfix.init_robot.soles`).
"""

from __future__ import annotations

import math

import numpy as np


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


def shrink_polygon(polygon: np.ndarray, margin: float) -> np.ndarray:
    """A convex polygon (M, 2), either orientation, shrunk by ``margin`` [m] (its inner parallel body).

    Clips the polygon by each edge moved inward (Sutherland–Hodgman); empty
    result (shape (0, 2)) when the polygon is narrower than 2 · margin. In Python floats (a
    polygon has a few vertices; no BLAS dot products; docs/performance.md).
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


def _edge_table(polygons: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The CCW edges of P ``polygons`` of M corners each (M, 2): their starts and vectors [m], each
    (P, M, 2), and their lengths [m] (P, M)."""
    starts = np.array(polygons, dtype=float).reshape(len(polygons), -1, 2)
    edges = np.roll(starts, -1, axis=1) - starts
    return starts, edges, np.linalg.norm(edges, axis=2)


def _edge_distances(points: np.ndarray, start: np.ndarray, edge: np.ndarray, length: np.ndarray) -> np.ndarray:
    """Signed distances [m] of points (K, 2), each to the convex CCW polygon of edges starting at ``start``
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
    of the distinct polygon objects). Inside: the smallest distance to an edge line along the inward
    normal (−e_y, e_x) of each CCW edge e; outside: minus the distance to the nearest point of the
    boundary. A sample's distance does not depend on the other samples.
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
