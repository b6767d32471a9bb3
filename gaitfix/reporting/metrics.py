"""The report: what remains between a pattern and the detailed model that follows it.

:func:`report` evaluates a pattern on a robot (leg IK, detailed-model
dynamics) and summarises it in the keys of docs/gait-pattern.md, "Report JSON".
Errors, friction and support cover the *considered* samples: at least one
foot in contact by the flags and detailed-model ``F_z`` above ``min_force``
times the weight. Flight samples (no foot in contact) are summarised apart.

The summary is computed by a :class:`ReportAccumulator`, which takes the
pattern as consecutive blocks of rows with their detailed-model dynamics and
keeps no per-sample arrays: each key belongs to one of the mergeable sections of
:mod:`~gaitfix.reporting.sections`, so the summary of any split of the rows into
blocks is the summary of the whole, to the bit; :func:`report` is the
accumulator given the whole pattern as one block.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from gaitfix import __version__
from gaitfix.dynamics.centroidal import Dynamics, evaluate
from gaitfix.dynamics.contact_wrench import level_coplanar, wrench_limits
from gaitfix.dynamics.support import check_soles_on_ground, support_polygons
from gaitfix.errors import InputError
from gaitfix.geometry.polygons import margins
from gaitfix.pattern.gait_pattern import GaitPattern
from gaitfix.reporting.sections import (
    Flight,
    Friction,
    JointLimits,
    Support,
    Transitions,
    ZmpError,
    ZmpShift,
)
from gaitfix.timing import timed

DEFAULT_MIN_FORCE = 0.1
"""Fraction of the weight that ``F_z`` must exceed for a sample to be considered."""


@dataclass(frozen=True)
class Report:
    """A pattern's report.

    Attributes:
        summary: The JSON object of docs/gait-pattern.md, "Report JSON".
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


# -- the accumulator -----------------------------------------------------------
class ReportAccumulator:
    """The report summary of one pattern given as consecutive blocks of rows (see the module docstring).

    ``add`` each block ``[a, b)`` in order with its exact detailed-model dynamics rows ``[a, b)``
    (nothing is evaluated here); :meth:`summary` is then what :func:`report` gives for the whole
    pattern. Memory: O(1) in the number of blocks (plus at most
    :data:`~gaitfix.reporting.sections.MAX_LISTED_TIMES` times per list).

    Args:
        robot: A :class:`~gaitfix.model.robot.Robot`.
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
        self._zmp_error, self._transitions, self._support = ZmpError(), Transitions(), Support()
        self._friction, self._zmp_shift, self._flight = Friction(robot.config.friction), ZmpShift(), Flight()
        self._joint_limits = JointLimits(robot)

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
        (and their :func:`~gaitfix.dynamics.support.support_polygons`, if known: the stages of a
        compensation share their feet).

        The pattern is not checked against the robot here (its soles on the ground: the caller's
        :func:`~gaitfix.dynamics.support.check_soles_on_ground` of the whole pattern, as :func:`report` does).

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
        level = level_coplanar(pattern)
        flat, cone = considered & level, considered & ~level
        if cone.any():  # on soles not level and coplanar: the contact wrench cone
            slipping, outside, ratio = wrench_limits(self.robot, pattern, dynamics.force, dynamics.moment,
                                                     self._friction.mu, np.flatnonzero(cone))
        self._friction.add(t[flat], dynamics.force[flat])
        self._support.add(t[flat], desired_margin[flat], real_margin[flat])
        if cone.any():
            self._friction.add_ratios(t[cone], ratio, slipping)
            self._support.add_cone(t[cone], desired_margin[cone], real_margin[cone], outside)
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
        """The JSON object of docs/gait-pattern.md, "Report JSON", of all the rows added (rounded here, once).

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
    """Evaluate ``pattern`` on ``robot`` and summarise it (docs/gait-pattern.md, "Report JSON"):
    a :class:`ReportAccumulator` given the whole pattern as one block.

    Args:
        pattern: The gait pattern.
        robot: A :class:`~gaitfix.model.robot.Robot`.
        min_force: Considered samples need ``F_z > min_force · m g``.
        dynamics: Precomputed dynamics of this pattern (else computed).
        polygons: Its precomputed :func:`~gaitfix.dynamics.support.support_polygons` (else computed).
    """
    accumulator = ReportAccumulator(robot, min_force, source=pattern.source)
    check_soles_on_ground(robot, pattern)
    dynamics = evaluate(robot, pattern) if dynamics is None else dynamics
    samples = accumulator.add(pattern, dynamics, polygons)
    return Report(accumulator.summary(), dynamics, samples.considered, samples.real_zmp, samples.desired_margin,
                  samples.real_margin)
