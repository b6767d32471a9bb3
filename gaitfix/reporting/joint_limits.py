"""The report's ``joint_limits`` section: joint positions, velocities and torques against the URDF's limits.

Per actuated joint (``robot.actuated_joints``), over every sample (flight included):

    position    lower ≤ q_j ≤ upper                                 URDF ``<limit lower upper>`` [rad]
    velocity    |q̇_j| ≤ velocity,   ratio |q̇_j| / velocity          ``<limit velocity>`` [rad/s]
    effort      |τ_j| ≤ effort,     ratio |τ_j| / effort            ``<limit effort>`` [N·m]

``q̇`` is the detailed model's velocity (:class:`~gaitfix.dynamics.centroidal.Dynamics`), ``τ`` its
joint torques with the ground reaction shared by the feet (:mod:`~gaitfix.dynamics.joint_torques`).
A violation is one sample of one joint beyond its limit; a joint whose URDF gives no velocity or no
effort limit (absent, zero or infinite) is listed as such and not counted. Like the other sections
(:mod:`~gaitfix.reporting.sections`), every statistic merges block by block to the bit.
"""

from __future__ import annotations

import numpy as np

from gaitfix.reporting.sections import Largest

KINDS = ("position", "velocity", "effort")
"""What a :class:`Limit` bounds: the configuration, the velocity or the torque column of a joint."""
VELOCITY_DIGITS = 6
"""Decimals of a joint's peak |q̇| [rad/s] in the report."""
TORQUE_DIGITS = 4
"""Decimals of a joint's peak |τ| [N·m] in the report."""


def finite_limit(value: float) -> float | None:
    """A URDF velocity or effort limit, or None when the URDF gives none (absent: 0 or infinite in Pinocchio)."""
    value = float(value)
    return value if np.isfinite(value) and 0.0 < value < 1e30 else None


class Limit:
    """One joint's position, velocity or effort column against ``[lower, upper]``; violations and the worst excess."""

    __slots__ = ("index", "joint", "kind", "lower", "upper", "value", "violations", "worst")

    def __init__(self, joint: str, kind: str, index: int, lower: float, upper: float):
        self.joint, self.kind, self.index, self.lower, self.upper = joint, kind, index, lower, upper
        self.violations = 0
        self.worst = Largest()  # of the excess max(lower − x, x − upper)
        self.value = 0.0  # x where the excess is worst

    def add(self, t: np.ndarray, values: np.ndarray) -> None:
        """The column's ``values`` (K,) [rad, rad/s or N·m] at times ``t`` (K,) [s]."""
        over = np.maximum(self.lower - values, values - self.upper)
        count = int(np.count_nonzero(over > 0))
        if count:
            self.violations += count
            k = self.worst.offer(over, t)
            if k is not None:
                self.value = float(values[k])

    def summary(self) -> dict:
        limit = self.lower if self.value < self.lower else self.upper
        return {"joint": self.joint, "kind": self.kind, "value": self.value, "limit": float(limit),
                "t_s": self.worst.t}


class Peak:
    """One joint's largest |x| [rad/s or N·m] and when, against its limit (None: the URDF gives none).

    |x| is taken at the report's resolution (``digits`` decimals, as :func:`_joint_summary` prints it)
    before the largest is chosen, so that differences below it (rounding: a joint at rest has |q̇| of
    1e-16, moved by a change of frame) do not choose the time; ties keep the earliest sample (:class:`Largest`).
    """

    __slots__ = ("digits", "index", "largest", "limit")

    def __init__(self, index: int, limit: float | None, digits: int):
        self.index, self.limit, self.digits, self.largest = index, limit, digits, Largest()

    def add(self, t: np.ndarray, values: np.ndarray) -> None:
        self.largest.offer(np.round(np.abs(values), self.digits), t)

    @property
    def ratio(self) -> float | None:
        """``max |x| / limit``, or None without a limit or a sample."""
        return None if self.limit is None or self.largest.value is None else self.largest.value / self.limit


class JointLimits:
    """``joint_limits``: each actuated joint's position, velocity and torque against its URDF limits (module docstring).

    ``worst`` lists the joints and kinds with violations in the order of ``robot.actuated_joints``,
    position before velocity before effort; ``joints`` every actuated joint's peaks.
    """

    def __init__(self, robot):
        model = robot.model
        self.names = list(robot.actuated_joints)
        self.limits: dict[str, list[Limit]] = {kind: [] for kind in KINDS}  # a list per kind: each as long as the joints
        self.velocities: list[Peak] = []
        self.efforts: list[Peak] = []
        for name in self.names:
            joint = model.getJointId(name)
            iq, iv = model.idx_qs[joint], model.idx_vs[joint]
            self.limits["position"].append(Limit(name, "position", iq, model.lowerPositionLimit[iq],
                                                 model.upperPositionLimit[iq]))
            velocity, effort = finite_limit(model.velocityLimit[iv]), finite_limit(model.effortLimit[iv])
            if velocity is not None:
                self.limits["velocity"].append(Limit(name, "velocity", iv, -velocity, velocity))
            if effort is not None:
                self.limits["effort"].append(Limit(name, "effort", iv, -effort, effort))
            self.velocities.append(Peak(iv, velocity, VELOCITY_DIGITS))
            self.efforts.append(Peak(iv, effort, TORQUE_DIGITS))

    def add(self, t: np.ndarray, q: np.ndarray, v: np.ndarray, torques: np.ndarray) -> None:
        """Configurations ``q`` (K, nq), velocities ``v`` and joint torques ``torques`` (K, nv) at times ``t`` (K,) [s]."""
        for kind, values in zip(KINDS, (q, v, torques)):
            for limit in self.limits[kind]:
                limit.add(t, values[:, limit.index])
        for velocity, effort in zip(self.velocities, self.efforts):
            velocity.add(t, v[:, velocity.index])
            effort.add(t, torques[:, effort.index])

    def effort_joints(self) -> list[str]:
        """The actuated joints with an effort limit, in order (the columns of :meth:`effort_ratios`)."""
        return [name for name, peak in zip(self.names, self.efforts) if peak.limit is not None]

    def effort_ratios(self, torques: np.ndarray) -> np.ndarray:
        """``|τ_j| / effort_j`` (K, J) of joint torques (K, nv), J the joints of :meth:`effort_joints`."""
        peaks = [peak for peak in self.efforts if peak.limit is not None]
        limits = np.array([peak.limit for peak in peaks], dtype=float)
        return np.abs(torques[:, [peak.index for peak in peaks]]) / limits

    def summary(self) -> dict:
        worst_effort = _worst(self.names, self.efforts)
        worst_velocity = _worst(self.names, self.velocities)
        return {
            "position_violations": self._count("position"),
            "velocity_violations": self._count("velocity"),
            "effort_violations": self._count("effort"),
            "worst_effort_ratio": worst_effort[0],
            "worst_effort_joint": worst_effort[1],
            "t_worst_effort_s": worst_effort[2],
            "worst_velocity_ratio": worst_velocity[0],
            "worst_velocity_joint": worst_velocity[1],
            "t_worst_velocity_s": worst_velocity[2],
            "no_effort_limit": [name for name, peak in zip(self.names, self.efforts) if peak.limit is None],
            "no_velocity_limit": [name for name, peak in zip(self.names, self.velocities) if peak.limit is None],
            "joints": [_joint_summary(name, velocity, effort)
                       for name, velocity, effort in zip(self.names, self.velocities, self.efforts)],
            "worst": [x.summary() for x in sorted((x for kind in KINDS for x in self.limits[kind] if x.violations),
                                                  key=lambda x: (self.names.index(x.joint), KINDS.index(x.kind)))],
        }

    def _count(self, kind: str) -> int:
        return sum(x.violations for x in self.limits[kind])


def _worst(names: list[str], peaks: list[Peak]) -> tuple[float, str | None, float | None]:
    """The largest ratio over the joints with a limit (rounded to 1e-6), its joint and time; ``(0, None, None)`` for none."""
    best: tuple[float, str | None, float | None] = (0.0, None, None)
    for name, peak in zip(names, peaks):
        ratio = peak.ratio
        if ratio is not None and (best[1] is None or ratio > best[0]):
            best = (ratio, name, peak.largest.t)
    return (round(best[0], 6), best[1], best[2])


def _joint_summary(name: str, velocity: Peak, effort: Peak) -> dict:
    """One joint's entry of ``joints``: peak |τ| [N·m] and |q̇| [rad/s], their limits, ratios and times."""
    def rounded(value: float | None, digits: int) -> float | None:
        return None if value is None else round(value, digits)

    return {
        "joint": name,
        "max_torque_nm": rounded(effort.largest.value, TORQUE_DIGITS),
        "effort_nm": effort.limit,
        "effort_ratio": rounded(effort.ratio, 6),
        "t_max_torque_s": effort.largest.t,
        "max_velocity": rounded(velocity.largest.value, VELOCITY_DIGITS),
        "velocity_limit": velocity.limit,
        "velocity_ratio": rounded(velocity.ratio, 6),
        "t_max_velocity_s": velocity.largest.t,
    }
