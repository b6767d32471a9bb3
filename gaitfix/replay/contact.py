"""Ground reaction from MuJoCo's sole–ground contacts: total force, centre of pressure.

For every contact ``i`` the force in its contact frame (normal first, then
the two tangents) is what ``mj_contactForce`` returns; with elliptic cones
(what the scene uses) that is simply the contact's rows of ``efc_force``.
The frame's rows are its axes in the world, so the world force is
``frameᵀ f``. It acts on ``geom2``: the ground plane is always ``geom1``
(MuJoCo orders a pair by geom type, planes first) and the soles collide with
nothing else (on a terrain's boxes too: world geoms come first). With the ground at z = 0 the centre of
pressure is

    p = Σ f_z,i (x_i, y_i) / Σ f_z,i      [m]

over the contact positions ``(x_i, y_i)`` (mid-penetration, a fraction of a
millimetre below the ground). On a terrain (:mod:`~gaitfix.replay.terrain`) it is the point of the
horizontal plane at the desired ZMP's height ``z_p`` about which the horizontal moment vanishes:

    p = (Σ f_z,i (x_i, y_i) − Σ (z_i − z_p) (f_x,i, f_y,i)) / Σ f_z,i.

:class:`ContactLog` copies each physics step's raw contact rows into
preallocated buffers (a few microseconds per step) and evaluates all steps
at once afterwards; :func:`contact_forces_reference` is the plain
``mj_contactForce`` loop it is tested against.
"""

from __future__ import annotations

import mujoco
import numpy as np

from gaitfix.errors import GaitfixError
from gaitfix.model.config import SIDES

MAX_CONTACTS_PER_SOLE = 4
"""MuJoCo's box–plane collision returns at most four contacts."""
MAX_CONTACTS_PER_BOX = 8
"""MuJoCo's box–box collision returns at most eight contacts."""
BOXES_PER_SOLE = 2
"""Terrain boxes a sole touches at once at most (a tread and a stair's nose)."""


class ContactLog:
    """Raw sole contacts of every physics step, evaluated in bulk.

    Args:
        scene: The :class:`~gaitfix.replay.scene.Scene`.
        steps: Number of physics steps to hold.
    """

    def __init__(self, scene, steps: int):
        per_sole = MAX_CONTACTS_PER_SOLE
        if scene.terrain is not None and scene.terrain.boxes:
            per_sole += MAX_CONTACTS_PER_BOX * min(BOXES_PER_SOLE, len(scene.terrain.boxes))
        width = per_sole * len(scene.sole_geoms)
        self.count = np.zeros(steps, dtype=int)
        self.local = np.zeros((steps, width, 3))
        self.frame = np.zeros((steps, width, 9))
        self.position = np.zeros((steps, width, 3))
        self.geom = np.full((steps, width), -1, dtype=int)
        self.foot_of_geom = np.full(scene.model.ngeom, -1, dtype=int)
        for j, side in enumerate(SIDES):
            self.foot_of_geom[scene.sole_geoms[side]] = j
        self.width = width

    def record(self, i: int, data: mujoco.MjData) -> None:
        """Copy the contacts of ``data`` (after ``mj_step`` or ``mj_forward``) as step ``i``."""
        n = data.ncon
        if n == 0:
            return
        if n > self.width:
            raise GaitfixError(f"{n} contacts in one step, at most {self.width} expected (soles on the ground only)")
        contact = data.contact
        start = contact.efc_address[0]
        self.count[i] = n
        self.local[i, :n] = data.efc_force[start:start + 3 * n].reshape(n, 3)
        self.frame[i, :n] = contact.frame[:n]
        self.position[i, :n] = contact.pos[:n]
        self.geom[i, :n] = contact.geom2[:n]

    def evaluate(self, steps: int | None = None,
                 zmp_height: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per step: force on the robot [N] (S, 3), ``Σ f_z,i (x_i, y_i)`` [N·m] (S, 2) (with ``zmp_height``
        ``z_p`` [m] (S,), less ``Σ (z_i − z_p) (f_x,i, f_y,i)``: module docstring), f_z per side [N] (S, 2)."""
        s = len(self.count) if steps is None else steps
        frame = self.frame[:s].reshape(s, self.width, 3, 3)
        world = np.einsum("skij,ski->skj", frame, self.local[:s])  # unused slots are zero
        fz = world[..., 2]
        moment = np.einsum("sk,skj->sj", fz, self.position[:s, :, :2])
        if zmp_height is not None:
            lever = np.where(self.geom[:s] >= 0, self.position[:s, :, 2] - zmp_height[:s, None], 0.0)
            moment -= np.einsum("sk,skj->sj", lever, world[..., :2])
        foot = self.foot_of_geom[np.maximum(self.geom[:s], 0)]
        foot_fz = np.stack([np.where(foot == j, fz, 0.0).sum(axis=1) for j in range(len(SIDES))], axis=1)
        return world.sum(axis=1), moment, foot_fz


def contact_forces_reference(scene, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
    """World force on the robot [N] (ncon, 3) and position [m] (ncon, 3) of each contact, by ``mj_contactForce``."""
    out = np.zeros(6)
    forces, positions = [], []
    soles = set(scene.sole_geoms.values())
    for i in range(data.ncon):
        contact = data.contact[i]
        mujoco.mj_contactForce(scene.model, data, i, out)
        world = contact.frame.reshape(3, 3).T @ out[:3]
        forces.append(world if contact.geom2 in soles else -world)
        positions.append(np.array(contact.pos))
    return np.reshape(forces, (-1, 3)), np.reshape(positions, (-1, 3))
