"""What the knee stage compensates: the pattern's approximate model, declared or found (:mod:`gaitfix.compensation.knee.stage`).

The knee stage holds the detailed model to the telescopic model (Takenaka 2009, Fig. 12b), which
stands for the legs of the approximate model that made the pattern. That is right only for some
patterns, so the pattern's approximate model is declared (``gaitfix compensate --pattern-model``,
else the robot config's ``[compensation] pattern_model``, else ``auto``):

- ``telescopic``: the pattern's model had legs whose masses move on the hip–ankle lines (the
  paper's multi-mass models); the knee stage always runs (Eq. 15/16).
- ``whole-body``: the pattern's body came from a whole-body IK of the detailed model (its CoM
  exact, e.g. PlaCo's ``WalkPatternGenerator`` with its IK): nothing is left that a model without
  knees missed, and the stage passes the pattern through (as ``--knee off``).
- ``auto`` (default): a cart-table/LIPM pattern (a point mass on the body or the CoM) had massless
  legs. Whether the telescopic legs are nearer the detailed model's than massless ones depends on
  the robot (how heavy its legs are against the body that moves to compensate them) and is
  measured: the pipeline runs with the telescopic knee stage and without it, and keeps the
  telescopic run when (:func:`keeps_telescopic`)

      E_knee ≤ E_input  (max and RMS ZMP error)   and   S_knee ≤ S_off  (max ZMP shift),

  ``E`` of the detailed model over the samples the report considers (input, and knee stage alone),
  ``S`` of the two runs' outputs; or when only the run without it diverges. Else the run without
  the knee stage is the result (both diverge: the telescopic run's divergence is raised). So the
  default's knee stage never raises the error, and its output's largest shift is never above
  ``--knee off``'s. The RMS shift is not compared: it can rise where the max shift falls and the
  knee stage still be the better output (G1's walk, docs/performance.md). The error alone does not decide: the knee stage can lower the
  error and raise the output's largest shift (PlaCo's CoM walks, README "Which knee reference"), so
  both runs are needed, but not always whole: the telescopic run goes first; when its error passes,
  the run without the knee stage runs on a head of the pattern up to just after the telescopic
  output's largest shift, at most half the pattern (the stages are causal: those rows are the whole run's,
  :func:`~gaitfix.compensation.heads.head_shift`), and if it already shifts further there (by the
  report's rounding unit) the telescopic run is kept without the rest; else it runs whole. The two
  share their input stage (:mod:`~gaitfix.compensation.input_stage`), and of the run not kept only
  the output's report is computed. A pattern longer than :data:`DECIDE_ROWS` is
  decided on its first :data:`DECIDE_ROWS` rows (both candidates run on them as a first window runs
  them, :func:`~gaitfix.compensation.heads.decide_on_head`), then run once with that.

Holding the detailed CoM exactly on a point-mass pattern's mass (Eq. 15 about ``body − Rz(ψ) d``,
:mod:`gaitfix.kinematics.com_input`) is no reference: it moves the body against the swinging legs, high
above them, which raises the ZMP error (docs/performance.md; README, "Which knee reference").
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace

from gaitfix.compensation.input_stage import shared
from gaitfix.compensation.options import PATTERN_MODELS
from gaitfix.errors import DivergenceError, InputError

SHIFT_UNIT_MM = 1e-4
"""[mm] The report's rounding of a shift (:func:`~gaitfix.reporting.sections.mm`): a head's largest shift this much
above the telescopic output's rounded one keeps the whole run's rounded one at least as large."""
DECIDE_ROWS = 4096
"""``auto`` decides on at most this many first rows of a pattern (the windows' size, 20 s at 200 Hz)."""


@dataclass
class KneeChoice:
    """The knee stage's reference for one pattern: declared, then (``auto``) decided by :meth:`choose`.

    Attributes:
        declared: One of :data:`PATTERN_MODELS`.
        model: ``"telescopic"`` or ``"whole-body"``; for ``auto`` None until decided.
        measured: For a decided ``auto``, what it decided on (:meth:`summary`'s ``auto`` entry).
    """

    declared: str = "auto"
    model: str | None = None
    measured: dict | None = None

    def __post_init__(self):
        if self.declared not in PATTERN_MODELS:

            raise InputError(f"pattern model {self.declared!r} is not one; valid: {', '.join(PATTERN_MODELS)}")
        if self.declared != "auto":
            self.model = self.declared

    def choose(self, run: Callable, head: Callable | None = None):
        """``auto``: ``run(knee)`` (a compensation of the pattern with ``knee`` = a telescopic
        :class:`KneeChoice`, then False) for both candidates, the kept one (module docstring) returned
        with this choice in its options and ``knee`` entry.

        ``head(kept)``, if given, is a cheap sufficient test run between the two: for the telescopic
        result ``kept``, the output ZMP shift ``(max, RMS)`` [mm, unrounded] and the rows of a head of
        the pattern that the run without the knee stage computes as its whole run does (the stages are
        causal), or None. When the telescopic run's error passes and that head's largest shift is at
        least the telescopic output's plus the report's rounding unit (:data:`SHIFT_UNIT_MM`), the run
        without the knee stage shifts at least as far over the whole pattern: the telescopic run is
        kept without it (its ``auto`` entry then has the head's shift and ``shift_off_rows``).

        Raises:
            DivergenceError: both runs diverged (the telescopic one's).
        """
        results = {}
        with shared():  # both run the same rows: their input stage once
            for name, option in (("telescopic", KneeChoice("telescopic")), ("whole-body", False)):
                try:
                    results[name] = run(option)
                except DivergenceError as error:
                    results[name] = error
                if name == "telescopic" and head is not None and self._proved_by_head(results[name], head):
                    break
        knee, off = results["telescopic"], results.get("whole-body")
        if off is None:  # decided by the head (self.measured set)
            pass
        elif isinstance(knee, DivergenceError) and isinstance(off, DivergenceError):
            self.model = "telescopic"
            raise knee
        elif isinstance(knee, DivergenceError) or isinstance(off, DivergenceError):
            self.model = "whole-body" if isinstance(knee, DivergenceError) else "telescopic"
            self.measured = {"diverged": "telescopic" if self.model == "whole-body" else "off"}
        else:
            errors = [_pair(_report(knee, stage)["zmp_error"]) for stage in ("input", "knee")]
            shifts = [_pair(_report(result)["zmp_shift"]) for result in (knee, off)]
            self.model = "telescopic" if keeps_telescopic(*errors, *shifts) else "whole-body"
            self.measured = {"input_mm": errors[0], "knee_mm": errors[1], "shift_knee_mm": shifts[0],
                             "shift_off_mm": shifts[1]}
        kept = results[self.model]
        options = {**kept.options, "knee": True, "pattern_model": self.declared,
                   "knee_reference": self.summary()["reference"]}
        return replace(kept, options=options, knee=self.summary())

    def _proved_by_head(self, knee, head: Callable) -> bool:
        """Whether ``head`` proves the telescopic result ``knee`` kept (:meth:`choose`); if so, decided."""
        if isinstance(knee, DivergenceError):
            return False
        errors = [_pair(_report(knee, stage)["zmp_error"]) for stage in ("input", "knee")]
        shift = _pair(_report(knee)["zmp_shift"])
        if not keeps_telescopic(*errors, shift, (math.inf, math.inf)):
            return False  # the run without the knee stage is the result: it runs
        try:
            bound = head(knee)
        except DivergenceError:  # the whole run says so
            return False
        if bound is None or not bound[0][0] >= shift[0] + SHIFT_UNIT_MM:
            return False
        self.model = "telescopic"
        self.measured = {"input_mm": errors[0], "knee_mm": errors[1], "shift_knee_mm": shift,
                         "shift_off_mm": [round(value, 4) for value in bound[0]], "shift_off_rows": bound[1]}
        return True

    def summary(self) -> dict:
        """The compensation JSON's ``knee`` entry: the declared model, the reference used (``telescopic``,
        or ``none``: the pattern passed through) and, for ``auto``, what it decided on ([max, RMS] mm)."""
        entry = {"pattern_model": self.declared, "reference": "telescopic" if self.model == "telescopic" else "none"}
        return entry if self.measured is None else {**entry, "auto": self.measured}


def _report(result, stage: str | None = None) -> dict:
    """A candidate's report JSON of ``stage`` (None: its output), without computing the other stages' reports
    (a :class:`~gaitfix.compensation.stages.Compensation` computes each when asked; a windowed result has them)."""
    entry = result.stages[stage if stage is not None else list(result.stages)[-1]]
    return entry if isinstance(entry, dict) else entry.report.summary


def _pair(entry: dict) -> list[float]:
    return [entry["max_mm"], entry["rms_mm"]]


def keeps_telescopic(input_error, knee_error, knee_shift, off_shift) -> bool:
    """Whether ``auto`` keeps the telescopic knee stage: its ZMP error ``(max, RMS)`` [mm] is not larger
    than the input's in either, and its output's largest ZMP shift [mm] (``knee_shift[0]``) not larger
    than that of the run without it (the RMS shifts are reported, not compared: module docstring)."""
    return knee_error[0] <= input_error[0] and knee_error[1] <= input_error[1] and knee_shift[0] <= off_shift[0]

