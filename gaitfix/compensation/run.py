"""One run of the stages on rows of a pattern, and the setup that whole and windowed runs share.

::

    input ──knee──▶ knee-compensated ──FF (FF-1/2/3)──▶ FF-modified ──FB ×2──▶ FB-modified ──refine…──▶ output

:func:`prepare` checks the pattern and the options once (:class:`~gaitfix.compensation.steps.Setup`);
:func:`run_stages` runs the steps (:mod:`~gaitfix.compensation.steps`) on some rows, each returning
the :class:`~gaitfix.compensation.stages.Stage` whose report is its row in the before/after table.
FB feeds the FF-modified pattern, including the pendulum and flywheel motion, to the detailed model
and runs the same loop (FF-3's limiter) on what is left, ``M_err = M_full(modified) − M_mdfd``, with a
second pendulum and flywheel; it declares ``M_mdfd + ΔM_stab``. The moment at sample k needs the
acceleration at k, hence sample k+1: the loop works on a *linearisation of the detailed model around
the FF pattern* — ``M_full`` of the FF pattern is evaluated in one offline pass (central differences,
sample k+1 known), and the effect of the FB's own motion is predicted by the pendulum and flywheel
models, integrated on the same central-difference grid. ``refine`` repeats the FB pass on the new
residual (non-causal).

The loop passes are causal, so a run may start at any row from the state a previous run reached
there (a :class:`Window` and its :class:`~gaitfix.compensation.steps.Carry` per pass): the rest after
the input (:mod:`~gaitfix.compensation.rest`) and long patterns (:mod:`~gaitfix.compensation.windows`)
run that way.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from gaitfix.compensation.apply import Modification, apply_modification
from gaitfix.compensation.identify import identify
from gaitfix.compensation.input_stage import input_stage
from gaitfix.compensation.knee.choice import KneeChoice
from gaitfix.compensation.local_frame import frame_offset, shifted_pattern, shifted_stages
from gaitfix.compensation.options import Options
from gaitfix.compensation.stages import Compensation, Stage, diverged_summary
from gaitfix.compensation.steps import MARGIN, Basis, Carry, Progress, Setup, Start, knee_step, loop_step, refine_steps
from gaitfix.dynamics.support import check_soles_on_ground
from gaitfix.errors import DivergenceError, InputError
from gaitfix.pattern.gait_pattern import GaitPattern
from gaitfix.timing import section

__all__ = ["MARGIN", "Window", "prepare", "run_stages", "run_window", "rest_runner"]


def prepare(pattern: GaitPattern, robot, options: Options, models=None) -> tuple[Setup, KneeChoice | None]:
    """The setup of a compensation of ``pattern`` (``models`` default: identified from the URDF) and its
    knee stage's :class:`~gaitfix.compensation.knee.choice.KneeChoice` (None without the stage; ``auto``
    still to be decided).

    Raises:
        InputError: a pattern already compensated. PatternError: soles off the ground.
    """
    with section("stage.setup"):
        if "zmp0_x" in pattern.columns:
            raise InputError(
                f"{pattern.source}: already compensated (it has zmp0_x); compensate the original pattern instead"
            )
        check_soles_on_ground(robot, pattern)
        setup = Setup(robot, models or identify(robot), options)
    if not options.knee:
        return setup, None
    return setup, KneeChoice(options.pattern_model or robot.config.compensation.pattern_model)


def options_summary(options: Options, choice: KneeChoice | None) -> dict:
    """The compensation JSON's ``options``: with the knee stage, its declared model and the reference it used."""
    summary = options.summary(choice is not None)
    if choice is None:
        return summary
    return {**summary, "pattern_model": choice.declared, "knee_reference": choice.summary()["reference"]}


def runs_knee(choice: KneeChoice | None) -> bool:
    """Whether the knee stage compensates anything for a decided ``choice`` (the telescopic reference)."""
    return choice is not None and choice.model == "telescopic"


@dataclass(frozen=True)
class Window:
    """Where a run's loops start in the rows it is given (:func:`run_stages`).

    Attributes:
        start: The first row the loops compute; the rows before it are the carried ones.
        snapshot: The row before which each loop's state is handed on (the next window's ``start``).
        carried: Per loop pass the previous window's :class:`~gaitfix.compensation.steps.Carry`; None from rest.
    """

    start: int
    snapshot: int
    carried: tuple[Carry, ...] | None = None

    def of_pass(self, index: int) -> Start:
        """The :class:`~gaitfix.compensation.steps.Start` of loop pass ``index``."""
        return Start(self.start, self.snapshot, None if self.carried is None else self.carried[index])


def run_stages(setup: Setup, pattern: GaitPattern, knee: bool, window: Window | None = None,
               reports: bool = True) -> tuple[dict[str, Stage], tuple[Carry | None, ...]]:
    """The stages of ``pattern``'s rows: input, knee (if ``knee``), FF, FB ×2, refine (as the options say).

    Returns the stages (name to :class:`Stage`, in order) and per loop pass what the next window takes
    (None entries without ``window``).

    Raises:
        DivergenceError: with ``reports``, its ``result`` (the stages done and the diverging stage's
            output up to the time it diverged) and ``summary`` (their report JSON); else its ``stages``.
    """
    robot, options = setup.robot, setup.options
    with section("stage.input"):
        first = input_stage(robot, pattern, setup.config.margin)  # shared by auto's candidates (input_stage.shared)
        still = np.zeros((len(pattern), 2))
        stages = {"input": Stage(pattern, first.dynamics, Modification(still, still, still, still), robot,
                                 first.support)}
    progress = Progress(stages["input"], first.dynamics)
    if knee:  # FF and FB then work on the knee-compensated pattern
        with section("stage.knee"):
            progress = knee_step(setup, stages["input"])
            stages["knee"] = progress.stage
    passes = options.loop_passes()
    prepared = first.prepared if passes or options.refine else None  # once for all passes
    basis = Basis(progress.stage.pattern, first.support, first.polygons, prepared, progress.about_input.com[:, 2])
    carry = []
    try:
        for index, (name, variant) in enumerate(passes):
            with section(f"stage.{name}"):
                start = None if window is None else window.of_pass(index)
                follow = index + 1 < len(passes) or options.refine
                progress, carried = loop_step(setup, basis, progress, name, variant, start, follow)
            stages[name] = progress.stage
            carry.append(carried)
        if options.refine:
            with section("stage.refine"):
                refined = refine_steps(setup, basis, progress)
            if refined is not None:
                stages["refine"] = refined
    except DivergenceError as error:
        if not reports:  # the windows' runner reports it, with the stages done
            error.stages = stages
            raise
        error.result = _diverged(setup, basis.pattern, stages, error)
        error.summary = diverged_summary(error.result.summary(), error)
        raise
    return stages, tuple(carry)


def _diverged(setup: Setup, pattern: GaitPattern, stages: dict, error: DivergenceError) -> Compensation:
    """The stages done, plus the diverging stage's output up to the time it diverged."""
    stages = dict(stages)
    partial = getattr(error, "partial", None)
    if partial is not None:
        k = len(partial.pendulum)
        head = pattern.head(k)
        before = list(stages.values())[-1].modification
        motion = Modification(before.pendulum[:k] + partial.pendulum, before.flywheel[:k] + partial.flywheel,
                              partial.moment, partial.force)
        modified, dynamics, _ = apply_modification(setup.robot, head, motion, setup.models)
        stages[error.stage] = Stage(modified, dynamics, motion, setup.robot)
    return Compensation(stages, 0.0, {"diverged": True})


def window_rows(pattern: GaitPattern, start: int, stop: int) -> GaitPattern:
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


def run_window(setup: Setup, pattern: GaitPattern, knee: bool, low: int, start: int, stop: int, snapshot: int,
               carried: tuple | None, reports: bool = False) -> tuple[dict, tuple]:
    """The stages on the rows ``[low, stop)`` of ``pattern`` and its rest, the loops from row ``start``
    on, from ``carried``; returns the stages and what the window from row ``snapshot`` takes
    (``reports``: as :func:`run_stages`'s)."""
    rows = window_rows(pattern, low, stop)
    offset = frame_offset(rows)  # each window near the origin (local_frame): what it carries is made of vectors
    stages, carry = run_stages(setup, shifted_pattern(rows, -offset), knee, Window(start - low, snapshot - low, carried),
                               reports)
    return shifted_stages(stages, offset), carry


def rest_runner(setup: Setup, pattern: GaitPattern, knee: bool, low: int, start: int, carried: tuple | None,
                reports: bool = False) -> Callable:
    """The ``run`` of :func:`~gaitfix.compensation.rest.run_with_rest` for the rows of ``pattern`` from
    row ``low`` on, followed by rest, the loops from row ``start`` on from ``carried`` (rows counted from
    ``low``): ``run(stop, snapshot)`` runs them up to row ``stop``; ``run(stop, snapshot, (seam, carry))``
    continues it from ``seam`` with the carry of a run whose snapshot was ``seam`` (a window after it)."""
    def run(stop: int, snapshot: int, after: tuple[int, tuple] | None = None) -> tuple[dict, tuple]:
        if after is None:
            return run_window(setup, pattern, knee, low, start, low + stop, low + snapshot, carried, reports)
        seam, carry = after
        return run_window(setup, pattern, knee, low + max(seam - MARGIN, 0), low + seam, low + stop,
                          low + snapshot, carry)

    return run
