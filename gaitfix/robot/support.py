"""Support polygon: the convex hull of the soles in contact, and distances to its edge.

Each sole is the rectangle ``sole_rect`` of its leg in the sole frame; its
corners are placed in the world by the pattern's foot pose and projected on
the ground (z dropped). The support polygon of a sample is the convex hull
of the corners of the feet whose contact flag is 1 (none in flight).
"""

from __future__ import annotations

import numpy as np

from scipy.spatial.transform import Rotation

from gaitfix.errors import PatternError
from gaitfix.pattern import FOOT_PREFIX, MAX_SOLE_HEIGHT_IN_CONTACT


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
    start = polygon
    edge = np.roll(polygon, -1, axis=0) - start
    length = np.linalg.norm(edge, axis=1)
    offset = point - start
    # Inward normal of a CCW edge (ex, ey) is (−ey, ex).
    inside_distance = (edge[:, 0] * offset[:, 1] - edge[:, 1] * offset[:, 0]) / length
    if np.all(inside_distance >= 0):
        return float(np.min(inside_distance))
    along = np.clip(np.einsum("ij,ij->i", offset, edge) / length**2, 0.0, 1.0)
    nearest = start + along[:, None] * edge
    return -float(np.min(np.linalg.norm(point - nearest, axis=1)))


def sole_corners_world(robot, pattern, side: str) -> np.ndarray:
    """Sole rectangle corners of one foot in the world [m], shape (N, 4, 3)."""
    foot = pattern.foot(side)
    rotation = Rotation.from_euler("xyz", foot.rpy).as_matrix()  # R = Rz(yaw) Ry(pitch) Rx(roll)
    return foot.position[:, None, :] + np.einsum("nij,cj->nci", rotation, robot.legs[side].sole_corners)


def check_soles_on_ground(robot, pattern, tolerance: float = MAX_SOLE_HEIGHT_IN_CONTACT) -> None:
    """Raise PatternError when a sole corner of a foot in contact is off the ground by more than ``tolerance`` [m].

    The pattern itself checks the sole frame origin; this checks the whole
    rectangle, which catches a foot tilted while it supports.
    """
    for side, prefix in FOOT_PREFIX.items():
        height = np.max(np.abs(sole_corners_world(robot, pattern, side)[:, :, 2]), axis=1)
        bad = np.flatnonzero(pattern.foot(side).contact & (height > tolerance))
        if bad.size:
            k = int(bad[0])
            raise PatternError(
                f"foot in contact but a corner of its sole is {height[k] * 1e3:.1f} mm off the ground "
                f"(at most {tolerance * 1e3:g} mm; is the foot tilted?)",
                pattern.source,
                k + 1,
                f"{prefix}_pitch",
                float(pattern.t[k]),
            )


def support_polygons(robot, pattern) -> list[np.ndarray | None]:
    """Per sample the CCW support polygon (M, 2) [m], or None in flight."""
    corners = {side: sole_corners_world(robot, pattern, side)[:, :, :2] for side in robot.legs}
    contacts = {side: pattern.foot(side).contact for side in robot.legs}
    polygons = []
    for k in range(len(pattern)):
        points = [corners[side][k] for side in robot.legs if contacts[side][k]]
        polygons.append(convex_hull(np.concatenate(points)) if points else None)
    return polygons


def margins(points: np.ndarray, polygons: list[np.ndarray | None]) -> np.ndarray:
    """Signed distance of each point (N, 2) to its polygon [m], shape (N,); NaN in flight."""
    return np.array([np.nan if poly is None else signed_distance(p, poly) for p, poly in zip(points, polygons)])
