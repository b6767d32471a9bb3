"""What the compensation pipeline returns: each stage's pattern, dynamics and motion, and their reports.

:class:`Compensation` holds the stages in order (``input``, ``knee``, ``ff``, ``fb``, ``refine``);
:meth:`Compensation.summary` is the compensation JSON of docs/gait-pattern.md ("Report JSON"), each
stage's report plus its largest pendulum and flywheel excursion (:func:`stage_summary`). A run in
windows keeps only the reports (:class:`WindowedCompensation`), merged window by window in
:class:`StageReports`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from gaitfix.compensation.apply import Modification
from gaitfix.dynamics.centroidal import Dynamics
from gaitfix.dynamics.joint_torques import contact_flags, stretch_torques
from gaitfix.pattern.gait_pattern import GaitPattern
from gaitfix.reporting.metrics import Report, ReportAccumulator, report
from gaitfix.reporting.sections import mm


@dataclass(frozen=True)
class Stage:
    """One stage's output.

    Attributes:
        pattern: The modified pattern after this stage.
        dynamics: Its detailed-model dynamics (about its desired ZMP).
        modification: The total compensation motion up to this stage.
        robot: The robot.
        support: Its support polygons (:func:`~gaitfix.dynamics.support.support_polygons`), if known.
    """

    pattern: GaitPattern
    dynamics: Dynamics = field(repr=False)
    modification: Modification = field(repr=False)
    robot: object = field(repr=False)
    support: list | None = field(default=None, repr=False)

    @cached_property
    def report(self) -> Report:
        """Its report (``gaitfix report`` of ``pattern``), computed when first asked for."""
        return report(self.pattern, self.robot, dynamics=self.dynamics, polygons=self.support)

    def excursion(self) -> tuple[float, float]:
        """Largest |pendulum| [m] and |flywheel| [rad] over both planes."""
        return float(np.max(np.abs(self.modification.pendulum))), float(np.max(np.abs(self.modification.flywheel)))


@dataclass(frozen=True)
class Compensation:
    """Result of :func:`~gaitfix.compensation.pipeline.compensate`.

    Attributes:
        stages: Stage name (``input``, ``knee``, ``ff``, ``fb``, ``refine``) to its :class:`Stage`, in order.
        padded_s: Rest added at the end of the input [s] so that the models end at rest.
        options: The options that shaped the result.
        knee: What the knee stage compensated (:meth:`~gaitfix.compensation.knee.choice.KneeChoice.summary`),
            None without the knee stage.
        at_rest: Whether the models are at rest at the output's end (False: still moving after the most
            rest the pipeline adds, :data:`~gaitfix.compensation.rest.MAX_PAD`).
    """

    stages: dict[str, Stage]
    padded_s: float
    options: dict
    knee: dict | None = None
    at_rest: bool = True

    @property
    def final(self) -> Stage:
        """The last stage (the output)."""
        return list(self.stages.values())[-1]

    @property
    def pattern(self) -> GaitPattern:
        """The output pattern."""
        return self.final.pattern

    @property
    def output(self) -> Report:
        """The output pattern's report."""
        return self.final.report

    def summary(self) -> dict:
        """``{"stages": {name: report JSON}, "output": report JSON, …}`` (docs/gait-pattern.md, "Report JSON")."""
        stages = {name: stage_summary(stage.report.summary, *stage.excursion()) for name, stage in self.stages.items()}
        return self.summary_of(stages, self.padded_s, self.options, self.knee, self.at_rest)

    @staticmethod
    def summary_of(stages: dict[str, dict], padded_s: float, options: dict, knee: dict | None = None,
                   at_rest: bool = True) -> dict:
        """The JSON object of :meth:`summary` from each stage's :func:`stage_summary` (and the ``knee`` entry);
        ``at_rest``: whether the models are at rest at the output's end."""
        summary = {"stages": stages, "output": stages[list(stages)[-1]], "padded_s": padded_s, "at_rest": at_rest,
                   "options": options}
        return summary if knee is None else {**summary, "knee": knee}


def stage_summary(report_summary: dict, pendulum: float, flywheel: float) -> dict:
    """A stage's entry in the compensation JSON: its report plus the largest |pendulum| [m] and |flywheel| [rad]."""
    return {**report_summary, "pendulum_max_mm": mm(pendulum), "flywheel_max_mrad": mm(flywheel)}  # [rad] → mrad alike


def diverged_summary(summary: dict, error) -> dict:
    """``summary`` (the compensation JSON of what was done) with the ``diverged`` entry of a
    :class:`~gaitfix.errors.DivergenceError`: its stage, time [s], quantity and message."""
    return {**summary, "diverged": {"stage": error.stage, "t_s": error.t, "quantity": error.quantity,
                                    "message": str(error)}}


@dataclass(frozen=True)
class WindowedCompensation:
    """What :func:`~gaitfix.compensation.windows.compensate_windows` returns: the reports, not the patterns
    (they went to its ``on_rows``).

    Attributes:
        stages: Stage name to its summary (report JSON plus model excursions), in order.
        padded_s: Rest kept after the input [s].
        options: The options that shaped the result.
        knee: As :attr:`Compensation.knee`.
        at_rest: As :attr:`Compensation.at_rest`.
    """

    stages: dict[str, dict]
    padded_s: float
    options: dict
    knee: dict | None = None
    at_rest: bool = True

    def summary(self) -> dict:
        """As :meth:`Compensation.summary`."""
        return Compensation.summary_of(self.stages, self.padded_s, self.options, self.knee, self.at_rest)


class StageReports:
    """Each stage's report (:class:`~gaitfix.reporting.metrics.ReportAccumulator`) and largest model
    excursions, from rows added window by window."""

    def __init__(self, robot, source: str):
        self.robot, self.source = robot, source
        self.accumulators: dict[str, ReportAccumulator] = {}
        self.excursions: dict[str, np.ndarray] = {}

    def add(self, stages: dict[str, Stage], start: int, stop: int) -> None:
        """Rows ``[start, stop)`` of each of ``stages``."""
        for name, stage in stages.items():
            support = None if stage.support is None else stage.support[start:stop]
            accumulator = self.accumulators.setdefault(name, ReportAccumulator(self.robot, source=self.source))
            rows = stage.pattern.rows(start, stop)
            torques = stretch_torques(self.robot, stage.dynamics.q, contact_flags(rows), stage.pattern.dt, start, stop)
            accumulator.add(rows, stage.dynamics.rows(start, stop), support, torques)
            motion = stage.modification
            reach = np.array([np.max(np.abs(motion.pendulum[start:stop])), np.max(np.abs(motion.flywheel[start:stop]))])
            self.excursions[name] = np.maximum(self.excursions.get(name, reach), reach)

    def summaries(self) -> dict[str, dict]:
        """Each stage's entry of the compensation JSON (:func:`stage_summary`), from the rows added so far."""
        return {name: stage_summary(accumulator.summary(), *self.excursions[name])
                for name, accumulator in self.accumulators.items()}
