"""An optional, simple stabilizer: foot damping control on the ankles (Kajita et al., IROS 2010).

Desired moments: the ground reaction through the desired ZMP ``p`` with the
measured total vertical force ``F_z``, shared by the feet in contact (by the
flags) as the torque feedforward shares it
(:func:`~gaitfix.dynamics.joint_torques.split_wrench`), gives each foot a desired
moment ``m_k`` about its pattern sole frame ``s_k``. For each foot whose
measured vertical force exceeds ``MIN_FOOT_FORCE``, the moment error

    e_k = Σ_i (x_i − s_k) × f_i − m_k        [N·m]   (x_i, f_i: its contacts)

makes the ankle yield:

    Δθ̇_j = (e_k · a_j) / D − Δθ_j / T      for its two ankle joints j (world axis a_j)

and ``Δθ_j`` is added to their servo targets. Yielding to the moment error
accelerates the leg so that the centre of pressure moves back toward the
desired one (ZMP = CoM − (z/g)·c̈); ``T`` returns the ankles to the pattern.
Feet not in contact only return. Measured and applied every physics step.

Foot force difference control (Kajita 2010, Sec. IV-C), in double support:
with position servos both feet are pressed onto the ground and how the
vertical force is shared between them is statically indeterminate — it is
decided by hundredths of a millimetre of leg deflection, not by the desired
ZMP, so the load does not move to the next foot when the pattern says
(docs/performance.md, "Replay settings"). The desired split ``f_k^d = φ_k F_z`` (``φ_k`` the vertical share
of the same least-norm split) is enforced by lengthening one leg and
shortening the other:

    Δż = ((f_L^d − f_R^d) − (f_L − f_R)) / D_z − Δz / T_z      [m/s]

the left sole target moving down by ``Δz/2`` and the right one up by ``Δz/2``
along the leg's joint-space direction ``J_leg⁻¹ e_z`` at the pattern's
configuration (base fixed). Outside double support ``Δz`` only returns.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin

from gaitfix.dynamics.joint_torques import split_wrench
from gaitfix.model.config import SIDES

MIN_FOOT_FORCE = 20.0
"""[N] A foot takes part when its measured vertical force exceeds this."""
FORCE_DIFFERENCE_RETURN_S = 0.1
"""[s] T_z: its return time constant."""


def desired_split(pattern) -> tuple[np.ndarray, np.ndarray]:
    """Per sample and side, the share of a unit vertical force through the desired ZMP.

    Returns:
        ``(moments, shares)``: the moment about the pattern's sole frame per newton of F_z [m],
        shape (N, 2, 2), and the vertical force share φ, shape (N, 2) (0 for feet not in contact).
    """
    contact = np.stack([pattern.foot(side).contact for side in SIDES], axis=1)
    soles = np.stack([pattern.foot(side).position for side in SIDES], axis=1)
    unit = np.array([0.0, 0.0, 1.0])
    moments, shares = np.zeros((len(pattern), len(SIDES), 2)), np.zeros((len(pattern), len(SIDES)))
    for k in range(len(pattern)):
        feet = np.flatnonzero(contact[k])
        if len(feet):
            parts = split_wrench(unit, np.cross(pattern.zmp[k], unit), [soles[k, j] for j in feet])
            for j, part in zip(feet, parts):
                moments[k, j], shares[k, j] = part[3:5], part[2]
    return moments, shares


def leg_extension_directions(robot, q: np.ndarray) -> np.ndarray:
    """Per sample and side, the leg joint rates moving the sole up at 1 m/s, body fixed: ``J_leg⁻¹ e_z``.

    Args:
        q: The pattern's configurations (N, nq).

    Returns:
        Joint-space directions [rad/m], shape (N, 2, 6), in each leg's joint order.
    """
    model = robot.model
    data = model.createData()
    out = np.zeros((len(q), len(SIDES), 6))
    unit = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    for k, qk in enumerate(q):
        pin.computeJointJacobians(model, data, qk)
        pin.updateFramePlacements(model, data)
        for j, side in enumerate(SIDES):
            leg = robot.legs[side]
            jacobian = pin.getFrameJacobian(model, data, leg.sole_frame, pin.LOCAL_WORLD_ALIGNED)
            out[k, j] = np.linalg.solve(jacobian[:, leg.idx_v], unit)
    return out


class FootDamping:
    """Foot damping control for one replay (see the module docstring)."""

    def __init__(self, robot, pattern, scene, timestep: float, damping: float, return_time: float,
                 q: np.ndarray, force_damping: float, force_return_time: float = FORCE_DIFFERENCE_RETURN_S):
        """Args: damping D [N·m·s/rad], return_time T [s] (``ReplaySettings.stabilizer_*``), the pattern's
        configurations ``q`` (N, nq), the force difference control's D_z [N·s/m] and T_z [s]."""
        model = scene.model
        self.h, self.damping, self.return_time = timestep, damping, return_time
        self.force_damping, self.force_return_time = force_damping, force_return_time
        self.contact = np.stack([pattern.foot(side).contact for side in SIDES], axis=1)  # (N, 2)
        self.soles = np.stack([pattern.foot(side).position[:, :2] for side in SIDES], axis=1)  # (N, 2, 2)
        self.desired, self.shares = desired_split(pattern)  # (N, 2, 2) per newton, (N, 2)
        self.directions = leg_extension_directions(robot, q)  # (N, 2, 6)
        self.leg_actuators = [
            np.array([int(np.flatnonzero(model.actuator_trnid[:, 0] == mujoco.mj_name2id(
                model, mujoco.mjtObj.mjOBJ_JOINT, name))[0]) for name in robot.legs[side].joint_names])
            for side in SIDES]
        self.extension = 0.0  # Δz [m]: left sole target down by Δz/2, right one up by Δz/2
        self.foot_of_geom = np.zeros(model.ngeom, dtype=int)
        for j, side in enumerate(SIDES):
            self.foot_of_geom[scene.sole_geoms[side]] = j
        joints = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
                  for side in SIDES for name in robot.legs[side].joint_names[-2:]]  # the ankles: last two leg joints
        self.joints = np.array(joints)
        self.actuators = np.array([int(np.flatnonzero(model.actuator_trnid[:, 0] == j)[0]) for j in joints])
        self.offset = np.zeros((len(SIDES), 2))
        self._rows = [(c.tolist(), s.tolist(), d.tolist()) for c, s, d in zip(self.contact, self.soles, self.desired)]

    def apply(self, k: int, data: mujoco.MjData, ctrl: np.ndarray) -> None:
        """Update the ankle offsets from ``data``'s contacts (sample ``k``) and add them to ``ctrl`` (nu,).

        Plain Python floats: there are at most eight contacts.
        """
        n = data.ncon
        sums = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]  # per foot: Σ f_z, Σ f_z x, Σ f_z y
        if n:
            contact = data.contact
            start = int(contact.efc_address[0])
            for fz, foot, (x, y) in zip(data.efc_force[start:start + 3 * n:3].tolist(),
                                        self.foot_of_geom[contact.geom2[:n]].tolist(), contact.pos[:n, :2].tolist()):
                row = sums[foot]
                row[0] += fz
                row[1] += fz * x
                row[2] += fz * y
        total = sums[0][0] + sums[1][0]
        flags, soles, desired = self._rows[k]
        axes = None
        decay = -self.h / self.return_time
        gain = self.h / self.damping
        offset = self.offset.tolist()
        for j in range(2):
            rate = [offset[j][0] * decay, offset[j][1] * decay]
            force, mx, my = sums[j]
            if force > MIN_FOOT_FORCE and flags[j]:
                if axes is None:
                    axes = data.xaxis[self.joints].tolist()
                ex = (my - force * soles[j][1]) - desired[j][0] * total
                ey = -(mx - force * soles[j][0]) - desired[j][1] * total
                for i, a in enumerate(axes[2 * j:2 * j + 2]):
                    rate[i] += (a[0] * ex + a[1] * ey) * gain
            offset[j][0] += rate[0]
            offset[j][1] += rate[1]
        self.offset[:] = offset
        ctrl[self.actuators] += self.offset.ravel()
        rate = -self.extension / self.force_return_time
        if flags[0] and flags[1] and sums[0][0] > MIN_FOOT_FORCE and sums[1][0] > MIN_FOOT_FORCE:
            shares = self.shares[k]
            error = (shares[0] - shares[1]) * total - (sums[0][0] - sums[1][0])
            rate += error / self.force_damping
        self.extension += rate * self.h
        for j, sign in ((0, 0.5), (1, -0.5)):  # the sole moves up by −Δz/2 (left), +Δz/2 (right)
            ctrl[self.leg_actuators[j]] -= sign * self.extension * self.directions[k, j]
