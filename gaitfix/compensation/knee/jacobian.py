"""The knee equations' Jacobian by the body's pose, analytic (Takenaka 2009, Eq. 15/16; :mod:`gaitfix.compensation.knee.stage`).

:func:`equations_jacobian` differentiates :meth:`~gaitfix.compensation.knee.model.KneeModel.equations_many`
from its intermediates: the body moving rigidly, and the legs following with their soles held
(the inverse of their sole Jacobians), their groups' first moments and links' angles by the joints'
axes. ``tests/compensation/knee/test_jacobian.py`` checks it against central differences.
"""

from __future__ import annotations

import numpy as np

from gaitfix.geometry.columns import cross_columns, times_columns, transposed_times
from gaitfix.kinematics.body_coordinates import KneeUnknown as Unknown
from gaitfix.kinematics.both_legs import LegPoses, legs_solve


def equations_jacobian(model, rotation, at, local, rpy, first, total, poses, moments, legs, errors: dict | None = None
                       ) -> tuple[np.ndarray, dict, dict | None, np.ndarray | None]:
    """The Jacobian of :meth:`~gaitfix.compensation.knee.model.KneeModel.equations_many` of ``model``, analytic (the arguments are its intermediates, samples last),
    and with the legs' sole pose ``errors`` (side to (6, n)) their IK steps and the residual's change by
    them (:meth:`~gaitfix.compensation.knee.model.Evaluation.derivative`): the errors ride along as one more right-hand side of the legs'
    solve, ``J_s⁻¹ [T_s | e_s]``, and the change is ``Σ_s L_s J_s⁻¹ e_s``.

    A body motion (``δp``, ``δω`` in the root frame; per unknown: the rows of ``R`` for x, y, z,
    ``Rxᵀ e_y`` for pitch, ``e_x`` for roll) with the soles held moves each leg's sole target in the
    root frame by the twist ``−(δp + δω × p_s, δω)``, so its joints by ``δq = J⁻¹ T``, ``J`` the sole's
    LOCAL Jacobian and ``T`` that twist in the sole frame. A group's first moment (root frame) changes by

        m δp + δω × Fᵇ + Σ_k δq_k a_k × (F_k^in − M_k^in o_k)

    where joint k (axis ``a_k`` through ``o_k``) turns the part of the group it carries (first moment
    ``F^in``, mass ``M^in``; a prismatic joint shifts it by ``M^in a_k``); a link's rotation by
    ``δω + Σ_{k ≤ link} a_k δq_k``, whose plane angles (pitch, −roll) change at the rates of its
    roll-pitch-yaw ``(r, p, y)`` under a rotation ``w`` (heading frame): ``ṗ = −s_y w_x + c_y w_y``,
    ``ṙ = (c_y w_x + s_y w_y) / c_p``. So each leg adds ``L δq``, ``L`` (5, 6) the five equations'
    rates by its joints' angles.
    """
    n, mass, ratio = at.shape[1], model.mass, model.robot.mass / model.kinematics.total_mass
    spin = np.zeros((3, 2, n))  # δω of the unknowns pitch, roll (root frame)
    spin[1, 0], spin[2, 0], spin[0, 1] = np.cos(at[Unknown.ROLL]), -np.sin(at[Unknown.ROLL]), 1.0
    jacobian = np.zeros((5, 5, n))
    # the body moving rigidly: δp moves a first moment by m δp (world: H e_u in the heading frame)
    shifted = (Unknown.X, Unknown.Y, Unknown.Z)  # the unknowns that shift the body
    turned = slice(Unknown.PITCH, Unknown.ROLL + 1)  # and those that turn it
    heading = times_columns(local, rotation.transpose(1, 0, 2))  # H = (H R) Rᵀ
    jacobian[0:2, shifted] = mass.sum() * heading[:2]
    jacobian[2:4, shifted] = (model.height @ mass) * heading[:2]
    jacobian[4, Unknown.Z] = ratio * model.kinematics.total_mass
    jacobian[0:2, turned] = times_columns(local, cross_columns(spin, first.sum(axis=1)[:, None]))[:2]
    first_by_height = (model.height[:, None] * first).sum(axis=1)
    jacobian[2:4, turned] = times_columns(local, cross_columns(spin, first_by_height[:, None]))[:2]
    jacobian[4, turned] = ratio * (rotation[2, :, None] * cross_columns(spin, total[:, None])).sum(axis=0)
    # the links' plane-angle rates as row vectors (heading frame), weighted by their inertias
    sy, cy = np.sin(rpy[2]), np.cos(rpy[2])
    rows = np.stack([model.inertia[:4, 0, None] * (-sy * local[0, :, None] + cy * local[1, :, None]),
                     -model.inertia[:4, 1, None] * (cy * local[0, :, None] + sy * local[1, :, None]) / np.cos(rpy[1])],
                    axis=1)  # (3, 2, 4, n): component (root frame), plane, link
    jacobian[2:4, turned] += (rows.sum(axis=2)[:, :, None] * spin[:, None]).sum(axis=0)
    jacobian[2, Unknown.PITCH] += model.inertia[4, 0]  # the upper body turns with the body
    jacobian[3, Unknown.ROLL] -= model.inertia[4, 1]
    twists = {}
    for side, pose in poses.items():
        twist = twists[side] = np.zeros((6, 5, n))  # the sole target's motion in the sole frame, per unknown
        twist[:3, shifted] = -times_columns(rotation, pose.frame_rotation).transpose(1, 0, 2)  # −(R R_s)ᵀ e_u
        twist[:3, turned] = -transposed_times(pose.frame_rotation, cross_columns(spin, pose.frame_origin[:, None]))
        twist[3:, turned] = -transposed_times(pose.frame_rotation, spin)
        if errors is not None:
            twist = twists[side] = np.concatenate([twist, errors[side][:, None]], axis=1)
    solved = legs_solve(model.robot, legs if legs is not None else LegPoses(poses, None), twists)  # (6, 5|6, n)
    rates = {side: x[:, :5] for side, x in solved.items()}
    steps = None if errors is None else {side: x[:, 5] for side, x in solved.items()}
    change = None if errors is None else np.zeros((5, n))
    for i, (side, leg) in enumerate(model.legs.items()):
        pose, carried, dq = poses[side], moments[side], rates[side]
        hip, knee, foot = (model.masses.rates(side, pose, carried, of) for of in (0, leg.knee, carried.shape[1] - 1))
        height_thigh, height_shin = model.height[2 * i], model.height[2 * i + 1]
        weighted = height_thigh * (hip - knee) + height_shin * (knee - foot)
        axes = pose.axes * model.masses.revolute[side][:, None]  # (3, 6, n)
        turns = np.zeros((2, axes.shape[1], n))  # the thigh turns with the joints before the knee, the shin also with it
        thigh, shin = rows[:, :, 2 * i], rows[:, :, 2 * i + 1]
        turns[:, :leg.knee] = ((thigh + shin)[:, :, None] * axes[:, None, :leg.knee]).sum(axis=0)
        turns[:, leg.knee] = (shin * axes[:, None, leg.knee]).sum(axis=0)
        functional = np.concatenate([times_columns(local, hip - foot)[:2],
                                     times_columns(local, weighted)[:2] + turns,
                                     ratio * (rotation[2, :, None] * hip).sum(axis=0)[None]])  # L (5, 6, n)
        jacobian += np.einsum("akn,kun->aun", functional, dq)
        if steps is not None:
            change += np.einsum("akn,kn->an", functional, steps[side])
    return jacobian.transpose(2, 0, 1), rates, steps, None if change is None else change.T
