"""The body's pose coordinates, named, in the three orders the stages keep them.

- :class:`Pose`: the pattern's body columns ``(x, y, z, roll, pitch, yaw)`` [m, rad]
  (:attr:`~gaitfix.pattern.gait_pattern.GaitPattern.body_position` then ``body_rpy``).
- :class:`KneeUnknown`: the knee stage's unknowns ``u = (x, y, pitch, roll, z)``, the order of its
  five equations (sagittal and lateral Eq. 15, sagittal and lateral Eq. 16, vertical), so that
  each equation's own unknown sits on the Jacobian's diagonal (:mod:`gaitfix.compensation.knee.stage`).
- :class:`HeldDirection`: the body motions the CoM height hold's rates are taken by, ``(x, y, roll,
  pitch)``: the two the horizontal models shift and the two they incline
  (:mod:`gaitfix.kinematics.height_hold`).

One order is taken from another by name, never by literal indices: ``u = pose[:, picks(Pose,
KneeUnknown)]`` (:data:`KNEE_FROM_POSE`), ``rates[:, picks(KneeUnknown, HeldDirection)]``
(:data:`HELD_FROM_KNEE`).
"""

from __future__ import annotations

from enum import IntEnum


class Pose(IntEnum):
    """The pattern's body pose coordinates ``body_<name>``, in its order [m, rad]."""

    X = 0
    Y = 1
    Z = 2
    ROLL = 3
    PITCH = 4
    YAW = 5


class KneeUnknown(IntEnum):
    """The knee stage's unknowns ``u`` (yaw stays the pattern's) [m, rad]."""

    X = 0
    Y = 1
    PITCH = 2
    ROLL = 3
    Z = 4


class HeldDirection(IntEnum):
    """The body coordinates the CoM height hold's rates are derivatives by [m, rad]."""

    X = 0
    Y = 1
    ROLL = 2
    PITCH = 3


def columns(order: type[IntEnum]) -> tuple[str, ...]:
    """The pattern columns ``body_<name>`` of an order's coordinates, in its order."""
    return tuple(f"body_{member.name.lower()}" for member in order)


def picks(source: type[IntEnum], target: type[IntEnum]) -> list[int]:
    """The indices into ``source``'s order of ``target``'s coordinates, in ``target``'s order: ``a[..., picks(S,
    T)]`` is ``a`` (coordinates of ``S`` along its last axis) in the order of ``T``."""
    return [int(source[member.name]) for member in target]


KNEE_FROM_POSE = picks(Pose, KneeUnknown)
"""The knee unknowns from a pose ``(x, y, z, roll, pitch, yaw)``: ``pose[..., KNEE_FROM_POSE]`` is ``u``."""
HELD_FROM_KNEE = picks(KneeUnknown, HeldDirection)
"""The height hold's directions from the knee unknowns: ``u[..., HELD_FROM_KNEE]`` is ``(x, y, roll, pitch)``."""
