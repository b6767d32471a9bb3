"""Turn compensation-model motion into a modified gait pattern (Takenaka 2009, Fig. 8).

The modified body is the input's plus, per plane in the heading frame, the
pendulum displacement and the flywheel's CoM-neutral inclination:

    x_body += x_p + C θ_w,      θ_body += θ_w   (sagittal: pitch; lateral: −roll)

The inclination is about the heading frame's axes:
``R_body' = Rz(ψ) Ry(θ_s) Rx(−θ_l) Rz(−ψ) R_body``. The desired ZMP becomes
the modified one, ``p' = p − M_mdfd / F_z`` per plane, with ``F_z`` the
modified pattern's own detailed-model vertical force; the input's is kept in
``zmp0_x, zmp0_y``. ``p'`` lies on the horizontal plane through ``p``: its height is the input's
``p_z``, written as ``zmp_z`` when the input has none and is not on a floor at z = 0 (stairs,
slopes: the surface under ``p'`` is not always at ``p_z``; :func:`~gaitfix.pattern.surfaces.zmp_height`). The body height is moved so that the detailed model's CoM height stays the
one asked for (:func:`hold_com_height`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gaitfix.compensation.planes import heading_to_world, planes_to_moments
from gaitfix.dynamics.centroidal import Dynamics, center_of_mass, evaluate
from gaitfix.geometry.columns import dot, times_columns, transposed_times
from gaitfix.geometry.lie import matrix_rpy_columns, rpy_matrix_columns
from gaitfix.kinematics.body_coordinates import Pose, columns
from gaitfix.kinematics.height_hold import DIRECTIONS, hold_height
from gaitfix.kinematics.leg_start import knee_bent_as_standard, start_angles
from gaitfix.kinematics.trajectory import configurations, joint_templates, joint_trajectory
from gaitfix.kinematics.tree import UnsupportedModel
from gaitfix.pattern.gait_pattern import GaitPattern
from gaitfix.timing import timed


@dataclass(frozen=True)
class Modification:
    """Compensation motion over a pattern; plane arrays (N, 2), columns sagittal, lateral.

    Attributes:
        pendulum: Total pendulum displacement [m].
        flywheel: Total flywheel inclination [rad].
        moment: Declared moment M_mdfd about the input's desired ZMP [N·m].
        force: Declared horizontal force F_mdfd [N].
    """

    pendulum: np.ndarray
    flywheel: np.ndarray
    moment: np.ndarray
    force: np.ndarray

    def rows(self, start: int, stop: int | None = None) -> Modification:
        """Rows ``start`` … ``stop − 1`` (copies)."""
        return Modification(*(a[start:stop].copy() for a in self._arrays()))

    def then(self, following: Modification) -> Modification:
        """These rows followed by ``following``'s."""
        return Modification(*(np.concatenate([a, b]) for a, b in zip(self._arrays(), following._arrays())))

    def _arrays(self) -> tuple[np.ndarray, ...]:
        return self.pendulum, self.flywheel, self.moment, self.force


def modified_body(pattern: GaitPattern, modification: Modification, models) -> dict[str, np.ndarray]:
    """Body columns of the modified pattern (``body_x`` … ``body_yaw``)."""
    yaw = pattern.body_rpy[:, 2]
    shift = modification.pendulum + modification.flywheel * np.array([models.sagittal.C, models.lateral.C])
    position = pattern.body_position.copy()
    position[:, :2] += heading_to_world(shift, yaw)
    zero = np.zeros(len(yaw))
    heading = rpy_matrix_columns(np.stack([zero, zero, yaw]))  # samples last (3, 3, N), products term by term
    incline = rpy_matrix_columns(np.stack([-modification.flywheel[:, 1], modification.flywheel[:, 0], zero]))
    turned = transposed_times(heading, rpy_matrix_columns(np.ascontiguousarray(pattern.body_rpy.T)))
    roll, pitch, turned_yaw = matrix_rpy_columns(times_columns(heading, times_columns(incline, turned)))
    unwrapped = yaw + np.angle(np.exp(1j * (turned_yaw - yaw)))  # keep the input's yaw unwrapped
    return dict(zip(columns(Pose), (*position.T, roll, pitch, unwrapped)))


def declared_zmp(pattern: GaitPattern, fz: np.ndarray) -> dict[str, np.ndarray]:
    """``zmp_x, zmp_y`` of a compensated pattern from its ``zmp0_*`` and ``mdfd_m*`` columns and F_z (N,) [N].

    ``p' = p − M_mdfd / F_z`` per plane, i.e. in the world ``(x, y) += (−M_y, M_x) / F_z``.
    """
    safe = np.where(fz > 0, fz, np.inf)
    return {
        "zmp_x": pattern.columns["zmp0_x"] - pattern.columns["mdfd_my"] / safe,
        "zmp_y": pattern.columns["zmp0_y"] + pattern.columns["mdfd_mx"] / safe,
    }


@dataclass(frozen=True)
class HeightHold:
    """Where :func:`hold_com_height` left each sample, for the next stage's to start from.

    Attributes:
        lift: Body height moved [m] (N,): the held ``body_z`` minus the one asked for.
        body: The body's ``x, y`` [m], ``roll, pitch`` [rad] it was held at (4, N)
            (:data:`~gaitfix.kinematics.height_hold.DIRECTIONS`).
        legs: Side to the held legs' angles [rad] (N, 6).
        rates: The held solution's derivatives by ``body`` (13, 4, N)
            (:attr:`~gaitfix.kinematics.height_hold.HeldPose.rates`; zero for a sample held by the fallback).
    """

    lift: np.ndarray
    body: np.ndarray
    legs: dict
    rates: np.ndarray


HOLD_TOLERANCE = 1e-8
"""[m, rad] The height hold's Newton iteration stops when the soles' pose errors and the CoM height error
are within this; the one more step it then takes squares the error, to rounding (the choice:
docs/performance.md, "Kinematics")."""


@timed("hold")
def hold_com_height(robot, pattern: GaitPattern, target: np.ndarray, tolerance: float = HOLD_TOLERANCE,
                    iterations: int = 8, guess: np.ndarray | None = None, start: HeightHold | None = None,
                    rates: bool = True) -> tuple[GaitPattern, np.ndarray, HeightHold]:
    """``pattern`` with ``body_z`` moved so that the detailed model's CoM height is ``target`` (N,) [m].

    The pendulum and flywheel are horizontal models: shifting and inclining the body with the
    feet fixed also moves the CoM a little vertically, which would add a vertical force (in a
    flight phase, one that must be zero). Per sample the body height and both legs are solved
    together (:func:`~gaitfix.kinematics.height_hold.hold_height`: Newton's method, the soles on their
    targets and the CoM height within ``tolerance`` [m, rad], then one more step, which squares it),
    each sample on its own (its result does not depend on the other samples). It starts at the
    pattern's ``body_z`` with the legs at ``guess`` (N, nq) if given, or from ``start``, a
    previous stage's hold: its solution moved by its derivatives by the body's change, ``s + (∂s/∂u) δu``
    (a stage moving the body a little more then starts within O(δu²)). A sample that does not
    converge with the knees bent to the standard posture's side (or a model the batched
    kinematics does not handle) is held by :func:`_secant_hold` (at most ``iterations`` steps).
    Without ``rates`` (no stage follows) the hold's rates are not computed (zero).
    Returns the pattern, its joint trajectory (N, nq) and the :class:`HeightHold` reached.
    """
    n, asked, sides = len(pattern), pattern.columns["body_z"], tuple(robot.legs)
    rpy = pattern.body_rpy
    body = np.stack([pattern.columns[name] for name in DIRECTIONS])
    z, legs = _start(robot, pattern, body, guess, start)
    templates = joint_templates(robot, pattern)
    position = pattern.body_position
    position[:, 2] = z
    soles = {side: (pattern.foot(side).position, pattern.foot(side).rpy) for side in sides}
    try:
        held = hold_height(robot, position, rpy, soles, templates, target, legs, tolerance, rates)
    except UnsupportedModel:
        held = None
    good, derivatives = np.zeros(n, dtype=bool), np.zeros((1 + 6 * len(sides), len(DIRECTIONS), n))
    if held is not None:  # a sample not held (or with a knee bent the other way) goes to the secant
        good = held.converged(tolerance)
        for side in sides:
            good &= knee_bent_as_standard(robot, side, held.legs[side])
        z = np.where(good, held.z, z)
        legs = {side: np.where(good[:, None], held.legs[side], legs[side]) for side in sides}
        if rates:
            derivatives = np.where(good, held.rates, 0.0)
    out = pattern.replaced(body_z=z)
    q = configurations(robot, out, legs, templates)
    bad = np.flatnonzero(~good)
    if len(bad):
        z[bad], q[bad] = _secant_hold(robot, out.take(bad), target[bad], tolerance, iterations,
                                      None if guess is None and start is None else q[bad])
        for side, leg in robot.legs.items():
            legs[side][bad] = q[np.ix_(bad, leg.idx_q)]
        out = pattern.replaced(body_z=z)
    return out, q, HeightHold(z - asked, body, legs, derivatives)


def _start(robot, pattern: GaitPattern, body: np.ndarray, guess: np.ndarray | None, start: HeightHold | None
           ) -> tuple[np.ndarray, dict]:
    """Where :func:`hold_com_height` starts: body heights [m] (N,) and side to leg angles [rad] (N, 6).

    From ``start``: its solution moved by its rates for the body's change ``δu`` (body (4, N) is the
    new one); else the pattern's ``body_z`` and the legs of ``guess`` (N, nq), or of the pattern's
    ``q_<joint>`` columns and the standard posture.
    """
    asked = pattern.columns["body_z"]
    if start is None:
        return asked.copy(), {side: guess[:, leg.idx_q].copy() if guess is not None
                              else start_angles(robot, pattern, leg) for side, leg in robot.legs.items()}
    moved = body - start.body
    legs = {side: start.legs[side] + np.stack([dot(start.rates[1 + 6 * i + k], moved) for k in range(6)], axis=1)
            for i, side in enumerate(robot.legs)}
    return asked + start.lift + dot(start.rates[0], moved), legs


def _secant_hold(robot, pattern: GaitPattern, target: np.ndarray, tolerance: float, iterations: int,
                 guess: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """:func:`hold_com_height` by a secant iteration on the body height, legs by :func:`joint_trajectory`
    (which solves a difficult sample alone): from the pattern's ``body_z`` with slope 1, the legs from
    ``guess`` (N, nq) if given, then from the previous iterate; each sample stops on its own within
    ``tolerance`` [m]. Returns the body heights (N,) and configurations (N, nq)."""
    z = pattern.columns["body_z"].copy()
    slope = np.ones(len(z))
    q = joint_trajectory(robot, pattern, guess)
    height = center_of_mass(robot, q)[:, 2]
    for _ in range(iterations):
        error = height - target
        active = np.flatnonzero(np.abs(error) > tolerance)
        if active.size == 0:
            break
        step = -error[active] / slope[active]
        trial = pattern.take(active).replaced(body_z=z[active] + step)
        q_trial = joint_trajectory(robot, trial, q[active])  # warm start: the legs barely move
        new_height = center_of_mass(robot, q_trial)[:, 2]
        moved = np.abs(step) > 1e-12
        slope[active[moved]] = (new_height[moved] - height[active[moved]]) / step[moved]
        z[active] += step
        height[active], q[active] = new_height, q_trial
    return z, q


def apply_modification(robot, pattern: GaitPattern, modification: Modification, models,
                       com_height: np.ndarray | None = None, guess: np.ndarray | None = None,
                       hold: HeightHold | None = None, follow: bool = True
                       ) -> tuple[GaitPattern, Dynamics, HeightHold | None]:
    """The modified pattern, its detailed-model dynamics (about its own, modified, desired ZMP) and
    where its CoM height hold ended (None without ``com_height``).

    Args:
        robot: The robot.
        pattern: The input pattern (its desired ZMP is the one moments are about).
        modification: Total compensation motion and declared moment and force.
        models: The compensation models (for C).
        com_height: Detailed-model CoM height to keep [m] (N,), e.g. the input's; None: body_z unchanged.
        guess: Configurations (N, nq) to start the legs' IK from (e.g. those of ``pattern``).
        hold: The previous stage's :class:`HeightHold` to start the height hold from.
        follow: Whether a stage follows that starts from this one's hold (False: its rates are not computed).
    """
    yaw = pattern.body_rpy[:, 2]
    body = pattern.replaced(**modified_body(pattern, modification, models))  # computed columns: no checks
    q = None
    if com_height is not None:
        body, q, hold = hold_com_height(robot, body, com_height, guess=guess, start=hold, rates=follow)
    dynamics = evaluate(robot, body, q)
    moment = planes_to_moments(modification.moment, yaw)
    force = heading_to_world(modification.force, yaw)
    pendulum = heading_to_world(modification.pendulum, yaw)
    columns = {
        "zmp0_x": pattern.columns["zmp_x"],
        "zmp0_y": pattern.columns["zmp_y"],
        "mdfd_mx": moment[:, 0],
        "mdfd_my": moment[:, 1],
        "mdfd_fx": force[:, 0],
        "mdfd_fy": force[:, 1],
        "pend_x": pendulum[:, 0],
        "pend_y": pendulum[:, 1],
        "wheel_pitch": modification.flywheel[:, 0],
        "wheel_roll": -modification.flywheel[:, 1],
    }
    height = pattern.zmp[:, 2]
    if "zmp_z" not in pattern.columns and np.any(height != 0.0):  # p' on the horizontal plane through p
        columns["zmp_z"] = height
    declared = body.replaced(**columns)
    modified = declared.replaced(**declared_zmp(declared, dynamics.force[:, 2]))
    return modified, dynamics.about(modified.zmp), hold if com_height is not None else None
