"""Long patterns in windows: the whole pipeline a few thousand samples at a time, in bounded memory.

A one-hour pattern at 200 Hz has 720 001 samples; keeping every stage's
pattern and dynamics of all of them takes gigabytes. No stage needs them all:

- the leg IK, the knee compensation and the modified body are per sample;
- the dynamics of sample k need samples k − 1 and k + 1 (central differences);
- the FF and FB loops are causal: sample k needs the models' state before it
  and the inputs at k.

So the input is cut into windows of :data:`WINDOW` rows ``[a, b)``, each run by the
same stages on the rows ``[a − MARGIN, b + MARGIN)``. There, each loop starts
at row ``a`` from the state the previous window reached there, and the rows
before ``a`` of each pass's modification are the previous window's (carried):
every row of ``[a − MARGIN, b]`` is then what the whole-pattern run computes.
Rows near the right edge are not (their derivatives see the window's end), but
each pass spoils only the two rows next to the edge, far fewer than
:data:`MARGIN`. Each window's rows ``[a, b)`` go to the reports (merged) and to
the output as soon as the window is done. The last window is followed by the
rest, run as :func:`~gaitfix.compensation.pipeline.run_with_rest` runs it (a
first rest, then continued over more if the models are not at rest within it:
windows after it, in the same way), and cut where the models are at rest, as
:func:`~gaitfix.compensation.pipeline.compensate` cuts it.

The result equals :func:`~gaitfix.compensation.pipeline.compensate`'s within rounding (tested: the time step of a window
can differ from the whole's in its last bit); ``--refine`` is non-causal and needs
the whole pattern. A divergence reports the stages done up to the end of its window;
one in the rest only (the whole run then reports the input alone) is raised as it is.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

from gaitfix.compensation.identify import identify
from gaitfix.compensation.knee.choice import DECIDE_ROWS
from gaitfix.compensation.local_frame import frame_offset, shifted_pattern, shifted_stages
from gaitfix.compensation.pipeline import ends_at_rest, run_stages, run_with_rest
from gaitfix.compensation.stages import Compensation, diverged_summary, stage_summary
from gaitfix.dynamics.centroidal import Dynamics
from gaitfix.errors import DivergenceError
from gaitfix.numerics.chunks import chunk_bounds
from gaitfix.pattern.gait_pattern import GaitPattern
from gaitfix.reporting.metrics import ReportAccumulator
from gaitfix.timing import timed

WINDOW = 4096
"""Rows per window: bounds the memory (about 10 kB per row and stage)."""
MARGIN = 16
"""Rows computed on each side of a window beyond the rows it keeps (each pass needs two)."""
HEAD_BEYOND = 64
"""Rows ``auto``'s head of the run without the knee stage goes beyond the telescopic output's largest shift
(:func:`head_shift`)."""


@dataclass
class Window:
    """Where a window's rows are, and what it takes from and gives to its neighbours
    (:func:`~gaitfix.compensation.pipeline.run_stages`).

    Attributes:
        start: The window's first own row (row ``a``), in window coordinates: its loops start there.
        snapshot: Row ``b`` in window coordinates, where the next window starts.
        margin: Rows the next window takes before its start.
        carried: Per pass the loop state at ``start`` and the pass's modification of the rows
            before it, from the previous window; None for the first window.
        reports: A divergence is reported as without a window (the whole pattern from row 0,
            ``carried`` None: its ``result`` and ``summary``); else the stages done go with it.
        carry: Filled by the run: the same for the next window.
    """

    start: int
    snapshot: int
    margin: int
    carried: list | None
    reports: bool = False
    carry: list = field(default_factory=list)


@dataclass(frozen=True)
class WindowedCompensation:
    """What :func:`compensate_windows` returns: the reports, not the patterns (they went to ``on_rows``).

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


def _rows(pattern: GaitPattern, start: int, stop: int) -> GaitPattern:
    """Rows ``[start, stop)`` of ``pattern`` followed by rest (copies of its last sample, time running on)."""
    n = len(pattern)
    if stop <= n:
        return pattern.rows(start, stop)  # its file_rows: start + 1 …
    extra = stop - max(start, n)
    columns = {}
    for name, values in pattern.columns.items():
        kept = values[start:n]
        columns[name] = np.concatenate([kept, np.full(extra, values[-1])])
    steps = np.arange(max(start, n) - n + 1, stop - n + 1)
    columns["t"][len(columns["t"]) - extra:] = pattern.t[-1] + steps * pattern.dt
    return GaitPattern(MappingProxyType(columns), pattern.source, np.arange(start + 1, stop + 1))


def _add(accumulators: dict, excursions: dict, robot, source: str, stages: dict, start: int, stop: int) -> None:
    """Rows ``[start, stop)`` of each stage to its report (:class:`ReportAccumulator`) and model excursions."""
    for name, stage in stages.items():
        support = None if stage.support is None else stage.support[start:stop]
        accumulator = accumulators.setdefault(name, ReportAccumulator(robot, source=source))
        accumulator.add(stage.pattern.rows(start, stop), stage.dynamics.rows(start, stop), support)
        motion = stage.modification
        reach = np.array([np.max(np.abs(motion.pendulum[start:stop])), np.max(np.abs(motion.flywheel[start:stop]))])
        excursions[name] = np.maximum(excursions.get(name, reach), reach)


def _run_window(robot, pattern: GaitPattern, models, steps: tuple, low: int, start: int, stop: int,
                snapshot: int, carried: list | None, reports: bool = False) -> tuple[dict, list]:
    """The stages on the rows ``[low, stop)`` of ``pattern`` and its rest, the loops from row ``start``
    on, from ``carried``; returns the stages and what the window from row ``snapshot`` takes
    (``reports``: :attr:`Window.reports`)."""
    frame = Window(start - low, snapshot - low, MARGIN, carried, reports)
    rows = _rows(pattern, low, stop)
    offset = frame_offset(rows)  # each window near the origin (local_frame): what it carries is made of vectors
    stages = run_stages(robot, shifted_pattern(rows, -offset), models, *steps, require_rest=False, window=frame)
    return shifted_stages(stages, offset), frame.carry


def rest_runner(robot, pattern: GaitPattern, models, steps: tuple, low: int, start: int, carried: list | None,
                reports: bool = False) -> Callable:
    """The ``run`` of :func:`~gaitfix.compensation.pipeline.run_with_rest` for the rows of ``pattern`` from
    row ``low`` on, followed by rest, the loops from row ``start`` on from ``carried`` (rows counted from
    ``low``): ``run(stop, snapshot)`` runs them up to row ``stop``; ``run(stop, snapshot, (seam, carry))``
    continues it from ``seam`` with the carry of a run whose snapshot was ``seam`` (a window after it)."""
    def run(stop: int, snapshot: int, after: tuple[int, list] | None = None) -> tuple[dict, list]:
        if after is None:
            return _run_window(robot, pattern, models, steps, low, start, low + stop, low + snapshot, carried,
                               reports)
        seam, carry = after
        return _run_window(robot, pattern, models, steps, low + max(seam - MARGIN, 0), low + seam, low + stop,
                           low + snapshot, carry)

    return run


@timed("pipeline")
def compensate_windows(pattern: GaitPattern, robot, on_rows: Callable[[GaitPattern, Dynamics], None],
                       ff: str = "ff3", fb: bool = True, knee: bool | str = True, models=None,
                       window: int = WINDOW) -> WindowedCompensation:
    """:func:`~gaitfix.compensation.pipeline.compensate` of a long pattern, window by window (module docstring).

    Args:
        pattern: The input gait pattern.
        robot: The :class:`~gaitfix.model.robot.Robot`.
        on_rows: Called with each window's output rows and their detailed-model dynamics, in order.
        ff, fb, knee, models: As :func:`~gaitfix.compensation.pipeline.compensate` (no ``refine``); an
            ``auto`` knee stage is decided as there (:mod:`gaitfix.compensation.knee.choice`): a pattern of
            at most ``DECIDE_ROWS`` rows runs both candidates here, their rows held until one is kept.
        window: Rows per window.

    Raises:
        InputError, DivergenceError: as :func:`~gaitfix.compensation.pipeline.compensate`.
    """
    from gaitfix.compensation.pipeline import check_input, knee_choice, with_knee

    check_input(pattern, robot, ff)
    models = models or identify(robot)
    choice = knee_choice(robot, knee)
    if choice is not None and choice.model is None:  # auto: the candidates' runs decide (knee_choice)
        if len(pattern) > DECIDE_ROWS:  # on its head, as compensate decides; then run with that
            decide_on_head(robot, pattern, models, ff, fb, choice, window)
        else:  # each candidate's rows kept until one is chosen
            rows: dict[bool, list] = {}

            def candidate(option):
                kept = rows.setdefault(bool(option), [])
                return compensate_windows(pattern, robot, lambda *block: kept.append(block), ff, fb, option,
                                          models, window)

            def head(kept) -> tuple | None:  # the telescopic output's rows are those kept
                shifts = [output_shift(block[0]) for block in rows[True]]
                return head_shift(robot, pattern, models, ff, fb,
                                  None if not shifts or any(shift is None for shift in shifts) else np.concatenate(shifts))

            chosen = choice.choose(candidate, head)
            for block in rows[choice.model == "telescopic"]:
                on_rows(*block)
            return chosen
    options = {"knee": choice is not None, "ff": ff, "fb": fb, "refine": False}
    n, dt = len(pattern), pattern.dt
    accumulators: dict[str, ReportAccumulator] = {}
    excursions: dict[str, np.ndarray] = {}
    carried, rest_kept, at_rest = None, 0.0, True
    steps = (ff, fb, False, choice)

    def summaries() -> dict:
        """Each stage's entry of the compensation JSON, from the rows added so far."""
        return {name: stage_summary(acc.summary(), *excursions[name]) for name, acc in accumulators.items()}

    for a, b in chunk_bounds(n, window):
        lo = max(a - MARGIN, 0)
        try:
            if b < n:
                stop = b + MARGIN  # beyond the input: its rest, as the whole run has it
                stages, carried = _run_window(robot, pattern, models, steps, lo, a, stop, b, carried)
                keep = b - lo
            else:  # the last window holds the rest, as long as the models need (as compensate keeps it)
                run = rest_runner(robot, pattern, models, steps, lo, a, carried)
                stages, rest_kept = run_with_rest(run, n - lo, dt, robot)
                at_rest = ends_at_rest(stages, dt)
                keep = len(list(stages.values())[-1].pattern)
        except DivergenceError as error:  # the report covers the stages done, up to this window's end
            _add(accumulators, excursions, robot, pattern.source, getattr(error, "stages", {}), a - lo, b - lo)
            error.summary = diverged_summary(Compensation.summary_of(summaries(), 0.0, {"diverged": True}), error)
            raise
        _add(accumulators, excursions, robot, pattern.source, stages, a - lo, keep)
        final = list(stages.values())[-1]
        on_rows(final.pattern.rows(a - lo, keep), final.dynamics.rows(a - lo, keep))
    return WindowedCompensation(summaries(), rest_kept, with_knee(options, choice),
                                None if choice is None else choice.summary(), at_rest)


def output_shift(pattern: GaitPattern) -> np.ndarray | None:
    """Per sample of a compensated pattern ``|p − p₀|`` [m] (the report's ZMP shift), None for an uncompensated one."""
    if "zmp0_x" not in pattern.columns:
        return None
    return np.linalg.norm(pattern.zmp[:, :2] - pattern.stack("zmp0_x", "zmp0_y"), axis=1)


def head_shift(robot, pattern: GaitPattern, models, ff: str, fb: bool, shift_knee: np.ndarray | None
               ) -> tuple[tuple[float, float], int] | None:
    """``auto``'s head (:meth:`~gaitfix.compensation.knee.choice.KneeChoice.choose`): the output ZMP shift
    ``(max, RMS)`` [mm, unrounded] of the pipeline without the knee stage on the first ``rows`` rows of
    ``pattern``, and ``rows``.

    ``rows`` ends :data:`HEAD_BEYOND` rows after the largest of ``shift_knee`` (the telescopic output's
    per-sample shift [m]), but the run, which goes :data:`MARGIN` rows further as a first window does
    so that every one of those rows is the whole run's (the stages are causal; to rounding), takes at
    most half the pattern: where the head does not decide, the whole run follows. None where nothing
    was compensated or the pattern is too short for a head.
    """
    if shift_knee is None:
        return None
    rows = min(int(np.argmax(shift_knee)) + HEAD_BEYOND, len(pattern) // 2 - MARGIN)
    if rows < 1:
        return None
    stages, _ = _run_window(robot, pattern, models, (ff, fb, False, None), 0, 0, rows + MARGIN, rows, None)
    shift = output_shift(list(stages.values())[-1].pattern.rows(0, rows))
    if shift is None:
        return None
    return (float(np.max(shift)) * 1e3, float(np.sqrt(np.mean(shift * shift))) * 1e3), rows


def decide_on_head(robot, pattern: GaitPattern, models, ff: str, fb: bool, choice, window: int = WINDOW) -> None:
    """Decide an ``auto`` :class:`~gaitfix.compensation.knee.choice.KneeChoice` of a pattern longer than
    :data:`~gaitfix.compensation.knee.choice.DECIDE_ROWS` on its first ``DECIDE_ROWS`` rows: each candidate
    runs them window by window as :func:`compensate_windows` does (no rest: the pattern goes on), its
    reports of those rows."""

    def candidate(option) -> WindowedCompensation:
        accumulators: dict[str, ReportAccumulator] = {}
        excursions: dict[str, np.ndarray] = {}
        carried = None
        for a, b in chunk_bounds(DECIDE_ROWS, window):
            lo = max(a - MARGIN, 0)
            stages, carried = _run_window(robot, pattern, models, (ff, fb, False, option), lo, a, b + MARGIN, b,
                                          carried)
            _add(accumulators, excursions, robot, pattern.source, stages, a - lo, b - lo)
        return WindowedCompensation({name: stage_summary(accumulator.summary(), *excursions[name])
                                     for name, accumulator in accumulators.items()}, 0.0, {})

    choice.choose(candidate)
