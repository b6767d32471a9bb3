"""The ground of a replay, from the pattern's contact surfaces: today's floor, a plane, or stairs of boxes.

A **footprint** is a sole's rectangle (the robot's ``sole_rect``) at the sole's pose at the first sample of
one contact phase (a run of samples with the contact flag set; the contract holds the sole at rest there).
Footprints whose four corners lie within :data:`SURFACE_TOLERANCE` of the plane of an earlier one share
its **surface**: that plane, in the frame of that earlier sole (its origin, its axes: z the normal).

- Every corner within :data:`FLAT_TOLERANCE` of z = 0 (what docs/gait-pattern.md calls flat ground):
  the floor exactly as before, the plane z = 0 (:data:`~gaitfix.replay.scene.GROUND`).
- One surface: that infinite plane (a walk lifted by 1 m, or on a slope).
- Several: the lowest surface, if it is level, is the floor plane at its height; every other surface
  is a box (``gaitfix_terrain_<i>``) whose top face lies in the surface's plane, in its frame, and covers
  the surface's footprints (their bounding rectangle in that frame), widened by up to :data:`MARGIN` per
  side but by at most half the gap to any footprint of a lower surface beyond that side (so a stair's box
  does not reach over the sole on the stair below); it reaches down through the floor. Without a level
  lowest surface, the floor plane lies :data:`FLOOR_DEPTH` below the lowest corner and every surface is
  a box.

World geoms do not collide with one another; the soles collide with every terrain geom.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
import pinocchio as pin

FLAT_TOLERANCE = 0.002
"""[m] Corners this close to z = 0 are on today's flat floor (the pattern contract's flat-ground tolerance)."""
SURFACE_TOLERANCE = 0.001
"""[m] A footprint whose corners are this close to a surface's plane lies on that surface."""
LEVEL_TOLERANCE = 1e-9
"""A surface is level when its normal's horizontal part is at most this long."""
MARGIN = 0.05
"""[m] How far a box reaches beyond its footprints, per side, at most."""
FLOOR_DEPTH = 0.5
"""[m] Floor depth below the lowest corner when no surface is level."""


@dataclass(frozen=True)
class Surface:
    """A plane the soles stand on: ``rotation`` (3, 3) (z the normal) and ``origin`` [m] (3,) of its frame, the
    ``footprints`` [m] (K, 4, 3) on it (world corners)."""

    rotation: np.ndarray
    origin: np.ndarray
    footprints: np.ndarray

    @property
    def level(self) -> bool:
        """Whether the plane is horizontal."""
        return bool(np.linalg.norm(self.rotation[:2, 2]) <= LEVEL_TOLERANCE)

    def local(self, points: np.ndarray) -> np.ndarray:
        """``points`` [m] (…, 3) in the surface's frame."""
        return (np.asarray(points) - self.origin) @ self.rotation

    def distance(self, points: np.ndarray) -> np.ndarray:
        """Signed height [m] of ``points`` (…, 3) over the plane, along its normal."""
        return self.local(points)[..., 2]


@dataclass(frozen=True)
class Box:
    """A terrain box: centre [m] (3,), rotation (3, 3), half sizes [m] (3,); its top face is at
    ``centre + rotation[:, 2] half[2]``."""

    centre: np.ndarray
    rotation: np.ndarray
    half: np.ndarray

    @property
    def top_corners(self) -> np.ndarray:
        """The top face's corners [m] (4, 3)."""
        signs = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], dtype=np.float64)
        local = np.column_stack([signs * self.half[:2], np.full(4, self.half[2])])
        return self.centre + local @ self.rotation.T


@dataclass(frozen=True)
class Terrain:
    """The replay's ground: a floor plane (``floor_origin`` [m] (3,), ``floor_rotation`` (3, 3)) and boxes."""

    floor_origin: np.ndarray
    floor_rotation: np.ndarray
    boxes: tuple[Box, ...]
    flat: bool

    def height_at_start(self, pattern, robot, sides) -> float:
        """Where the lowest sole corner of ``sides`` goes at the replay's start [m]: 0 on flat ground,
        else the lowest of those soles' corners in the pattern's first sample."""
        if self.flat:
            return 0.0
        return float(min(footprint(pattern, robot, side, 0)[:, 2].min() for side in sides))


def footprint(pattern, robot, side: str, row: int) -> np.ndarray:
    """World corners [m] (4, 3) of foot ``side``'s sole rectangle at sample ``row``."""
    foot = pattern.foot(side)
    rotation = pin.rpy.rpyToMatrix(np.asarray(foot.rpy[row], dtype=np.float64))
    return foot.position[row] + robot.legs[side].sole_corners @ rotation.T


def contact_surfaces(pattern, robot) -> list[Surface]:
    """The pattern's surfaces (module docstring), in the order of their first footprint (left foot first)."""
    surfaces: list[tuple[np.ndarray, np.ndarray, list]] = []
    for side in robot.legs:
        foot = pattern.foot(side)
        contact = foot.contact.astype(np.int8)
        starts = np.flatnonzero(np.diff(np.concatenate([[0], contact])) == 1)
        for row in starts:
            corners = footprint(pattern, robot, side, int(row))
            for rotation, origin, members in surfaces:
                if np.max(np.abs((corners - origin) @ rotation[:, 2])) <= SURFACE_TOLERANCE:
                    members.append(corners)
                    break
            else:
                rotation = pin.rpy.rpyToMatrix(np.asarray(foot.rpy[row], dtype=np.float64))
                surfaces.append((rotation, np.array(foot.position[row], dtype=np.float64), [corners]))
    return [Surface(r, o, np.array(m)) for r, o, m in surfaces]


def _box(surface: Surface, lower: list[Surface], floor_z: float) -> Box:
    """The box of ``surface`` over a floor at ``floor_z`` [m], clear of the footprints of ``lower`` (docstring)."""
    local = surface.local(surface.footprints.reshape(-1, 3))[:, :2]
    lo, hi = local.min(axis=0), local.max(axis=0)
    grow_lo, grow_hi = np.full(2, MARGIN), np.full(2, MARGIN)
    for other in lower:
        for corners in other.footprints:
            p = surface.local(corners)[:, :2]
            for axis in (0, 1):
                across = 1 - axis
                if p[:, across].max() < lo[across] - MARGIN or p[:, across].min() > hi[across] + MARGIN:
                    continue
                if p[:, axis].min() >= hi[axis]:
                    grow_hi[axis] = min(grow_hi[axis], 0.5 * (p[:, axis].min() - hi[axis]))
                if p[:, axis].max() <= lo[axis]:
                    grow_lo[axis] = min(grow_lo[axis], 0.5 * (lo[axis] - p[:, axis].max()))
    lo, hi = lo - grow_lo, hi + grow_hi
    top = surface.origin + surface.rotation[:, :2] @ (0.5 * (lo + hi))
    rim = np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]])
    highest = float(np.max(surface.origin[2] + rim @ surface.rotation[2, :2]))
    depth = (highest - floor_z) / surface.rotation[2, 2]  # every bottom corner at or below the floor
    half = np.array([0.5 * (hi[0] - lo[0]), 0.5 * (hi[1] - lo[1]), 0.5 * depth])
    return Box(centre=top - surface.rotation[:, 2] * half[2], rotation=surface.rotation.copy(), half=half)


def terrain_of(pattern, robot) -> Terrain:
    """The :class:`Terrain` of ``pattern``'s contact surfaces (module docstring)."""
    surfaces = contact_surfaces(pattern, robot)
    corners = np.concatenate([s.footprints.reshape(-1, 3) for s in surfaces]) if surfaces else np.zeros((1, 3))
    if np.max(np.abs(corners[:, 2])) <= FLAT_TOLERANCE:
        return Terrain(np.zeros(3), np.eye(3), (), True)
    if len(surfaces) == 1:
        return Terrain(surfaces[0].origin.copy(), surfaces[0].rotation.copy(), (), False)
    lowest = min(surfaces, key=lambda s: float(s.footprints[..., 2].max()))
    if lowest.level:
        others = [s for s in surfaces if s is not lowest]
        floor_origin, floor_rotation = np.array([0.0, 0.0, lowest.origin[2]]), np.eye(3)
    else:
        others = surfaces
        floor_origin, floor_rotation = np.array([0.0, 0.0, float(corners[:, 2].min()) - FLOOR_DEPTH]), np.eye(3)
    heights = {id(s): float(s.footprints[..., 2].max()) for s in surfaces}
    boxes = tuple(_box(s, [o for o in surfaces if heights[id(o)] < heights[id(s)] - SURFACE_TOLERANCE],
                       float(floor_origin[2])) for s in others)
    return Terrain(floor_origin, floor_rotation, boxes, False)


def _quaternion(rotation: np.ndarray) -> list[float]:
    """MuJoCo's ``(w, x, y, z)`` of a rotation matrix (3, 3)."""
    x, y, z, w = pin.Quaternion(np.asarray(rotation, dtype=np.float64)).coeffs()
    return [float(w), float(x), float(y), float(z)]


def add_terrain(spec, terrain: Terrain, floor_name: str, contact: dict) -> None:
    """Add ``terrain``'s floor plane (named ``floor_name``) and boxes to the MjSpec's world body, each with the
    ``contact`` attributes (contype, conaffinity, friction, solref, solimp)."""
    spec.worldbody.add_geom(name=floor_name, type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0.0, 0.0, 1.0],
                            pos=terrain.floor_origin.tolist(), quat=_quaternion(terrain.floor_rotation), **contact)
    for i, box in enumerate(terrain.boxes):
        spec.worldbody.add_geom(name=f"gaitfix_terrain_{i}", type=mujoco.mjtGeom.mjGEOM_BOX, size=box.half.tolist(),
                                pos=box.centre.tolist(), quat=_quaternion(box.rotation), **contact)
