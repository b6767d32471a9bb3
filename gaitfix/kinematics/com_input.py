"""CoM input: patterns that give the centre of mass in place of the root link's position.

Cart-table planners plan the CoM, not the URDF root link. A pattern file may
hold ``com_x, com_y, com_z`` [m] (world frame) instead of ``body_x, body_y,
body_z``; read with a robot (``read_pattern(path, robot)``, and so by
``gaitfix compensate``, ``report`` and ``replay``) they become the root
position by the root-minus-CoM offset ``d`` of the detailed model standing
still on the standard feet (:func:`body_to_com_at_rest`), turned with the
body's yaw ψ:

    body_k = com_k + Rz(ψ_k) d          (biped130: d = (−23.3, 0, −63.1) mm)

**Yaw only**, not the full body rotation ``R(roll, pitch, yaw)``: ``d`` is the
offset of the whole robot, legs included. A heading change turns all of it
(body, legs and feet turn together), but a body roll or pitch turns only
what is above the hips — the legs follow the feet, which stay where the
pattern puts them — so rotating ``d`` with it would move the root as if the
robot tilted rigidly about its CoM (biped130: |d_z| · 0.1 rad ≈ 6 mm for a
0.1 rad pitch). It is also how the generators place the body from their
cart (:mod:`gaitfix.generate.walk`), so a generated walk's cart trajectory
gives its body columns back.

**Approximation**: the real robot's CoM moves relative to the root when the
legs move (a swinging leg, bending knees), so ``com_*`` is the detailed
model's CoM only at the standard posture, standing still. Elsewhere the
difference is part of the dynamics error that ``report`` measures and that
the compensation removes, working on the converted body trajectory; its
output holds ``body_*`` (the root), like every pattern gaitfix writes.

``d`` is not the standard posture's own offset (``standard.body_position −
standard.com``): that posture has its CoM 20.8 mm ahead of the feet's
midpoint (biped130), so a CoM pattern standing over its feet would lean
and leave a constant error at rest.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pinocchio as pin

from gaitfix.errors import PatternError
from gaitfix.io import read_columns
from gaitfix.io.csvfile import to_pattern
from gaitfix.kinematics.ik import LegIK
from gaitfix.kinematics.standard_posture import standard_posture
from gaitfix.pattern.columns import BODY_POSITION_COLUMNS, COM_COLUMNS, gives_com
from gaitfix.pattern.gait_pattern import GaitPattern

AS_BODY = dict(zip(COM_COLUMNS, BODY_POSITION_COLUMNS))
"""``com_x`` → ``body_x`` and so on."""


def body_to_com_at_rest(robot, iterations: int = 8) -> np.ndarray:
    """Root-minus-CoM offset [m] (3,) with which the detailed model stands still on the cart.

    The cart-table's mass sits on the CoM; standing on the standard feet with
    the CoM above their midpoint, the detailed model's root is this far from
    its CoM. (The standard posture itself has its CoM ahead of the feet, so its
    offset would leave a constant error at rest.) Fixed-point iteration on the
    body position, legs by IK.
    """
    standard = standard_posture(robot)
    centre = 0.5 * (standard.feet["left"] + standard.feet["right"])
    body, q = standard.body_position.copy(), standard.q.copy()
    data = robot.model.createData()
    for _ in range(iterations):
        for side, leg in robot.legs.items():
            target = pin.SE3(np.eye(3), standard.feet[side] - body)
            q[leg.idx_q] = LegIK(robot, side).solve(target, q[leg.idx_q]).angles
        q[:3] = body
        com = pin.centerOfMass(robot.model, data, q)
        body[:2] -= com[:2] - centre[:2]
    return body - np.array([centre[0], centre[1], com[2]])


def com_to_root(robot, columns: Mapping[str, np.ndarray], source: str = "<pattern>") -> GaitPattern:
    """The pattern of file columns that give the CoM, with the root position in their place.

    ``body_x, body_y, body_z`` take the places of ``com_x, com_y, com_z`` in
    the column order; every other column is kept as it is (module docstring).

    Args:
        robot: The :class:`~gaitfix.model.robot.Robot` whose offset converts.
        columns: Column name to values (N,), as read from a file, with ``com_x, com_y, com_z``
            [m] and without ``body_x, body_y, body_z``.
        source: File name for error messages.

    Raises:
        PatternError: any contract violation, naming the ``com_*`` column where it is one of them.
    """
    renamed = {AS_BODY.get(name, name): values for name, values in columns.items()}
    try:  # validated with the CoM standing in for the root, so errors name the file's own columns
        com = GaitPattern.from_columns(renamed, source)
    except PatternError as error:
        column = dict(zip(BODY_POSITION_COLUMNS, COM_COLUMNS)).get(error.column, error.column)
        raise PatternError(error.message, source, error.row, column, error.t) from None
    yaw = com.body_rpy[:, 2]
    offset = body_to_com_at_rest(robot)
    cos, sin = np.cos(yaw), np.sin(yaw)
    root = com.body_position + np.stack(
        [cos * offset[0] - sin * offset[1], sin * offset[0] + cos * offset[1], np.full(len(yaw), offset[2])], axis=1)
    return com.with_columns(**dict(zip(BODY_POSITION_COLUMNS, root.T)))


def load_pattern(path, robot) -> GaitPattern:
    """Read a pattern file for ``robot``: a file giving the CoM is converted to the root position
    (:func:`com_to_root`), any other is read as :func:`gaitfix.io.read_pattern` reads it.

    Args:
        path: A ``.csv`` or ``.mcap`` file.
        robot: The :class:`~gaitfix.model.robot.Robot` the pattern is for.

    Raises:
        InputError: An unknown extension or an unreadable file.
        PatternError: A file that breaks the contract (names file, row, column).
    """
    source = str(path)
    columns = read_columns(path)
    if gives_com(columns, source):
        return com_to_root(robot, columns, source)
    return to_pattern(columns, source)
