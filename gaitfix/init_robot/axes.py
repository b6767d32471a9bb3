"""Finding the robot's forward and up in its URDF's root link frame (for ``gaitfix init-robot``).

At q = 0 the legs hang straight and the feet are flat (the convention of
:mod:`gaitfix.init_robot.soles`). In the root link's frame:

- **up** ``u`` is from the ankles' midpoint to the hips' midpoint (feet below hips);
- **left** ``l``, when the names tell the sides, is from the right leg to the
  left one (hips and ankles summed), made orthogonal to ``u``; then
  **forward** ``f = l × u`` (x = y × z in the body frame). The toes check it:
  a foot reaching :data:`TOE_RATIO` times further behind its ankle than
  ahead gets a CHECK (Talos's feet reach 0.113 m behind, 0.100 m ahead);
- when the names do not tell, **forward** is the footprints' long axis
  (principal axis of their points in the ground plane), pointing to where
  they reach further from the ankles (the toes), and ``l = u × f`` (a CHECK
  unless :data:`TOE_RATIO` times further); without foot geometry, the root
  link's x made orthogonal to ``u``.

``R_root_body = [f l u]`` (columns: the body axes in the root link's frame) is
snapped to the nearest signed permutation of the root link's axes when every
axis is within :data:`SNAP_ANGLE` of it (URDFs draw their links on axes; the
legs of G1 splay a few degrees at q = 0), else kept as measured with a CHECK.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from gaitfix.init_robot.soles import FOOTPRINT_HEIGHT

SNAP_ANGLE = np.radians(15.0)
"""A measured body axis this close [rad] to a root link axis is taken as that axis."""
TOE_RATIO = 1.5
"""The toes tell forward when a foot reaches this many times further ahead of its ankle than behind."""
AXIS_NAMES = ("x", "y", "z")


@dataclass(frozen=True)
class FoundAxes:
    """The body frame found in the root link's frame.

    Attributes:
        rotation: ``R_root_body`` (3, 3): columns forward, left, up in the root link's axes.
        note: How they were found, for the config's comment.
        warnings: What the user must check.
    """

    rotation: np.ndarray
    note: str
    warnings: tuple[str, ...]

    @property
    def rpy(self) -> tuple[float, float, float]:
        """``rotation`` as the config's ``body_rpy`` [rad]; exactly zero for the identity."""
        if np.array_equal(self.rotation, np.eye(3)):
            return (0.0, 0.0, 0.0)
        return tuple(float(v) for v in pin.rpy.matrixToRpy(self.rotation))

    def describe(self) -> str:
        """``forward = root −x, left = root −y, up = root +z`` (axes written as root link components)."""
        return ", ".join(f"{name} = root {_axis_name(self.rotation[:, i])}"
                         for i, name in enumerate(("forward", "left", "up")))


def _unit(vector: np.ndarray) -> np.ndarray:
    return vector / np.linalg.norm(vector)


def _axis_name(vector: np.ndarray) -> str:
    i = int(np.argmax(np.abs(vector)))
    if abs(abs(vector[i]) - 1.0) < 1e-12:
        return ("+" if vector[i] > 0 else "−") + AXIS_NAMES[i]
    return "(" + ", ".join(f"{v:+.3f}" for v in vector) + ")"


def snapped(rotation: np.ndarray) -> np.ndarray | None:
    """The signed permutation matrix nearest to ``rotation`` (3, 3) if every column is within
    :data:`SNAP_ANGLE` of its own, else None."""
    best = None
    for order in itertools.permutations(range(3)):
        for signs in itertools.product((1.0, -1.0), repeat=3):
            candidate = np.zeros((3, 3))
            candidate[list(order), [0, 1, 2]] = signs
            if np.linalg.det(candidate) < 0:
                continue
            worst = np.min(np.sum(candidate * rotation, axis=0))  # cos of each column's angle
            if best is None or worst > best[0]:
                best = (worst, candidate)
    return best[1] if best[0] >= np.cos(SNAP_ANGLE) else None


def toe_reach(points: np.ndarray, ankle: np.ndarray, direction: np.ndarray) -> tuple[float, float]:
    """How far [m] ``points`` (N, 3) reach ahead of and behind ``ankle`` (3,) along ``direction``."""
    along = (points - ankle) @ direction
    return float(along.max()), float(-along.min())


def find_axes(hips: dict, ankles: dict, foot_points: dict, named: bool) -> FoundAxes:
    """The body frame of a robot from its legs at q = 0, all in the root link's frame.

    Args:
        hips: Per side, the first leg joint's origin [m], shape (3,).
        ankles: Per side, the last leg joint's origin [m], shape (3,).
        foot_points: Per side, the points of the foot's shapes [m], shape (N, 3), or None; those within
            :data:`~gaitfix.init_robot.soles.FOOTPRINT_HEIGHT` of the lowest along up are its footprint.
        named: Whether the sides come from the names (else ``left``/``right`` are arbitrary).
    """
    up = _unit((hips["left"] + hips["right"]) / 2 - (ankles["left"] + ankles["right"]) / 2)
    feet = [s for s in ("left", "right") if foot_points.get(s) is not None]
    footprints = {}
    for side in feet:
        height = foot_points[side] @ up
        footprints[side] = foot_points[side][height <= height.min() + FOOTPRINT_HEIGHT]
    warnings = []
    if named:
        lateral = hips["left"] - hips["right"] + ankles["left"] - ankles["right"]
        left = _unit(lateral - (lateral @ up) * up)
        forward = np.cross(left, up)
        note = ("left and right from the names, up from the ankles to the hips, forward = left × up")
    elif feet:
        flat = np.vstack([footprints[s] - ankles[s] for s in feet])
        flat = flat - np.outer(flat @ up, up)
        _, _, axes = np.linalg.svd(flat - flat.mean(axis=0), full_matrices=False)
        forward = _unit(axes[0] - (axes[0] @ up) * up)
        note = "the names do not tell the sides: up from the ankles to the hips, forward along the feet"
    else:
        forward = _unit(np.array([1.0, 0.0, 0.0]) - up[0] * up)
        note = ("the names do not tell the sides and the feet have no geometry: up from the ankles to the "
                "hips, forward taken as the root link's x")
        warnings.append("forward is a guess (no foot geometry, no side names): check body_rpy")
    if feet:
        ahead = sum(toe_reach(footprints[s], ankles[s], forward)[0] for s in feet) / len(feet)
        behind = sum(toe_reach(footprints[s], ankles[s], forward)[1] for s in feet) / len(feet)
        if not named and behind > ahead:
            forward, ahead, behind = -forward, behind, ahead
        note += f"; the feet reach {ahead:.3f} m ahead of the ankles and {behind:.3f} m behind"
        if named and behind > TOE_RATIO * ahead:
            warnings.append(f"the feet reach further behind the ankles ({behind:.3f} m) than ahead ({ahead:.3f} m) "
                            "with left from the names: are the sides' names right?")
        if not named and ahead < TOE_RATIO * behind:
            warnings.append(f"the feet reach almost as far behind the ankles ({behind:.3f} m) as ahead "
                            f"({ahead:.3f} m): forward may be backward; check body_rpy")
    left = np.cross(up, forward)
    rotation = np.column_stack([forward, left, up])
    axes = snapped(rotation)
    if axes is None:
        warnings.append("the legs are not along the root link's axes at q = 0: body_rpy is as measured; check it")
        axes = rotation
    return FoundAxes(axes, note, tuple(warnings))
