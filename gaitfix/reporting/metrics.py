"""The report: what remains between a pattern and the detailed model that follows it.

:func:`report` evaluates a pattern on a robot (leg IK, detailed-model
dynamics) and summarises it in the keys of gait-pattern.md, "Report JSON".
Errors, friction and support cover the *considered* samples: at least one
foot in contact by the flags and detailed-model ``F_z`` above ``min_force``
times the weight. Flight samples (no foot in contact) are summarised apart.

The summary is computed by a :class:`ReportAccumulator`, which takes the
pattern as consecutive blocks of rows with their detailed-model dynamics and
keeps no per-sample arrays: every key is a count, an exact sum
(:mod:`~gaitfix.reporting.exact_sum`; RMS ``= sqrt(Σ x² / K)``), a largest or
smallest value with its time (the first one on ties, as ``np.argmax`` over the
whole), or the first :data:`MAX_LISTED_TIMES` times. So the summary of any
split of the rows into blocks is the summary of the whole, to the bit;
:func:`report` is the accumulator given the whole pattern as one block.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from gaitfix import __version__
from gaitfix.errors import InputError
from gaitfix.pattern import GaitPattern
from gaitfix.reporting.exact_sum import ExactSum
from gaitfix.robot.dynamics import Dynamics, evaluate
from gaitfix.robot.support import check_soles_on_ground, margins, support_polygons
from gaitfix.timing import timed

DEFAULT_MIN_FORCE = 0.1
"""Fraction of the weight that ``F_z`` must exceed for a sample to be considered."""
MAX_LISTED_TIMES = 50
"""At most this many violation times are listed in a report."""


@dataclass(frozen=True)
class Report:
    """A pattern's report.

    Attributes:
        summary: The JSON object of gait-pattern.md, "Report JSON".
        dynamics: The detailed-model dynamics it was computed from.
        considered: Mask of the samples that errors, friction and support cover, shape (N,).
        real_zmp: Detailed-model ZMP [m], shape (N, 2).
        desired_margin: Signed distance of the desired ZMP to the support polygon [m], shape (N,).
        real_margin: The same for the detailed-model ZMP [m], shape (N,).
    """

    summary: dict
    dynamics: Dynamics
    considered: np.ndarray
    real_zmp: np.ndarray
    desired_margin: np.ndarray
    real_margin: np.ndarray

    @property
    def max_error_mm(self) -> float:
        """Largest equivalent ZMP error norm over the considered samples [mm]."""
        return self.summary["zmp_error"]["max_mm"]



@dataclass(frozen=True)
class BlockSamples:
    """Per-sample quantities of one block of K rows, as :meth:`ReportAccumulator.add` computed them.

    Attributes:
        considered: Mask of the rows that errors, friction and support cover, shape (K,).
        real_zmp: Detailed-model ZMP ``p + (Δx, Δy)`` [m] (``Δ`` = 0 where ``F_z ≤ 0``), shape (K, 2).
        desired_margin: Signed distance of the desired ZMP to the support polygon [m], shape (K,); NaN in flight.
        real_margin: The same for the detailed-model ZMP [m], shape (K,).
    """

    considered: np.ndarray
    real_zmp: np.ndarray
    desired_margin: np.ndarray
    real_margin: np.ndarray


def _pattern_name(source: str) -> str:
    """A file's base name, or an in-memory pattern's source as it is."""
    path = Path(source)
    return path.name if path.suffix.lower() in (".csv", ".mcap") else source


def _mm(value: float) -> float:
    return round(float(value) * 1e3, 4)


# -- mergeable statistics ------------------------------------------------------
class _Largest:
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


class _Squares:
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


class _Times:
    """The first :data:`MAX_LISTED_TIMES` times [s] added."""

    __slots__ = ("times",)

    def __init__(self):
        self.times: list[float] = []

    def add(self, t: np.ndarray) -> None:
        room = MAX_LISTED_TIMES - len(self.times)
        if room > 0:
            self.times.extend(float(x) for x in t[:room])


# -- the summary's sections ----------------------------------------------------
class _ZmpError:
    """``zmp_error``: the equivalent ZMP error (Δx, Δy) of the considered samples [m] → [mm]."""

    def __init__(self):
        self.norm, self.x, self.y = _Squares(), _Squares(), _Squares()
        self.max, self.max_x, self.max_y = _Largest(), _Largest(), _Largest()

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
            "max_mm": _mm(self.max.value),
            "rms_mm": _mm(self.norm.rms),
            "max_x_mm": _mm(self.max_x.value),
            "max_y_mm": _mm(self.max_y.value),
            "rms_x_mm": _mm(self.x.rms),
            "rms_y_mm": _mm(self.y.rms),
            "t_max_s": self.max.t,
        }


class _Transitions:
    """``transitions``: samples in contact whose F_z is below the threshold (touchdown, lift-off).

    Their equivalent ZMP error divides by a small F_z, so it is large and says little; what matters
    there is the moment itself, reported as the largest |M_xy| about the desired ZMP [N·m].
    """

    def __init__(self):
        self.samples = 0
        self.error, self.moment, self.times = _Largest(), _Largest(), _Times()

    def add(self, t: np.ndarray, moment: np.ndarray, error: np.ndarray) -> None:
        """Moments (K, 3) [N·m] and ZMP errors (K, 2) [m] (NaN counts as 0) at times (K,) [s]."""
        self.samples += len(t)
        self.error.offer(np.linalg.norm(np.nan_to_num(error), axis=1))
        self.moment.offer(np.linalg.norm(moment[:, :2], axis=1))
        self.times.add(t)

    def summary(self) -> dict:
        return {
            "samples": self.samples,
            "max_mm": _mm(self.error.value) if self.samples else 0.0,
            "max_moment_nm": round(self.moment.value, 4) if self.samples else 0.0,
            "times_s": self.times.times,
        }


class _Friction:
    """``friction``: the ratio ``|F_xy| / F_z`` of the considered samples against ``mu``."""

    def __init__(self, mu: float):
        self.mu = mu
        self.violations = 0
        self.worst, self.times = _Largest(), _Times()

    def add(self, t: np.ndarray, force: np.ndarray) -> None:
        """Forces (K, 3) [N] with F_z > 0 at times (K,) [s]."""
        ratio = np.linalg.norm(force[:, :2], axis=1) / force[:, 2]
        bad = ratio > self.mu
        self.violations += int(np.count_nonzero(bad))
        self.worst.offer(ratio, t)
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


class _Support:
    """``support``: signed margins [m] of the desired and the detailed-model ZMP of the considered samples."""

    def __init__(self):
        self.samples = self.desired_outside = self.real_outside = 0
        self.desired_lowest, self.real_lowest = _Largest(), _Largest()  # of −margin

    def add(self, t: np.ndarray, desired: np.ndarray, real: np.ndarray) -> None:
        """Margins (K,) [m] of the desired and the real ZMP at times (K,) [s]."""
        self.samples += len(t)
        self.desired_outside += int(np.count_nonzero(desired < 0))
        self.real_outside += int(np.count_nonzero(real < 0))
        self.desired_lowest.offer(-desired, t)
        self.real_lowest.offer(-real)

    def summary(self) -> dict:
        if self.samples == 0:
            return {"desired_outside": 0, "real_outside": 0, "min_margin_mm": 0.0, "t_min_margin_s": None,
                    "real_min_margin_mm": 0.0}
        return {
            "desired_outside": self.desired_outside,
            "real_outside": self.real_outside,
            "min_margin_mm": _mm(-self.desired_lowest.value),
            "t_min_margin_s": self.desired_lowest.t,
            "real_min_margin_mm": _mm(-self.real_lowest.value),
        }


class _ZmpShift:
    """``zmp_shift``: ``|p − p₀|`` of every sample, ``p₀`` the input's ZMP (``zmp0_*``); 0 without it."""

    def __init__(self):
        self.shift, self.max = _Squares(), _Largest()

    def add(self, pattern: GaitPattern) -> None:
        if "zmp0_x" in pattern.columns:
            shift = np.linalg.norm(pattern.zmp[:, :2] - pattern.stack("zmp0_x", "zmp0_y"), axis=1)
            self.shift.add(shift)
            self.max.offer(shift)

    def summary(self) -> dict:
        if self.shift.count == 0:
            return {"max_mm": 0.0, "rms_mm": 0.0}
        return {"max_mm": _mm(self.max.value), "rms_mm": _mm(self.shift.rms)}


class _Flight:
    """``flight``: samples with no foot in contact and the largest ``|F|`` [N] the model needs there."""

    def __init__(self):
        self.samples = 0
        self.force = _Largest()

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


class _Limit:
    """One joint's position (``q``) or velocity (``v``) column against its limits ``[lower, upper]``."""

    __slots__ = ("index", "joint", "kind", "lower", "upper", "value", "violations", "worst")

    def __init__(self, joint: str, kind: str, index: int, lower: float, upper: float):
        self.joint, self.kind, self.index, self.lower, self.upper = joint, kind, index, lower, upper
        self.violations = 0
        self.worst = _Largest()  # of the excess max(lower − x, x − upper)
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


class _JointLimits:
    """``joint_limits``: joint positions against the URDF's position limits, rates against its velocity limits.

    ``worst`` lists the joints and kinds with violations in the order of ``robot.actuated_joints``,
    position before velocity.
    """

    def __init__(self, robot):
        model = robot.model
        self.limits: list[_Limit] = []
        for name in robot.actuated_joints:
            joint = model.getJointId(name)
            iq, iv = model.idx_qs[joint], model.idx_vs[joint]
            self.limits.append(_Limit(name, "position", iq, model.lowerPositionLimit[iq], model.upperPositionLimit[iq]))
            vlimit = model.velocityLimit[iv]
            if np.isfinite(vlimit) and vlimit > 0:
                self.limits.append(_Limit(name, "velocity", iv, -vlimit, vlimit))

    def add(self, t: np.ndarray, dynamics: Dynamics) -> None:
        for limit in self.limits:
            limit.add(t, dynamics)

    def summary(self) -> dict:
        return {
            "position_violations": sum(x.violations for x in self.limits if x.kind == "position"),
            "velocity_violations": sum(x.violations for x in self.limits if x.kind == "velocity"),
            "worst": [x.summary() for x in self.limits if x.violations],
        }


# -- the accumulator -----------------------------------------------------------
class ReportAccumulator:
    """The report summary of one pattern given as consecutive blocks of rows (see the module docstring).

    ``add`` each block ``[a, b)`` in order with its exact detailed-model dynamics rows ``[a, b)``
    (nothing is evaluated here); :meth:`summary` is then what :func:`report` gives for the whole
    pattern. Memory: O(1) in the number of blocks (plus at most :data:`MAX_LISTED_TIMES` times per list).

    Args:
        robot: A :class:`~gaitfix.robot.model.Robot`.
        min_force: Considered samples need ``F_z > min_force · m g``, a fraction in [0, 1).
        source: The pattern's name for the ``pattern`` key (a .csv/.mcap path gives its base
            name); None: the first block's ``source``.

    Raises:
        InputError: ``min_force`` outside [0, 1).
    """

    def __init__(self, robot, min_force: float = DEFAULT_MIN_FORCE, source: str | None = None):
        if not 0.0 <= min_force < 1.0:
            raise InputError(f"--min-force {min_force!r} must be a fraction of the weight in [0, 1)")
        self.robot, self.min_force, self.source = robot, min_force, source
        self.samples = self.considered_samples = 0
        self._t_first: float | None = None
        self._t_last: float | None = None
        self._columns: tuple[str, ...] | None = None
        self._mass: float | None = None
        self._weight: float | None = None
        self._zmp_error, self._transitions, self._support = _ZmpError(), _Transitions(), _Support()
        self._friction, self._zmp_shift, self._flight = _Friction(robot.config.friction), _ZmpShift(), _Flight()
        self._joint_limits = _JointLimits(robot)

    def _check_block(self, pattern: GaitPattern, dynamics: Dynamics) -> None:
        """Raise ValueError when a block does not continue the rows added so far (a caller's mistake)."""
        n = len(pattern)
        for field in fields(dynamics):
            value = getattr(dynamics, field.name)
            if isinstance(value, np.ndarray) and len(value) != n:
                raise ValueError(f"the dynamics block has {len(value)} rows of {field.name}, the pattern block {n}")
        if self._columns is None:
            return
        if tuple(pattern.columns) != self._columns:
            raise ValueError(f"a block with the columns {', '.join(pattern.columns)} continues a pattern with "
                             f"{', '.join(self._columns)}")
        if n and not pattern.t[0] > self._t_last:
            raise ValueError(f"a block starting at t = {float(pattern.t[0])!r} s continues rows up to "
                             f"t = {self._t_last!r} s")
        if dynamics.mass != self._mass:
            raise ValueError(f"a block's dynamics of mass {dynamics.mass!r} kg continue dynamics of {self._mass!r} kg")

    @timed("report")
    def add(self, pattern_rows: GaitPattern, dynamics_rows: Dynamics, polygons: list | None = None) -> BlockSamples:
        """Add the next block of rows: ``pattern_rows`` and their detailed-model ``dynamics_rows``
        (and their :func:`~gaitfix.robot.support.support_polygons`, if known: the stages of a
        compensation share their feet).

        The pattern is not checked against the robot here (its soles on the ground: the caller's
        :func:`~gaitfix.robot.support.check_soles_on_ground` of the whole pattern, as :func:`report` does).

        Returns:
            The block's per-sample quantities (the accumulator keeps none of them).

        Raises:
            ValueError: A block that does not continue the previous ones (columns, time, mass) or
                whose dynamics rows are not the pattern's.
        """
        self._check_block(pattern_rows, dynamics_rows)
        pattern, dynamics, n = pattern_rows, dynamics_rows, len(pattern_rows)
        if n == 0:
            return BlockSamples(np.zeros(0, bool), np.zeros((0, 2)), np.zeros(0), np.zeros(0))
        t, zmp, in_flight = pattern.t, pattern.zmp[:, :2], pattern.in_flight
        considered = ~in_flight & (dynamics.force[:, 2] > self.min_force * dynamics.weight)
        real_zmp = zmp + np.nan_to_num(dynamics.zmp_error)
        polygons = support_polygons(self.robot, pattern) if polygons is None else polygons
        desired_margin, real_margin = margins(polygons, zmp, real_zmp)
        tc = t[considered]
        self._zmp_error.add(tc, dynamics.zmp_error[considered])
        transition = ~in_flight & ~considered
        self._transitions.add(t[transition], dynamics.moment[transition], dynamics.zmp_error[transition])
        self._friction.add(tc, dynamics.force[considered])
        self._support.add(tc, desired_margin[considered], real_margin[considered])
        self._zmp_shift.add(pattern)
        self._flight.add(dynamics.force[in_flight])
        self._joint_limits.add(t, dynamics)
        if self._columns is None:
            self._columns, self._t_first = tuple(pattern.columns), float(t[0])
            self._mass, self._weight = dynamics.mass, dynamics.weight
            self.source = pattern.source if self.source is None else self.source
        self._t_last = float(t[-1])
        self.samples += n
        self.considered_samples += int(np.count_nonzero(considered))
        return BlockSamples(considered, real_zmp, desired_margin, real_margin)

    def summary(self) -> dict:
        """The JSON object of gait-pattern.md, "Report JSON", of all the rows added (rounded here, once).

        Raises:
            ValueError: No rows were added.
        """
        if self.samples == 0:
            raise ValueError("ReportAccumulator.summary: no rows were added")
        return {
            "gaitfix_version": __version__,
            "pattern": _pattern_name(self.source),
            "robot": self.robot.name,
            "samples": self.samples,
            "duration_s": round(self._t_last - self._t_first, 9),
            "min_force": self.min_force,
            "considered_samples": self.considered_samples,
            "zmp_error": self._zmp_error.summary(),
            "transitions": self._transitions.summary(),
            "friction": self._friction.summary(),
            "support": self._support.summary(),
            "zmp_shift": self._zmp_shift.summary(),
            "flight": self._flight.summary(self._weight),
            "joint_limits": self._joint_limits.summary(),
        }


@timed("report")
def report(
    pattern: GaitPattern,
    robot,
    min_force: float = DEFAULT_MIN_FORCE,
    dynamics: Dynamics | None = None,
    polygons: list | None = None,
) -> Report:
    """Evaluate ``pattern`` on ``robot`` and summarise it (gait-pattern.md, "Report JSON"):
    a :class:`ReportAccumulator` given the whole pattern as one block.

    Args:
        pattern: The gait pattern.
        robot: A :class:`~gaitfix.robot.model.Robot`.
        min_force: Considered samples need ``F_z > min_force · m g``.
        dynamics: Precomputed dynamics of this pattern (else computed).
        polygons: Its precomputed :func:`~gaitfix.robot.support.support_polygons` (else computed).
    """
    accumulator = ReportAccumulator(robot, min_force, source=pattern.source)
    check_soles_on_ground(robot, pattern)
    dynamics = evaluate(robot, pattern) if dynamics is None else dynamics
    samples = accumulator.add(pattern, dynamics, polygons)
    return Report(accumulator.summary(), dynamics, samples.considered, samples.real_zmp, samples.desired_margin,
                  samples.real_margin)
