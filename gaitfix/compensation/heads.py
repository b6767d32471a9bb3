"""Runs on a head of the pattern, where an ``auto`` knee choice (:mod:`gaitfix.compensation.knee.choice`) decides.

The stages are causal: their rows ``[0, r)`` of a run on the first ``r + MARGIN`` rows (as a first
window runs them, no rest: the pattern goes on) are those of the whole run, to rounding. So

- :func:`head_shift` measures the run without the knee stage on a head up to just after the telescopic
  output's largest ZMP shift: when it already shifts further there, the whole run cannot shift less;
- :func:`decide_on_head` decides a pattern longer than :data:`~gaitfix.compensation.knee.choice.DECIDE_ROWS`
  on its first ``DECIDE_ROWS`` rows, both candidates run window by window on them.

Heads run the causal stages only (no ``refine``).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from gaitfix.compensation.knee.choice import DECIDE_ROWS, KneeChoice
from gaitfix.compensation.run import run_window
from gaitfix.compensation.stages import StageReports, WindowedCompensation
from gaitfix.compensation.steps import MARGIN, Setup
from gaitfix.numerics.chunks import chunk_bounds
from gaitfix.pattern.gait_pattern import GaitPattern

WINDOW = 4096
"""Rows per window: bounds the memory (about 10 kB per row and stage)."""
HEAD_BEYOND = 64
"""Rows ``auto``'s head of the run without the knee stage goes beyond the telescopic output's largest shift
(:func:`head_shift`)."""


def causal(setup: Setup) -> Setup:
    """``setup`` without ``refine`` (a head or a window runs the causal stages only)."""
    return setup if not setup.options.refine else replace(setup, options=replace(setup.options, refine=False))


def output_shift(pattern: GaitPattern) -> np.ndarray | None:
    """Per sample of a compensated pattern ``|p − p₀|`` [m] (the report's ZMP shift), None for an uncompensated one."""
    if "zmp0_x" not in pattern.columns:
        return None
    return np.linalg.norm(pattern.zmp[:, :2] - pattern.stack("zmp0_x", "zmp0_y"), axis=1)


def head_shift(setup: Setup, pattern: GaitPattern, shift_knee: np.ndarray | None
               ) -> tuple[tuple[float, float], int] | None:
    """``auto``'s head (:meth:`~gaitfix.compensation.knee.choice.KneeChoice.choose`): the output ZMP shift
    ``(max, RMS)`` [mm, unrounded] of the stages without the knee stage on the first ``rows`` rows of
    ``pattern``, and ``rows``.

    ``rows`` ends :data:`HEAD_BEYOND` rows after the largest of ``shift_knee`` (the telescopic output's
    per-sample shift [m]), but the run, which goes :data:`~gaitfix.compensation.steps.MARGIN` rows
    further as a first window does, takes at most half the pattern: where the head does not decide, the
    whole run follows. None where nothing was compensated or the pattern is too short for a head.
    """
    if shift_knee is None:
        return None
    rows = min(int(np.argmax(shift_knee)) + HEAD_BEYOND, len(pattern) // 2 - MARGIN)
    if rows < 1:
        return None
    stages, _ = run_window(causal(setup), pattern, False, 0, 0, rows + MARGIN, rows, None)
    shift = output_shift(list(stages.values())[-1].pattern.rows(0, rows))
    if shift is None:
        return None
    return (float(np.max(shift)) * 1e3, float(np.sqrt(np.mean(shift * shift))) * 1e3), rows


def decide_on_head(setup: Setup, pattern: GaitPattern, choice: KneeChoice, window: int = WINDOW) -> None:
    """Decide an ``auto`` ``choice`` of a pattern longer than :data:`~gaitfix.compensation.knee.choice.DECIDE_ROWS`
    on its first ``DECIDE_ROWS`` rows: each candidate runs them window by window (no rest: the pattern
    goes on), its reports of those rows."""
    setup = causal(setup)

    def candidate(option) -> WindowedCompensation:
        reports = StageReports(setup.robot, pattern.source)
        carried = None
        for a, b in chunk_bounds(DECIDE_ROWS, window):
            lo = max(a - MARGIN, 0)
            stages, carried = run_window(setup, pattern, option is not False, lo, a, b + MARGIN, b, carried)
            reports.add(stages, a - lo, b - lo)
        return WindowedCompensation(reports.summaries(), 0.0, {})

    choice.choose(candidate)
