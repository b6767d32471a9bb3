"""``gaitfix report`` of a pattern of any length: window by window, in memory bounded beyond its columns.

:func:`~gaitfix.reporting.metrics.report` holds the joint trajectory and the
dynamics of every sample (~1.9 kB a sample on Talos); :func:`stream_report`
holds those of one window of :data:`WINDOW` rows ``[a, b)`` at a time. Each
window solves the legs' IK on the rows ``[a − PAD, b + PAD)`` (the
configuration of a sample depends on that sample alone), evaluates the
dynamics of its rows from those neighbours
(:func:`~gaitfix.dynamics.centroidal.evaluate_stretch`: central differences need
two rows each side; the pattern's ends are padded at rest as the whole is),
with the whole pattern's sample period and the joints the whole pattern holds
still locked (which joints are locked changes the momentum's last bits: those
:func:`~gaitfix.kinematics.trajectory.still_entries` knows from the columns; should
the legs' IK hold another still over the whole pattern, the windows run again
locking it too), and adds them to a
:class:`~gaitfix.reporting.metrics.ReportAccumulator`, whose summary of any
split into blocks is that of the whole. So the summary is the whole-pattern
report's, bit for bit (``tests/reporting/test_stream.py``). The one exception: a sample
whose leg IK does not converge from its batched start is solved from the sample
before it (:func:`~gaitfix.kinematics.trajectory.joint_trajectory`); when that
happens to three samples in a row across a window's start, the first of them
starts from the standard posture instead, and its solution may differ within
the IK's tolerance.

With ``plots``, the samples the plots draw are kept as they come
(:class:`~gaitfix.reporting.decimate.PlotSamples`): all of them up to
:data:`~gaitfix.reporting.decimate.PLOT_BUCKETS` samples, else each bucket's
extremes, a bounded number whatever the length.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gaitfix.dynamics.centroidal import PAD, evaluate_stretch
from gaitfix.dynamics.joint_torques import contact_flags, stretch_torques
from gaitfix.dynamics.support import check_soles_on_ground
from gaitfix.kinematics.trajectory import joint_trajectory, still_entries
from gaitfix.numerics.chunks import chunk_bounds
from gaitfix.pattern.gait_pattern import GaitPattern
from gaitfix.reporting.decimate import PlotSamples
from gaitfix.reporting.metrics import DEFAULT_MIN_FORCE, Report, ReportAccumulator
from gaitfix.timing import timed

WINDOW = 4096
"""Rows per window: bounds the memory (the IK's and the dynamics' arrays, ~2 kB a row on Talos)."""


@dataclass(frozen=True)
class StreamedReport:
    """What :func:`stream_report` returns.

    Attributes:
        summary: The report's JSON object (:meth:`ReportAccumulator.summary`).
        plot_pattern: The samples the plots draw (all, or each bucket's extremes), or None without ``plots``.
        plot_report: Their :class:`~gaitfix.reporting.metrics.Report` rows (its summary the whole's), or None.
    """

    summary: dict
    plot_pattern: GaitPattern | None = None
    plot_report: Report | None = None

    @property
    def max_error_mm(self) -> float:
        """Largest equivalent ZMP error norm over the considered samples [mm]."""
        return self.summary["zmp_error"]["max_mm"]


@timed("report")
def stream_report(pattern: GaitPattern, robot, min_force: float = DEFAULT_MIN_FORCE, window: int = WINDOW,
                  plots: bool = False) -> StreamedReport:
    """:func:`~gaitfix.reporting.metrics.report`'s summary of ``pattern``, window by window (module docstring).

    Args:
        pattern: The gait pattern.
        robot: A :class:`~gaitfix.model.robot.Robot`.
        min_force: Considered samples need ``F_z > min_force · m g``.
        window: Rows per window.
        plots: Keep the samples the report's plots draw.

    Raises:
        InputError: ``min_force`` outside [0, 1).
        PatternError, UnreachableError: as :func:`~gaitfix.reporting.metrics.report`.
    """
    ReportAccumulator(robot, min_force)  # --min-force checked before any work
    check_soles_on_ground(robot, pattern)
    lockable = still_entries(robot, pattern)
    result, still = _windows(pattern, robot, min_force, window, plots, lockable)
    if np.array_equal(still & _one_dof(robot), lockable & _one_dof(robot)):
        return result
    # the legs' IK held a joint still over the whole pattern: the whole locks it (its last bits), so again
    return _windows(pattern, robot, min_force, window, plots, still)[0]


def _one_dof(robot) -> np.ndarray:
    """The configuration entries (nq,) bool of the 1-DoF joints after the root (those a model locks)."""
    model = robot.model
    out = np.zeros(model.nq, dtype=bool)
    for joint in range(2, model.njoints):
        if model.nqs[joint] == 1:
            out[model.idx_qs[joint]] = True
    return out


def _windows(pattern: GaitPattern, robot, min_force: float, window: int, plots: bool,
             lockable: np.ndarray) -> tuple[StreamedReport, np.ndarray]:
    """One pass over the windows, locking the ``lockable`` (nq,) entries where a window holds them still;
    the report and the entries (nq,) bool the whole joint trajectory holds still."""
    accumulator = ReportAccumulator(robot, min_force, source=pattern.source)
    n, dt = len(pattern), pattern.dt
    kept = PlotSamples(pattern, robot.config.friction) if plots else None
    first, still = None, None
    for a, b in chunk_bounds(n, window):
        low, high = max(a - PAD, 0), min(b + PAD, n)
        rows = pattern.rows(low, high)
        q = joint_trajectory(robot, rows)
        first = q[0].copy() if first is None else first
        own_still = np.all(q[a - low:b - low] == first, axis=0)
        still = own_still if still is None else still & own_still
        dynamics = evaluate_stretch(robot, q, rows.zmp, dt, a - low, b - low, lockable)
        own = pattern.rows(a, b)
        torques = stretch_torques(robot, q, contact_flags(own), dt, a - low, b - low)
        samples = accumulator.add(own, dynamics, torques=torques)
        if kept is not None:
            kept.add(a, own, dynamics, samples)
    summary = accumulator.summary()
    if kept is None:
        return StreamedReport(summary), still
    return StreamedReport(summary, *kept.result(summary)), still
