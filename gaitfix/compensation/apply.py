"""Turn compensation-model motion into a modified gait pattern (Takenaka 2009, Fig. 8).

The modified body is the input's plus, per plane in the heading frame, the
pendulum displacement and the flywheel's CoM-neutral inclination:

    x_body += x_p + C θ_w,      θ_body += θ_w   (sagittal: pitch; lateral: −roll)

The inclination is about the heading frame's axes:
``R_body' = Rz(ψ) Ry(θ_s) Rx(−θ_l) Rz(−ψ) R_body``. The desired ZMP becomes
the modified one, ``p' = p − M_mdfd / F_z`` per plane, with ``F_z`` the
modified pattern's own detailed-model vertical force; the input's is kept in
``zmp0_x, zmp0_y``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gaitfix.compensation.planes import heading_to_world, planes_to_moments
from gaitfix.pattern import GaitPattern
from gaitfix.robot.dynamics import Dynamics, center_of_mass, evaluate
from gaitfix.robot.lie import matrix_rpy, rpy_matrix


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

    def rows(self, start: int, stop: int | None = None) -> "Modification":
        """Rows ``start`` … ``stop − 1`` (copies)."""
        return Modification(*(a[start:stop].copy() for a in self._arrays()))

    def then(self, following: "Modification") -> "Modification":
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
    heading = rpy_matrix(np.stack([zero, zero, yaw], axis=1))
    incline = rpy_matrix(np.stack([-modification.flywheel[:, 1], modification.flywheel[:, 0], zero], axis=1))
    rpy = matrix_rpy(heading @ incline @ np.swapaxes(heading, 1, 2) @ rpy_matrix(pattern.body_rpy))
    rpy[:, 2] = yaw + np.angle(np.exp(1j * (rpy[:, 2] - yaw)))  # keep the input's yaw unwrapped
    names = [f"body_{a}" for a in ("x", "y", "z", "roll", "pitch", "yaw")]
    return dict(zip(names, np.concatenate([position, rpy], axis=1).T))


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
    """Where :func:`hold_com_height` left each sample, to start the next stage's from.

    Attributes:
        lift: Body height moved [m] (N,): the held ``body_z`` minus the one asked for.
        slope: Secant slope of the CoM height over the body height (N,).
    """

    lift: np.ndarray
    slope: np.ndarray


def hold_com_height(robot, pattern: GaitPattern, target: np.ndarray, tolerance: float = 1e-9,
                    iterations: int = 8, guess: np.ndarray | None = None, start: HeightHold | None = None
                    ) -> tuple[GaitPattern, np.ndarray, HeightHold]:
    """``pattern`` with ``body_z`` moved so that the detailed model's CoM height is ``target`` (N,) [m].

    The pendulum and flywheel are horizontal models: shifting and inclining the body with the
    feet fixed also moves the CoM a little vertically, which would add a vertical force (in a
    flight phase, one that must be zero). Per sample a secant iteration on the body height,
    legs by IK (started from ``guess`` (N, nq) if given, then from the previous iterate), until
    the height is within ``tolerance`` [m]; each sample stops on its own (its result does not
    depend on the other samples). It starts at the pattern's ``body_z`` with slope 1, or from
    ``start``, a previous stage's lift and slopes (a stage moving the body a little more: its
    first step then lands within a hair). Returns the pattern, its joint trajectory (N, nq) and
    the :class:`HeightHold` reached.
    """
    from gaitfix.robot.trajectory import joint_trajectory

    asked = pattern.columns["body_z"]
    z = asked + start.lift if start is not None else asked.copy()
    slope = start.slope.copy() if start is not None else np.ones(len(z))
    pattern = pattern.replaced(body_z=z) if start is not None else pattern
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
    return pattern.with_columns(body_z=z), q, HeightHold(z - asked, slope)


def apply_modification(robot, pattern: GaitPattern, modification: Modification, models,
                       com_height: np.ndarray | None = None, guess: np.ndarray | None = None,
                       hold: HeightHold | None = None) -> tuple[GaitPattern, Dynamics, HeightHold | None]:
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
    """
    yaw = pattern.body_rpy[:, 2]
    body = pattern.with_columns(**modified_body(pattern, modification, models))
    q = None
    if com_height is not None:
        body, q, hold = hold_com_height(robot, body, com_height, guess=guess, start=hold)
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
    declared = body.with_columns(**columns)
    modified = declared.with_columns(**declared_zmp(declared, dynamics.force[:, 2]))
    return modified, dynamics.about(modified.zmp), hold if com_height is not None else None
