"""Long patterns in windows: the whole pipeline a few thousand samples at a time, in bounded memory.

A one-hour pattern at 200 Hz has 720 001 samples; keeping every stage's
pattern and dynamics of all of them takes gigabytes. No stage needs them all:

- the leg IK, the knee compensation and the modified body are per sample;
- the dynamics of sample k need samples k − 1 and k + 1 (central differences);
- the FF and FB loops are causal: sample k needs the models' state before it
  and the inputs at k.

So the input is cut into windows of :data:`WINDOW` rows ``[a, b)``, each run by the
same stages (:func:`~gaitfix.compensation.run.run_stages`) on the rows ``[a − MARGIN, b + MARGIN)``. There, each loop starts
at row ``a`` from the state the previous window reached there, and the rows
before ``a`` of each pass's modification are the previous window's (carried):
every row of ``[a − MARGIN, b]`` is then what the whole-pattern run computes.
Rows near the right edge are not (their derivatives see the window's end), but
each pass spoils only the two rows next to the edge, far fewer than
:data:`~gaitfix.compensation.steps.MARGIN`. Each window's rows ``[a, b)`` go to the reports (merged) and to
the output as soon as the window is done. The last window is followed by the
rest, run as :func:`~gaitfix.compensation.rest.run_with_rest` runs it (a
first rest, then continued over more if the models are not at rest within it:
windows after it, in the same way), and cut where the models are at rest, as
:func:`~gaitfix.compensation.pipeline.compensate` cuts it.

The result equals :func:`~gaitfix.compensation.pipeline.compensate`'s within rounding (a window's
time step is the mean of its own rows); ``--refine`` is non-causal and needs
the whole pattern. A divergence reports the stages done up to the end of its window;
one in the rest only (the whole run then reports the input alone) is raised as it is.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from gaitfix.compensation.heads import WINDOW, decide_on_head, head_shift, output_shift
from gaitfix.compensation.knee.choice import DECIDE_ROWS, KneeChoice
from gaitfix.compensation.options import Options
from gaitfix.compensation.rest import ends_at_rest, run_with_rest
from gaitfix.compensation.run import options_summary, prepare, rest_runner, run_window, runs_knee
from gaitfix.compensation.stages import Compensation, StageReports, WindowedCompensation, diverged_summary
from gaitfix.compensation.steps import MARGIN, Setup
from gaitfix.dynamics.centroidal import Dynamics
from gaitfix.errors import DivergenceError, InputError
from gaitfix.numerics.chunks import chunk_bounds
from gaitfix.pattern.gait_pattern import GaitPattern
from gaitfix.timing import timed

__all__ = ["WINDOW", "WindowedCompensation", "compensate_windows"]

OnRows = Callable[[GaitPattern, Dynamics], None]
"""Called with each window's output rows and their detailed-model dynamics, in order."""


@timed("pipeline")
def compensate_windows(pattern: GaitPattern, robot, on_rows: OnRows, options: Options | None = None, models=None,
                       window: int = WINDOW, **keywords) -> WindowedCompensation:
    """:func:`~gaitfix.compensation.pipeline.compensate` of a long pattern, window by window (module docstring).

    Args:
        pattern: The input gait pattern.
        robot: The :class:`~gaitfix.model.robot.Robot`.
        on_rows: Called with each window's output rows and their detailed-model dynamics, in order.
        options, models, keywords: As :func:`~gaitfix.compensation.pipeline.compensate` (no ``refine``); an
            ``auto`` knee stage is decided as there (:mod:`gaitfix.compensation.knee.choice`): a pattern of
            at most ``DECIDE_ROWS`` rows runs both candidates here, their rows held until one is kept.
        window: Rows per window.

    Raises:
        InputError, DivergenceError: as :func:`~gaitfix.compensation.pipeline.compensate`; InputError
            for ``refine`` (not causal: it needs the whole pattern).
    """
    options = options if options is not None else Options.of(**keywords)
    if options.refine:
        raise InputError("refine is not causal: it needs the whole pattern, not windows (compensate)")
    setup, choice = prepare(pattern, robot, options, models)
    if choice is not None and choice.model is None:  # auto: the candidates' runs decide (knee.choice)
        if len(pattern) > DECIDE_ROWS:  # on its head, as compensate decides; then run with that
            decide_on_head(setup, pattern, choice, window)
        else:  # each candidate's rows kept until one is chosen
            rows: dict[bool, list] = {}

            def candidate(option):
                kept = rows.setdefault(bool(option), [])
                return _windowed(setup, pattern, option or None, lambda *block: kept.append(block), window)

            def head(kept) -> tuple | None:  # the telescopic output's rows are those kept
                shifts = [output_shift(block[0]) for block in rows[True]]
                return head_shift(setup, pattern, None if not shifts or any(shift is None for shift in shifts)
                                  else np.concatenate(shifts))

            chosen = choice.choose(candidate, head)
            for block in rows[choice.model == "telescopic"]:
                on_rows(*block)
            return chosen
    return _windowed(setup, pattern, choice, on_rows, window)


def _windowed(setup: Setup, pattern: GaitPattern, choice: KneeChoice | None, on_rows: OnRows,
              window: int) -> WindowedCompensation:
    """The stages of ``pattern`` window by window with a decided knee ``choice``, the last window with the rest."""
    n, dt, knee = len(pattern), pattern.dt, runs_knee(choice)
    reports = StageReports(setup.robot, pattern.source)
    carried, rest_kept, at_rest = None, 0.0, True
    for a, b in chunk_bounds(n, window):
        lo = max(a - MARGIN, 0)
        try:
            if b < n:  # beyond the window: the pattern's next rows (or its rest), as the whole run has them
                stages, carried = run_window(setup, pattern, knee, lo, a, b + MARGIN, b, carried)
                keep = b - lo
            else:  # the last window holds the rest, as long as the models need (as compensate keeps it)
                run = rest_runner(setup, pattern, knee, lo, a, carried)
                stages, rest_kept = run_with_rest(run, n - lo, dt, setup.robot)
                at_rest = ends_at_rest(stages, dt)
                keep = len(list(stages.values())[-1].pattern)
        except DivergenceError as error:  # the report covers the stages done, up to this window's end
            reports.add(getattr(error, "stages", {}), a - lo, b - lo)
            error.summary = diverged_summary(Compensation.summary_of(reports.summaries(), 0.0, {"diverged": True}),
                                             error)
            raise
        reports.add(stages, a - lo, keep)
        final = list(stages.values())[-1]
        on_rows(final.pattern.rows(a - lo, keep), final.dynamics.rows(a - lo, keep))
    return WindowedCompensation(reports.summaries(), rest_kept, options_summary(setup.options, choice),
                                None if choice is None else choice.summary(), at_rest)
