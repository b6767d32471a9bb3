"""Joint torques the detailed model needs to follow a pattern, fed forward to the servos.

Per sample, with the velocities and accelerations of
:mod:`gaitfix.dynamics.centroidal` (central differences of ``q`` with
``pin.difference``, the pattern padded at rest), ``pin.rnea`` gives the
generalised forces of the whole motion; its free-flyer rows are the
ground-reaction wrench ``(F, M)`` the motion needs. That wrench is shared by
the feet in contact (by the flags): all of it on the one foot in single
support; in double support the least-norm split

    min Σ_k |f_k|² + |m_k|² / ρ²   s.t.  Σ f_k = F,  Σ (m_k + s_k × f_k) = M

with ``m_k`` the moment about sole frame ``s_k`` and ``ρ`` =
:data:`MOMENT_SCALE`, which shifts vertical force between the feet rather
than pushing each foot's centre of pressure off its sole. Each foot's wrench
is mapped to the joints through its sole-frame Jacobian:

    τ = rnea(q, v, a) − Σ_feet J_footᵀ (f_k, m_k)        [N·m]

whose free-flyer rows vanish. No foot in contact (flight): ``τ = rnea``
without its free-flyer rows. The servos then apply
``kp (q* − q) + kv (q̇* − q̇) + τ`` (``ctrl`` offset by ``τ / kp``).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from gaitfix.dynamics.centroidal import pad_at_rest
from gaitfix.model.config import SIDES

MOMENT_SCALE = 0.02
"""[m] ρ: a moment of ρ·f about a sole costs as much as a force f in the double-support split."""


def feedforward_torques(robot, pattern, q: np.ndarray) -> np.ndarray:
    """Generalised forces minus the ground reaction, shape (N, nv): free-flyer rows 0, then joint torques [N·m]."""
    model = robot.model
    data = model.createData()
    dt = pattern.dt
    padded = pad_at_rest(q, 1)
    contact = {side: pattern.foot(side).contact for side in SIDES}
    tau = np.zeros((len(q), model.nv))
    for k in range(len(q)):
        before = pin.difference(model, padded[k], padded[k + 1])
        after = pin.difference(model, padded[k + 1], padded[k + 2])
        v, a = (before + after) / (2.0 * dt), (after - before) / dt**2
        full = pin.rnea(model, data, padded[k + 1], v, a).copy()
        sides = [side for side in SIDES if contact[side][k]]
        if sides:
            pin.computeJointJacobians(model, data, padded[k + 1])
            pin.updateFramePlacements(model, data)
            wrench = data.oMi[1].act(pin.Force(full[:6]))  # needed ground reaction, world axes, about the origin
            soles = [data.oMf[robot.legs[side].sole_frame].translation for side in sides]
            for side, foot_wrench in zip(sides, split_wrench(wrench.linear, wrench.angular, soles)):
                jacobian = pin.getFrameJacobian(model, data, robot.legs[side].sole_frame, pin.LOCAL_WORLD_ALIGNED)
                full -= jacobian.T @ foot_wrench
        full[:6] = 0.0
        tau[k] = full
    return tau


def split_wrench(force: np.ndarray, moment: np.ndarray, soles: list[np.ndarray]) -> list[np.ndarray]:
    """Per sole, ``(f [N], m about the sole origin [N·m])`` (6,) in world axes, the least-norm split.

    They sum to ``force`` and, about the world origin, to ``moment``.
    """
    if len(soles) == 1:
        return [np.concatenate([force, moment - np.cross(soles[0], force)])]
    rows = np.zeros((6, 6 * len(soles)))
    for i, sole in enumerate(soles):
        rows[:3, 6 * i:6 * i + 3] = np.eye(3)
        rows[3:, 6 * i:6 * i + 3] = pin.skew(sole)
        rows[3:, 6 * i + 3:6 * i + 6] = np.eye(3)
    weight = np.tile(np.r_[np.ones(3), np.full(3, MOMENT_SCALE**2)], len(soles))  # inverse cost
    solution = weight * (rows.T @ np.linalg.solve((rows * weight) @ rows.T, np.concatenate([force, moment])))
    return [solution[6 * i:6 * i + 6] for i in range(len(soles))]
