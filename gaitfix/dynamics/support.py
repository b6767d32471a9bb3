"""Support polygon: the convex hull of the soles in contact, and distances to its edge.

Each sole is the rectangle ``sole_rect`` of its leg in the sole frame; its
corners are placed in the world by the pattern's foot pose and projected on
the horizontal plane (z dropped). The support polygon of a sample is the convex hull
of the corners of the feet whose contact flag is 1 (none in flight).
"""

from __future__ import annotations

import numpy as np

from gaitfix.errors import PatternError
from gaitfix.geometry.lie import rpy_matrix
from gaitfix.geometry.polygons import convex_hull
from gaitfix.numerics.chunks import chunks
from gaitfix.pattern.columns import FOOT_PREFIX
from gaitfix.pattern.contract import MAX_SOLE_MOTION_IN_CONTACT, contact_phase_starts


def sole_corners_world(robot, pattern, side: str) -> np.ndarray:
    """Sole rectangle corners of one foot in the world [m], shape (N, 4, 3)."""
    foot = pattern.foot(side)
    rotation = rpy_matrix(foot.rpy)  # R = Rz(yaw) Ry(pitch) Rx(roll)
    return foot.position[:, None, :] + np.einsum("nij,cj->nci", rotation, robot.legs[side].sole_corners)


def check_soles_on_ground(robot, pattern, tolerance: float = MAX_SOLE_MOTION_IN_CONTACT) -> None:
    """Raise PatternError when a sole corner of a foot in contact moves vertically by more than ``tolerance`` [m]
    from where it was at touchdown (the first sample of its contact phase).

    The pattern itself checks the sole frame origin; this checks the whole rectangle, which catches
    a foot tilting while it supports (a sole in contact rests on its surface, at any height and slope).
    A corner ``c`` of the sole frame is at height ``z + (R c)_z = z − sθ c_x + cθ sφ c_y + cθ cφ c_z``.
    """
    cols = pattern.columns
    for side, prefix in FOOT_PREFIX.items():
        corners = robot.legs[side].sole_corners  # (4, 3) in the sole frame
        starts = contact_phase_starts(cols[f"{prefix}_contact"])
        for block in chunks(len(pattern), CHECK_ROWS):
            index = np.arange(block.start, block.stop)[starts[block.start:block.stop] >= 0]
            if not index.size:
                continue
            moved = np.max(np.abs(_corner_heights(cols, prefix, index, corners)
                                  - _corner_heights(cols, prefix, starts[index], corners)), axis=1)
            bad = np.flatnonzero(moved > tolerance)
            if bad.size:
                k = int(index[bad[0]])
                raise PatternError(
                    f"foot in contact but a corner of its sole is {moved[bad[0]] * 1e3:.1f} mm off the ground "
                    f"(from where it touched down at row {pattern.row(int(starts[k]))}; at most "
                    f"{tolerance * 1e3:g} mm; is the foot tilted?)",
                    pattern.source,
                    pattern.row(k),
                    f"{prefix}_pitch",
                    float(pattern.t[k]),
                )


def _corner_heights(columns, prefix: str, index: np.ndarray, corners: np.ndarray) -> np.ndarray:
    """The heights [m] of the sole ``corners`` (4, 3) of foot ``prefix`` at the samples ``index`` (K,), (K, 4)."""
    roll, pitch = columns[f"{prefix}_roll"][index], columns[f"{prefix}_pitch"][index]
    row = np.stack([-np.sin(pitch), np.cos(pitch) * np.sin(roll), np.cos(pitch) * np.cos(roll)], axis=1)
    return columns[f"{prefix}_z"][index][:, None] + row @ corners.T


CHECK_ROWS = 65536
"""Samples :func:`check_soles_on_ground` checks at a time: bounds the sole corners (N, 4, 3) of a long pattern."""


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
