"""The compensation of a whole pattern: knee → FF → FB ×2 (→ refine) → rest, one :class:`Compensation`.

:func:`compensate` sets the run up (:func:`~gaitfix.compensation.run.prepare`), decides an ``auto``
knee stage (:mod:`gaitfix.compensation.knee.choice`), runs the stages (:func:`~gaitfix.compensation.run.run_stages`)
on the input followed by rest until the models are back at rest (:func:`~gaitfix.compensation.rest.run_with_rest`),
near the origin (:mod:`~gaitfix.compensation.local_frame`), and returns every stage's pattern, dynamics
and motion. Long patterns run window by window through the same stages (:mod:`gaitfix.compensation.windows`).
"""

from __future__ import annotations

import numpy as np

from gaitfix.compensation import rest
from gaitfix.compensation.heads import decide_on_head, head_shift, output_shift
from gaitfix.compensation.knee.choice import DECIDE_ROWS, KneeChoice
from gaitfix.compensation.local_frame import frame_offset, shifted_compensation, shifted_pattern
from gaitfix.compensation.options import Options
from gaitfix.compensation.run import options_summary, prepare, rest_runner, run_stages, runs_knee
from gaitfix.compensation.stages import Compensation
from gaitfix.compensation.steps import Setup
from gaitfix.errors import DivergenceError
from gaitfix.pattern.gait_pattern import GaitPattern
from gaitfix.timing import timed


@timed("pipeline")
def compensate(pattern: GaitPattern, robot, options: Options | None = None, models=None, **keywords) -> Compensation:
    """Compensate ``pattern`` for the dynamics error of ``robot``'s detailed model.

    Args:
        pattern: The input gait pattern (not already compensated).
        robot: The :class:`~gaitfix.model.robot.Robot`.
        options: The stages to run (:class:`~gaitfix.compensation.options.Options`); default: from
            ``keywords``, those of :meth:`~gaitfix.compensation.options.Options.of` (``ff="ff3"``,
            ``fb=True``, ``refine=False``, ``knee=True``: the robot config's pattern model, or False,
            or one of :data:`~gaitfix.compensation.options.PATTERN_MODELS`).
        models: Compensation models (default: identified from the URDF).

    Raises:
        InputError: a pattern that is already compensated, an unknown option value.
        DivergenceError: a compensation model ran away (exit code 3).
    """
    options = options if options is not None else Options.of(**keywords)
    setup, choice = prepare(pattern, robot, options, models)
    if choice is not None and choice.model is None:  # auto: the candidates' runs decide (knee.choice)
        if len(pattern) > DECIDE_ROWS:  # a long pattern: on its head, then run with that
            decide_on_head(setup, pattern, choice)
        else:
            def head(kept):  # refine is not causal: no head stands for its whole run
                return None if options.refine else head_shift(setup, pattern, output_shift(kept.pattern))

            return choice.choose(lambda option: _compensated(setup, pattern, option or None), head)
    return _compensated(setup, pattern, choice)


def _compensated(setup: Setup, pattern: GaitPattern, choice: KneeChoice | None) -> Compensation:
    """The stages of ``pattern`` and its rest with a decided knee ``choice``, run in the local frame.

    A divergence on the input and its rest is reported on the input as given when the models end at
    rest there (its result is then that run's), else raised with its result moved back.
    """
    offset = frame_offset(pattern)  # the stages run near the origin (local_frame), their results moved back
    local, knee, dt = shifted_pattern(pattern, -offset), runs_knee(choice), pattern.dt
    summary = options_summary(setup.options, choice), None if choice is None else choice.summary()
    tries = (rest.MAX_PAD,) if setup.options.refine else None  # refine is not causal: its rest is always MAX_PAD
    try:
        try:
            stages, padded = rest.run_with_rest(rest_runner(setup, local, knee, 0, 0, None, reports=True),
                                                len(local), dt, setup.robot, tries)
        except DivergenceError:
            short, _ = run_stages(setup, local, knee)
            if rest.ends_at_rest(short, dt):
                return shifted_compensation(Compensation(short, 0.0, *summary), offset)
            raise
    except DivergenceError as error:
        if getattr(error, "result", None) is not None:
            error.result = shifted_compensation(error.result, offset)
        raise
    return shifted_compensation(Compensation(stages, padded, *summary, rest.ends_at_rest(stages, dt)), offset)


def output_pattern(result: Compensation, robot, joints: bool = False) -> GaitPattern:
    """The output pattern, with a ``q_<joint>`` column per actuated joint when ``joints``."""
    return with_joint_columns(result.pattern, robot, result.output.dynamics.q) if joints else result.pattern


def with_joint_columns(pattern: GaitPattern, robot, q: np.ndarray) -> GaitPattern:
    """``pattern`` with a ``q_<joint>`` column per actuated joint from its configurations ``q`` (N, nq)."""
    model = robot.model
    columns = {f"q_{name}": q[:, model.idx_qs[model.getJointId(name)]] for name in robot.actuated_joints}
    return pattern.replaced(**columns)
