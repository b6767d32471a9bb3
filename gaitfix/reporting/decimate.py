"""The samples a long report's plots draw: every sample of a short pattern, each bucket's extremes of a long one.

A plot 10 inches wide at 110 dpi has 1100 pixel columns; a 7-hour pattern has 5 million samples.
:class:`PlotSamples` cuts the pattern into at most :data:`PLOT_BUCKETS` buckets of consecutive
samples and keeps, in each, its first and last sample and the samples where each plotted series
(:func:`plotted_series`) is smallest and largest. Drawn in time order, these give the envelope the
whole series draws at that width, peaks included (a line through every sample looks the same), in
memory bounded by the bucket count: at most ``PLOT_BUCKETS · (2 + 2 S)`` samples for S series.
A pattern of up to :data:`PLOT_BUCKETS` samples keeps all of them: its plots are those of the
whole-pattern report.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from gaitfix.dynamics.centroidal import PER_SAMPLE, Dynamics
from gaitfix.pattern.gait_pattern import GaitPattern
from gaitfix.reporting.metrics import BlockSamples, Report

PLOT_BUCKETS = 4000
"""At most this many buckets of samples per plot (about 4 per pixel column of a 10-inch plot)."""


def plotted_series(rows: GaitPattern, dynamics: Dynamics, samples: BlockSamples, mu: float) -> np.ndarray:
    """The series the report's plots draw (:mod:`gaitfix.reporting.plots`), shape (K, S), NaN where not drawn:
    ZMP error x, y [m] (considered samples), |M_xy| [N·m] (in contact), |F_xy| and ``μ F_z`` [N], desired
    ZMP x, y and detailed-model ZMP x, y [m] (considered samples), each joint's ``|τ| / effort``
    (:class:`~gaitfix.reporting.metrics.BlockSamples`), and the input's ZMP x, y (``zmp0_*``)."""
    considered, flight = samples.considered[:, None], rows.in_flight
    series = [
        np.where(considered, dynamics.zmp_error, np.nan),
        np.where(flight, np.nan, np.linalg.norm(dynamics.moment[:, :2], axis=1))[:, None],
        np.linalg.norm(dynamics.force[:, :2], axis=1)[:, None],
        (mu * np.where(flight, 0.0, np.maximum(dynamics.force[:, 2], 0.0)))[:, None],
        rows.zmp[:, :2],
        np.where(considered, samples.real_zmp, np.nan),
        samples.effort_ratio,
    ]
    if "zmp0_x" in rows.columns:
        series.append(rows.stack("zmp0_x", "zmp0_y"))
    return np.concatenate(series, axis=1)


def extremes(series: np.ndarray) -> np.ndarray:
    """Row indices of ``series`` (L, S): the first, the last and each column's smallest and largest
    (first occurrence; NaN skipped, an all-NaN column gives none), sorted, unique."""
    finite = np.isfinite(series)
    rows = [np.array([0, len(series) - 1])]
    some = finite.any(axis=0)
    if some.any():
        columns = series[:, some]
        seen = finite[:, some]
        rows.append(np.where(seen, columns, np.inf).argmin(axis=0))
        rows.append(np.where(seen, columns, -np.inf).argmax(axis=0))
    return np.unique(np.concatenate(rows))


class PlotSamples:
    """The samples of ``pattern`` its report's plots draw, gathered window by window (module docstring).

    Args:
        pattern: The whole pattern (its columns are taken at the kept samples at the end).
        mu: The friction coefficient of the plots' bound ``μ F_z``.
        buckets: At most this many buckets.
    """

    def __init__(self, pattern: GaitPattern, mu: float, buckets: int = PLOT_BUCKETS):
        self.pattern, self.mu = pattern, mu
        self.size = max(1, -(-len(pattern) // buckets))
        self._index: list[np.ndarray] = []
        self._dynamics: list[Dynamics] = []
        self._samples: list[BlockSamples] = []

    def add(self, start: int, rows: GaitPattern, dynamics: Dynamics, samples: BlockSamples) -> None:
        """Keep the plotted samples of the block of ``rows`` (from sample ``start``), its dynamics and its
        :meth:`~gaitfix.reporting.metrics.ReportAccumulator.add` samples."""
        picked = self._picked(start, rows, dynamics, samples)
        self._index.append(start + picked)
        self._dynamics.append(replace(dynamics, **{name: getattr(dynamics, name)[picked] for name in PER_SAMPLE}))
        self._samples.append(BlockSamples(*(getattr(samples, name)[picked] for name in
                                            ("considered", "real_zmp", "desired_margin", "real_margin", "effort_ratio"))))

    def _picked(self, start: int, rows: GaitPattern, dynamics: Dynamics, samples: BlockSamples) -> np.ndarray:
        """Indices in the block of the samples kept: all, or each bucket's :func:`extremes`."""
        n = len(rows)
        if self.size == 1:
            return np.arange(n)
        series = plotted_series(rows, dynamics, samples, self.mu)
        bucket = (start + np.arange(n)) // self.size
        cuts = np.flatnonzero(np.diff(bucket)) + 1
        bounds = zip(np.concatenate([[0], cuts]), np.concatenate([cuts, [n]]))
        return np.concatenate([a + extremes(series[a:b]) for a, b in bounds])

    def result(self, summary: dict) -> tuple[GaitPattern, Report]:
        """The kept samples of the pattern and their :class:`~gaitfix.reporting.metrics.Report` (of ``summary``)."""
        index = np.concatenate(self._index)
        first = self._dynamics[0]
        dynamics = replace(first, **{name: np.concatenate([getattr(d, name) for d in self._dynamics])
                                     for name in PER_SAMPLE})
        joined = {name: np.concatenate([getattr(s, name) for s in self._samples])
                  for name in ("considered", "real_zmp", "desired_margin", "real_margin", "effort_ratio")}
        return self.pattern.take(index), Report(summary, dynamics, **joined)
