"""The sagittal and lateral planes, in the body's heading frame, and their signs.

The heading frame is the world frame rotated about z by the body's yaw ψ.
Per plane, a position, a force, a moment and an angle:

==========  ==============  ===========  =============  ==========
plane       position        force        moment M       angle θ
==========  ==============  ===========  =============  ==========
sagittal    x (heading)     F_x          M_y            pitch
lateral     y (heading)     F_y          −M_x           −roll
==========  ==============  ===========  =============  ==========

so that in both a positive M pushes the body along the positive position
(Takenaka 2009, Eq. 1) and one planar algorithm serves both. Arrays of
"plane values" have shape (N, 2): column 0 sagittal, column 1 lateral.
"""

from __future__ import annotations

import numpy as np

PLANES = ("sagittal", "lateral")


def _rotate(xy: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """Rotate 2D vectors (N, 2) by angles ``yaw`` (N,) [rad] about z."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.stack([c * xy[:, 0] - s * xy[:, 1], s * xy[:, 0] + c * xy[:, 1]], axis=1)


def world_to_heading(xy: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """World-frame horizontal vectors (N, 2) in the heading frame: ``Rz(−ψ) v``."""
    return _rotate(xy, -yaw)


def heading_to_world(xy: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """Heading-frame horizontal vectors (N, 2) in the world frame: ``Rz(ψ) v``."""
    return _rotate(xy, yaw)


def moments_to_planes(moment: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """World moments (N, 3) [N·m] → plane moments (N, 2): ``(M_y, −M_x)`` of the heading frame."""
    heading = world_to_heading(moment[:, :2], yaw)
    return np.stack([heading[:, 1], -heading[:, 0]], axis=1)


def planes_to_moments(plane_moment: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """Plane moments (N, 2) → world horizontal moments (N, 2) ``(M_x, M_y)`` [N·m]."""
    heading = np.stack([-plane_moment[:, 1], plane_moment[:, 0]], axis=1)
    return heading_to_world(heading, yaw)
