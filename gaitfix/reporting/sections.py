"""The report summary's sections, each a mergeable statistic of the rows added block by block.

Every section keeps counts, exact sums (:mod:`~gaitfix.reporting.exact_sum`; RMS
``= sqrt(Σ x² / K)``), a largest value with the time of its first occurrence, or the first
:data:`MAX_LISTED_TIMES` times, so that its ``summary()`` of any split of the rows into blocks
is that of the whole, to the bit. :class:`~gaitfix.reporting.metrics.ReportAccumulator` feeds
them; lengths are in [m] and the summaries in [mm] (:func:`mm`), times in [s].
"""

from __future__ import annotations

import math

import numpy as np

from gaitfix.dynamics.centroidal import Dynamics
from gaitfix.pattern.gait_pattern import GaitPattern
from gaitfix.reporting.exact_sum import ExactSum

MAX_LISTED_TIMES = 50
"""At most this many violation times are listed in a report."""


def mm(value: float) -> float:
    """A length [m] in the summary's millimetres, rounded to 0.1 µm."""
    return round(float(value) * 1e3, 4)


# -- mergeable statistics ------------------------------------------------------
class Largest:
    """The largest of the (finite) values offered so far, and the time of its first occurrence.

    A later block replaces it only with a strictly larger value, so ties keep the earliest sample,
    as ``np.argmax`` over all the values would. For a smallest value, offer ``−x`` (exact).
    """

    __slots__ = ("t", "value")

    def __init__(self):
        self.value: float | None = None
        self.t: float | None = None

    def offer(self, values: np.ndarray, t: np.ndarray | None = None) -> int | None:
        """Offer a block's ``values`` (K,) at times ``t`` (K,) [s]; the index in the block of the new
        largest value, or None when the block has none larger."""
        if values.size == 0:
            return None
        k = int(np.argmax(values))
        if self.value is not None and not values[k] > self.value:
            return None
        self.value = float(values[k])
        self.t = None if t is None else float(t[k])
        return k


class Squares:
    """Count and exact sum of squares of the values added, for ``RMS = sqrt(Σ x² / K)``."""

    __slots__ = ("_sum", "count")

    def __init__(self):
        self.count = 0
        self._sum = ExactSum()

    def add(self, values: np.ndarray) -> None:
        self.count += values.size
        self._sum.add(values**2)

    @property
    def sum(self) -> float:
        """``Σ x²``, correctly rounded."""
        return self._sum.value

    @property
    def rms(self) -> float:
        """``sqrt(Σ x² / K)``; 0 for no values."""
        return math.sqrt(self.sum / self.count) if self.count else 0.0


class Times:
    """The first :data:`MAX_LISTED_TIMES` times [s] added."""

    __slots__ = ("times",)

    def __init__(self):
        self.times: list[float] = []

    def add(self, t: np.ndarray) -> None:
        room = MAX_LISTED_TIMES - len(self.times)
        if room > 0:
            self.times.extend(float(x) for x in t[:room])


# -- the summary's sections ----------------------------------------------------
class ZmpError:
    """``zmp_error``: the equivalent ZMP error (Δx, Δy) of the considered samples [m] → [mm]."""

    def __init__(self):
        self.norm, self.x, self.y = Squares(), Squares(), Squares()
        self.max, self.max_x, self.max_y = Largest(), Largest(), Largest()

    def add(self, t: np.ndarray, error: np.ndarray) -> None:
        """Error (K, 2) [m] at times (K,) [s]."""
        norm = np.linalg.norm(error, axis=1)
        self.norm.add(norm)
        self.x.add(error[:, 0])
        self.y.add(error[:, 1])
        self.max.offer(norm, t)
        self.max_x.offer(np.abs(error[:, 0]))
        self.max_y.offer(np.abs(error[:, 1]))

    def summary(self) -> dict:
        if self.norm.count == 0:
            return dict.fromkeys(("max_mm", "rms_mm", "max_x_mm", "max_y_mm", "rms_x_mm", "rms_y_mm", "t_max_s"), 0.0)
        return {
            "max_mm": mm(self.max.value),
            "rms_mm": mm(self.norm.rms),
            "max_x_mm": mm(self.max_x.value),
            "max_y_mm": mm(self.max_y.value),
            "rms_x_mm": mm(self.x.rms),
            "rms_y_mm": mm(self.y.rms),
            "t_max_s": self.max.t,
        }


class Transitions:
    """``transitions``: samples in contact whose F_z is below the threshold (touchdown, lift-off).

    Their equivalent ZMP error divides by a small F_z, so it is large and says little; what matters
    there is the moment itself, reported as the largest |M_xy| about the desired ZMP [N·m].
    """

    def __init__(self):
        self.samples = 0
        self.error, self.moment, self.times = Largest(), Largest(), Times()

    def add(self, t: np.ndarray, moment: np.ndarray, error: np.ndarray) -> None:
        """Moments (K, 3) [N·m] and ZMP errors (K, 2) [m] (NaN counts as 0) at times (K,) [s]."""
        self.samples += len(t)
        self.error.offer(np.linalg.norm(np.nan_to_num(error), axis=1))
        self.moment.offer(np.linalg.norm(moment[:, :2], axis=1))
        self.times.add(t)

    def summary(self) -> dict:
        return {
            "samples": self.samples,
            "max_mm": mm(self.error.value) if self.samples else 0.0,
            "max_moment_nm": round(self.moment.value, 4) if self.samples else 0.0,
            "times_s": self.times.times,
        }


class Friction:
    """``friction``: the ratio ``|F_xy| / F_z`` of the considered samples against ``mu``."""

    def __init__(self, mu: float):
        self.mu = mu
        self.violations = 0
        self.worst, self.times = Largest(), Times()

    def add(self, t: np.ndarray, force: np.ndarray) -> None:
        """Forces (K, 3) [N] with F_z > 0 at times (K,) [s]."""
        ratio = np.linalg.norm(force[:, :2], axis=1) / force[:, 2]
        self.add_ratios(t, ratio, ratio > self.mu)

    def add_ratios(self, t: np.ndarray, ratio: np.ndarray, bad: np.ndarray) -> None:
        """Friction ratios (K,) (NaN: none defined) and violations (K,) bool at times (K,) [s]: soles not
        level and coplanar (:func:`~gaitfix.dynamics.contact_wrench.wrench_limits`)."""
        self.violations += int(np.count_nonzero(bad))
        self.worst.offer(np.where(np.isnan(ratio), -np.inf, ratio), t)
        self.times.add(t[bad])

    def summary(self) -> dict:
        found = self.worst.value is not None
        return {
            "mu": self.mu,
            "violations": self.violations,
            "worst_ratio": round(self.worst.value, 6) if found else 0.0,
            "t_worst_s": self.worst.t,
            "times_s": self.times.times,
        }


class Support:
    """``support``: signed margins [m] of the desired and the detailed-model ZMP of the considered samples."""

    def __init__(self):
        self.samples = self.desired_outside = self.real_outside = 0
        self.desired_lowest, self.real_lowest = Largest(), Largest()  # of −margin

    def add(self, t: np.ndarray, desired: np.ndarray, real: np.ndarray) -> None:
        """Margins (K,) [m] of the desired and the real ZMP at times (K,) [s]."""
        self.samples += len(t)
        self.desired_outside += int(np.count_nonzero(desired < 0))
        self.real_outside += int(np.count_nonzero(real < 0))
        self.desired_lowest.offer(-desired, t)
        self.real_lowest.offer(-real)

    def add_cone(self, t: np.ndarray, desired: np.ndarray, real: np.ndarray, outside: np.ndarray) -> None:
        """Samples at times (K,) [s] on soles not level and coplanar: the desired and the real ZMP's margins
        (K,) [m] in the projected polygon, and whether the detailed model's wrench is outside the contact
        wrench cone (K,) bool (:func:`~gaitfix.dynamics.contact_wrench.wrench_limits`), which counts."""
        self.samples += len(t)
        self.desired_outside += int(np.count_nonzero(desired < 0))
        self.real_outside += int(np.count_nonzero(outside))
        self.desired_lowest.offer(-desired, t)
        self.real_lowest.offer(-real)

    def summary(self) -> dict:
        if self.samples == 0:
            return {"desired_outside": 0, "real_outside": 0, "min_margin_mm": 0.0, "t_min_margin_s": None,
                    "real_min_margin_mm": 0.0}
        return {
            "desired_outside": self.desired_outside,
            "real_outside": self.real_outside,
            "min_margin_mm": mm(-self.desired_lowest.value),
            "t_min_margin_s": self.desired_lowest.t,
            "real_min_margin_mm": mm(-self.real_lowest.value),
        }


class ZmpShift:
    """``zmp_shift``: ``|p − p₀|`` of every sample, ``p₀`` the input's ZMP (``zmp0_*``); 0 without it."""

    def __init__(self):
        self.shift, self.max = Squares(), Largest()

    def add(self, pattern: GaitPattern) -> None:
        if "zmp0_x" in pattern.columns:
            shift = np.linalg.norm(pattern.zmp[:, :2] - pattern.stack("zmp0_x", "zmp0_y"), axis=1)
            self.shift.add(shift)
            self.max.offer(shift)

    def summary(self) -> dict:
        if self.shift.count == 0:
            return {"max_mm": 0.0, "rms_mm": 0.0}
        return {"max_mm": mm(self.max.value), "rms_mm": mm(self.shift.rms)}


class Flight:
    """``flight``: samples with no foot in contact and the largest ``|F|`` [N] the model needs there."""

    def __init__(self):
        self.samples = 0
        self.force = Largest()

    def add(self, force: np.ndarray) -> None:
        """Forces (K, 3) [N] of the flight samples."""
        self.samples += len(force)
        self.force.offer(np.linalg.norm(force, axis=1))

    def summary(self, weight: float) -> dict:
        largest = self.force.value if self.samples else 0.0
        return {
            "samples": self.samples,
            "max_force_n": round(largest, 4),
            "max_force_fraction": round(largest / weight, 6),
        }


class Limit:
    """One joint's position (``q``) or velocity (``v``) column against its limits ``[lower, upper]``."""

    __slots__ = ("index", "joint", "kind", "lower", "upper", "value", "violations", "worst")

    def __init__(self, joint: str, kind: str, index: int, lower: float, upper: float):
        self.joint, self.kind, self.index, self.lower, self.upper = joint, kind, index, lower, upper
        self.violations = 0
        self.worst = Largest()  # of the excess max(lower − x, x − upper)
        self.value = 0.0  # x where the excess is worst

    def add(self, t: np.ndarray, dynamics: Dynamics) -> None:
        values = (dynamics.q if self.kind == "position" else dynamics.v)[:, self.index]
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


class JointLimits:
    """``joint_limits``: joint positions against the URDF's position limits, rates against its velocity limits.

    ``worst`` lists the joints and kinds with violations in the order of ``robot.actuated_joints``,
    position before velocity.
    """

    def __init__(self, robot):
        model = robot.model
        self.limits: list[Limit] = []
        for name in robot.actuated_joints:
            joint = model.getJointId(name)
            iq, iv = model.idx_qs[joint], model.idx_vs[joint]
            self.limits.append(Limit(name, "position", iq, model.lowerPositionLimit[iq], model.upperPositionLimit[iq]))
            vlimit = model.velocityLimit[iv]
            if np.isfinite(vlimit) and vlimit > 0:
                self.limits.append(Limit(name, "velocity", iv, -vlimit, vlimit))

    def add(self, t: np.ndarray, dynamics: Dynamics) -> None:
        for limit in self.limits:
            limit.add(t, dynamics)

    def summary(self) -> dict:
        return {
            "position_violations": sum(x.violations for x in self.limits if x.kind == "position"),
            "velocity_violations": sum(x.violations for x in self.limits if x.kind == "velocity"),
            "worst": [x.summary() for x in self.limits if x.violations],
        }
