"""The compensation pipeline: FF, then FB (then, if asked, refine), each a measured stage.

::

    input ──knee──▶ knee-compensated ──FF (FF-1/2/3)──▶ FF-modified ──FB──▶ FB-modified ──refine…──▶ output

Every stage returns a modified pattern; its report (``gaitfix report`` of
that pattern) is the stage's row in the before/after table. FB feeds the
FF-modified pattern, including the pendulum and flywheel motion, to the
detailed model and runs the same loop (FF-3's limiter) on what is left,
``M_err = M_full(modified) − M_mdfd``, with a second pendulum and flywheel;
it declares ``M_mdfd + ΔM_stab``. The moment at sample k needs the
acceleration at k, hence sample k+1: the loop works on a *linearisation of
the detailed model around the FF pattern* — ``M_full`` of the FF pattern is
evaluated in one offline pass (central differences, sample k+1 known), and
the effect of the FB's own motion is predicted by the pendulum and flywheel
models, integrated on the same central-difference grid. ``refine`` repeats
the FB pass on the new residual.

The output starts and ends at rest: the pipeline runs on the input followed
by rest (copies of its last sample; 3 s, and if the models are not back at
rest within that, the same run continued over more rest up to :data:`MAX_PAD`:
:data:`REST_TRIES`), and the output keeps the rest after which every model
state and rate is back near zero (none if they already are at the input's end);
:attr:`~gaitfix.compensation.stages.Compensation.padded_s` says how much. Long patterns run
window by window through the same stages (:mod:`gaitfix.compensation.windows`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from gaitfix.compensation.apply import HeightHold, Modification, apply_modification, declared_zmp
from gaitfix.compensation.identify import identify
from gaitfix.compensation.input_stage import input_stage
from gaitfix.compensation.knee.choice import DECIDE_ROWS, KneeChoice
from gaitfix.compensation.knee.stage import compensate_knee
from gaitfix.compensation.local_frame import frame_offset, shifted_compensation, shifted_pattern
from gaitfix.compensation.loop.feedforward import VARIANTS, LoopInputs, run_loop
from gaitfix.compensation.planes import moments_to_planes, world_to_heading
from gaitfix.compensation.refine import refine_step
from gaitfix.compensation.stages import Compensation, Stage, diverged_summary
from gaitfix.dynamics.centroidal import Dynamics, evaluate, evaluate_blocks
from gaitfix.dynamics.support import check_soles_on_ground
from gaitfix.errors import DivergenceError, InputError
from gaitfix.kinematics.trajectory import configurations
from gaitfix.pattern.gait_pattern import GaitPattern
from gaitfix.reporting.metrics import Report
from gaitfix.timing import section, timed

if TYPE_CHECKING:
    from gaitfix.compensation.windows import Window

REST_DISPLACEMENT = 1e-4
"""[m, rad] Model states this close to 0 at the last sample count as at rest."""
REST_RATE = 1e-5
"""[m/s, rad/s] Model rates this close to 0 at the last sample count as at rest."""
PAD_RESOLUTION = 0.5
"""[s] Rest is added in multiples of this."""
MAX_PAD = 6.0
"""[s] At most this much rest is added."""
REST_TRIES = (3.0, MAX_PAD)
"""[s] Rest the pipeline reaches, in turn, until the models come to rest within one (:func:`run_with_rest`):
the first by a run from the start, each next one by continuing that run over more rest (a continuation's
cost is mostly fixed, so one goes straight to :data:`MAX_PAD`: README, "Less rest"). Most patterns need
about 3 s (the stabilisers' slowest pole, the PID's integral one, is at 1.5 rad/s)."""
BEYOND = 4
"""Samples run beyond a try's rest, so that the samples kept see real rest after them, not the run's end:
the last samples' velocities and momentum rates (central differences) see it, and the passes carry
that a sample further (on the sample walk 3 are enough for the output of a 6 s run; a run's mean
time step, and with it the output's last bits, also depends on its length). A continuation goes on
from :data:`~gaitfix.compensation.windows.MARGIN` samples before the try's end, which the run's end
does not reach."""
REFINE_TOLERANCE_MM = 0.5
"""Refine stops when the max ZMP error is below this [mm]."""
MAX_REFINE_PASSES = 8
FB_PASSES = 2
"""FB runs its linearised loop this many times, each on the residual of the previous one."""


def _loop_inputs(robot, pattern, dynamics: Dynamics, declared: np.ndarray, polygons, prepared, mu: float) -> LoopInputs:
    """Loop inputs cancelling ``M_full − declared`` of ``dynamics`` (taken about the input's desired ZMP), with
    the heading ``polygons`` and their :func:`~gaitfix.compensation.loop.feedforward.prepare_loop_polygons`."""
    yaw = pattern.body_rpy[:, 2]
    full = moments_to_planes(dynamics.moment, yaw)
    return LoopInputs(
        t=pattern.t,
        fz=dynamics.force[:, 2],
        force=world_to_heading(dynamics.force[:, :2], yaw),
        moment_error=full - declared,
        moment_base=declared,
        zmp=world_to_heading(pattern.zmp[:, :2], yaw),
        polygons=polygons,
        mass=dynamics.mass,
        friction=mu,
        prepared=prepared,
    )


def ends_at_rest(stages: dict, dt: float) -> bool:
    """Whether the models are at rest at the end of the last of ``stages`` (name to
    :class:`~gaitfix.compensation.stages.Stage`, as :func:`run_with_rest` cut them)."""
    return _at_rest(list(stages.values())[-1].modification, dt)


def _at_rest(modification: Modification, dt: float) -> bool:
    """Whether the total pendulum and flywheel states and rates are back near zero at the last sample."""
    states = np.concatenate([modification.pendulum[-2:], modification.flywheel[-2:]], axis=1)
    rates = (states[-1] - states[-2]) / dt
    return bool(np.all(np.abs(states[-1]) < REST_DISPLACEMENT) and np.all(np.abs(rates) < REST_RATE))


@timed("pipeline")
def compensate(
    pattern: GaitPattern,
    robot,
    ff: str = "ff3",
    fb: bool = True,
    refine: bool = False,
    knee: bool | str = True,
    models=None,
) -> Compensation:
    """Compensate ``pattern`` for the dynamics error of ``robot``'s detailed model.

    Args:
        pattern: The input gait pattern (not already compensated).
        robot: The :class:`~gaitfix.model.robot.Robot`.
        ff: ``"ff1"``, ``"ff2"``, ``"ff3"`` (default, the paper's) or ``"off"``.
        fb: Run the FB stage after FF.
        refine: Repeat the FB pass on the residual until the max error is
            below 0.5 mm or stops improving (offline only; off by default).
        knee: Run the knee bending compensation (Takenaka 2009, Sec. V) before FF: False, or the
            pattern's approximate model (:data:`~gaitfix.compensation.options.PATTERN_MODELS`;
            True: the robot config's ``[compensation] pattern_model``, by default ``auto``).
        models: Compensation models (default: identified from the URDF).

    Raises:
        InputError: a pattern that is already compensated, an unknown variant.
        DivergenceError: a compensation model ran away (exit code 3).
    """
    with section("stage.setup"):
        check_input(pattern, robot, ff)
        models = models or identify(robot)
    choice = knee_choice(robot, knee)
    if choice is not None and choice.model is None:  # auto: the candidates' runs decide (knee_choice)
        from gaitfix.compensation.windows import decide_on_head, head_shift, output_shift

        if len(pattern) <= DECIDE_ROWS:
            def head(kept):  # refine is not causal: no head stands for its whole run
                return None if refine else head_shift(robot, pattern, models, ff, fb, output_shift(kept.pattern))

            return choice.choose(lambda option: compensate(pattern, robot, ff, fb, refine, option, models), head)

        decide_on_head(robot, pattern, models, ff, fb, choice)  # a long pattern: on its head, then run with that
    offset = frame_offset(pattern)  # the stages run near the origin (local_frame), their results moved back
    pattern = shifted_pattern(pattern, -offset)
    options = {"knee": choice is not None, "ff": ff, "fb": fb, "refine": refine}
    steps = (ff, fb, refine, choice)
    tries = (MAX_PAD,) if refine else REST_TRIES  # refine is not causal: its rest is always MAX_PAD
    from gaitfix.compensation.windows import rest_runner

    run = rest_runner(robot, pattern, models, steps, 0, 0, None, reports=True)
    try:
        try:
            result, padded = run_with_rest(run, len(pattern), pattern.dt, robot, tries)
        except DivergenceError:
            # report the divergence on the input as given (its reports then cover the input, not the rest)
            short = run_stages(robot, pattern, models, *steps)
            if short is not None:
                return shifted_compensation(
                    Compensation(short, 0.0, with_knee(options, choice), _knee_summary(choice)), offset)
            raise
    except DivergenceError as error:
        if getattr(error, "result", None) is not None:
            error.result = shifted_compensation(error.result, offset)
        raise
    at_rest = ends_at_rest(result, pattern.dt)
    return shifted_compensation(
        Compensation(result, padded, with_knee(options, choice), _knee_summary(choice), at_rest), offset)


def knee_choice(robot, knee: "bool | str | KneeChoice") -> "KneeChoice | None":
    """The knee stage's :class:`~gaitfix.compensation.knee.choice.KneeChoice` of a ``knee`` argument
    (:func:`compensate`), None without the stage."""
    if knee is False or knee == "off":
        return None
    if isinstance(knee, KneeChoice):
        return knee
    return KneeChoice(robot.config.compensation.pattern_model if knee is True else knee)


def with_knee(options: dict, choice: "KneeChoice | None") -> dict:
    """``options`` with the knee stage's declared model and the reference it used, when it ran."""
    if choice is None:
        return options
    return {**options, "pattern_model": choice.declared, "knee_reference": choice.summary()["reference"]}


def _knee_summary(choice: "KneeChoice | None") -> dict | None:
    return None if choice is None else choice.summary()


def run_with_rest(run, original: int, dt: float, robot, tries: tuple[float, ...] = None) -> tuple[dict, float]:
    """The stages of the input followed by the shortest rest after which the models are at rest.

    ``run(stop, snapshot)`` runs the stages on rows ``[0, stop)``: the ``original`` input samples
    followed by rest; ``run(stop, snapshot, (seam, carried))`` continues such a run whose
    ``snapshot`` was ``seam``: it runs rows ``[max(seam − MARGIN, 0), stop)``
    (:data:`~gaitfix.compensation.windows.MARGIN`) with the loops from row ``seam`` on from
    ``carried``, rows from ``seam`` on equal to those of a run from row 0 (the stages are causal).
    Both return the stages (row 0 the first row run) and what a continuation from row ``snapshot``
    takes (:attr:`~gaitfix.compensation.windows.Window.carry`).

    The first rest of ``tries`` [s] (default :data:`REST_TRIES`) is run from row 0, each next one
    by continuing the run before it from ``MARGIN`` samples before its end; each reaches its rest
    and :data:`BEYOND` samples more. The rest kept is the first multiple of
    :data:`PAD_RESOLUTION` after which the models are at rest (the whole of the last try if they
    never are), and the stages are cut there (:func:`_trimmed`). A divergence in a continuation
    is raised as a run from row 0 to that rest raises it (that run is made then).

    Returns the stages and the rest kept [s].
    """
    from gaitfix.compensation.windows import MARGIN

    stages, after = None, None
    for rest in tries or REST_TRIES:
        stop = original + int(round(rest / dt)) + BEYOND
        seam = max(stop - MARGIN, 0)  # where a continuation goes on from
        if after is None:
            stages, carry = run(stop, seam)
        else:
            try:
                more, carry = run(stop, seam, after)
            except DivergenceError:  # reported as the whole run reports it
                stages, carry = run(stop, seam)
            else:
                stages = _joined(robot, stages, more, after[0], min(after[0], MARGIN))
        kept = _rest_needed(list(stages.values())[-1].modification, dt, original, rest)
        if kept is not None:
            break
        after = (seam, carry)
    else:
        kept = rest  # never at rest: the whole of the last try
    with section("stage.trim"):
        return _trimmed(robot, stages, original + int(round(kept / dt))), kept


def _joined(robot, stages: dict, following: dict, seam: int, offset: int) -> dict:
    """Each stage's rows before ``seam`` followed by the rows of its continuation ``following``
    (whose row ``offset`` is row ``seam``)."""
    out = {}
    for name, stage in stages.items():
        more = following[name]
        support = None if None in (stage.support, more.support) else stage.support[:seam] + more.support[offset:]
        out[name] = Stage(stage.pattern.rows(0, seam).then(more.pattern.rows(offset)),
                          stage.dynamics.rows(0, seam).then(more.dynamics.rows(offset)),
                          stage.modification.rows(0, seam).then(more.modification.rows(offset)), robot, support)
    return out


def check_input(pattern: GaitPattern, robot, ff: str) -> None:
    """Raise InputError for an unknown FF variant or a pattern already compensated, PatternError for
    soles off the ground."""
    if ff not in (*VARIANTS, "off"):
        raise InputError(f"--ff {ff!r} is not a variant; valid: {', '.join(VARIANTS)}, off")
    if "zmp0_x" in pattern.columns:
        raise InputError(
            f"{pattern.source}: already compensated (it has zmp0_x); compensate the original pattern instead"
        )
    check_soles_on_ground(robot, pattern)


def _pass(name: str, variant: str, inputs: LoopInputs, models, config, total: Modification,
          window: "Window | None" = None, index: int = 0):
    """One stage's correction: the loop (FF, FB) or the non-causal refinement (with the loop as fallback).

    In a :class:`Window` the loop starts at its ``start`` row from the carried state, the rows
    before it are the carried ones, and the state at ``snapshot`` is kept for the next window.

    Returns the new total modification.
    """
    if name == "refine":
        step = refine_step(inputs, models, total.force)
        if step is not None:
            return Modification(total.pendulum + step.pendulum, total.flywheel, step.moment, step.force)
    if window is None:
        loop = run_loop(inputs, models, config, variant, stage=name)
        return Modification(total.pendulum + loop.pendulum, total.flywheel + loop.flywheel, loop.moment, loop.force)
    begin = window.start
    state, before = window.carried[index] if window.carried else (None, None)
    loop = run_loop(inputs.tail(begin), models, config, variant, stage=name, start=state,
                    snapshot=window.snapshot - begin)
    computed = Modification(total.pendulum[begin:] + loop.pendulum, total.flywheel[begin:] + loop.flywheel,
                            loop.moment, loop.force)
    out = computed if before is None else before.then(computed)
    window.carry.append((loop.state, out.rows(window.snapshot - window.margin, window.snapshot)))
    return out


def _trimmed(robot, stages: dict, count: int) -> dict:
    """The stages cut to their first ``count`` samples, each re-measured (its report is the cut pattern's).

    The cut falls in the rest where the models are back at rest, so the loops (causal) and the
    refinement (whose solution has decayed there) are unchanged before it.
    """
    low = max(count - 4, 0)
    ends = dict(zip(stages, _cut_ends(robot, list(stages.values()), low, count)))
    out = {}
    for name in list(stages):
        stage = stages.pop(name)  # copies below: the long stage's memory goes as soon as it is cut
        head = stage.pattern.head(count)
        motion = stage.modification.rows(0, count)
        dynamics = stage.dynamics.rows(0, count - 2).then(ends[name].rows(count - 2 - low))
        if "zmp0_x" in head.columns:  # the declared ZMP uses the cut pattern's own F_z (computed: no checks)
            head = head.replaced(**declared_zmp(head, dynamics.force[:, 2]))
            dynamics = dynamics.about(head.zmp)
        out[name] = Stage(head, dynamics, motion, robot, None if stage.support is None else stage.support[:count])
    return out


def _cut_ends(robot, stages: list, low: int, count: int) -> list[Dynamics]:
    """The dynamics of rows ``low`` … ``count − 1`` of each stage's pattern cut after ``count`` samples.

    Only the last two samples' derivatives see the cut (copies of the last sample after it):
    :func:`_trimmed` re-evaluates them from the four last samples (``low = count − 4``, fewer in a
    shorter pattern) and keeps the rows before. All the stages' end rows are evaluated in one
    :func:`~gaitfix.dynamics.centroidal.evaluate_blocks` call, each block padded on its own: bit for bit
    the :func:`~gaitfix.dynamics.centroidal.evaluate` of each stage's rows, for one call's fixed cost.
    """
    dt = stages[0].pattern.rows(low, count).dt  # the stages share their time column
    return evaluate_blocks(robot, [stage.dynamics.q[low:count] for stage in stages],
                           [stage.pattern.rows(low, count).zmp for stage in stages], dt)


def _rest_needed(modification: Modification, dt: float, original: int, rest: float) -> float | None:
    """Rest [s] (at most ``rest``) after the ``original`` samples after which the models are at rest, or None."""
    for extra in np.arange(0.0, rest + 1e-9, PAD_RESOLUTION):
        end = original + int(round(extra / dt))
        if _at_rest(modification.rows(end - 2, end), dt):  # its last two rows
            return float(extra)
    return None


def run_stages(robot, pattern, models, ff, fb, refine, knee: "KneeChoice | bool | None" = None, require_rest=True,
               window: "Window | None" = None):
    """One run of the stages: name to :class:`Stage`, or None when the models do not end at rest.

    ``knee``: the knee stage's (decided) choice, None or False without it: the stage runs for
    ``telescopic`` (or True).

    With a :class:`Window`, ``pattern`` is a window of a longer pattern (:mod:`gaitfix.compensation.windows`).

    Raises:
        DivergenceError: with ``summary``, the report JSON of the stages done and of the
            diverging stage's output up to the time it diverged.
    """
    config = robot.config.compensation
    mu = (1.0 - config.friction_margin) * robot.config.friction
    n = len(pattern)
    total = Modification(np.zeros((n, 2)), np.zeros((n, 2)), np.zeros((n, 2)), np.zeros((n, 2)))
    with section("stage.input"):
        first = input_stage(robot, pattern, config.margin)  # shared by auto's candidates (input_stage.shared)
        support, polygons, dynamics = first.support, first.polygons, first.dynamics
        stages = {"input": Stage(pattern, dynamics, total, robot, support)}
    hold = None  # where the last CoM height hold ended, for the next to start from
    if knee is True or getattr(knee, "model", None) == "telescopic":  # FF and FB then work on the knee-compensated pattern
        with section("stage.knee"):
            with section("knee"):
                pattern, q, hold = _knee_compensated(robot, pattern, dynamics.q)
            dynamics = evaluate(robot, pattern, q)
            stages["knee"] = Stage(pattern, dynamics, total, robot, support)
    about_input, base_height = dynamics, dynamics.com[:, 2]
    passes = [("ff", ff)] if ff != "off" else []
    if fb:
        passes += [("fb", "ff3")] * FB_PASSES
    if refine:
        passes += [("refine", "ff3")] * MAX_REFINE_PASSES
    refined = []
    prepared = first.prepared if passes else None  # once for all passes
    for index, (name, variant) in enumerate(passes):
        with section(f"stage.{name}"):
            inputs = _loop_inputs(robot, pattern, about_input, total.moment, polygons, prepared, mu)
            try:
                candidate = _pass(name, variant, inputs, models, config, total, window, index)
            except DivergenceError as error:
                if window is not None and not window.reports:  # the windows' runner reports it, with the stages done
                    error.stages = stages
                    raise
                error.result = _diverged(robot, pattern, models, stages, error)
                error.summary = diverged_summary(error.result.summary(), error)
                raise
            modified, modified_dynamics, hold = apply_modification(robot, pattern, candidate, models, base_height,
                                                                   guess=about_input.q, hold=hold,
                                                                   follow=index + 1 < len(passes))
            stage = Stage(modified, modified_dynamics, candidate, robot, support)
            if name == "refine":
                if refined and stage.report.max_error_mm >= refined[-1].report.max_error_mm:
                    break
                refined.append(stage)
            else:
                stages[name] = stage
            total, about_input = candidate, modified_dynamics.about(pattern.zmp)
            if name == "refine" and stage.report.max_error_mm < REFINE_TOLERANCE_MM:
                break
    if refined:
        best = _best_refinement(refined, list(stages.values())[-1].report)
        if best is not None:
            stages["refine"] = best
    if require_rest and not _at_rest(list(stages.values())[-1].modification, pattern.dt):
        return None
    return stages


def _knee_compensated(robot, pattern: GaitPattern, q: np.ndarray) -> tuple[GaitPattern, np.ndarray, HeightHold]:
    """:func:`~gaitfix.compensation.knee.stage.compensate_knee` of ``pattern`` with its joint trajectory ``q`` (N, nq)
    (the legs' IK starts from it).

    Returns the knee-compensated pattern; its joint trajectory: the root at its body, the solution's
    legs (on their soles within :data:`~gaitfix.compensation.knee.solve.ON_SOLES`), the other joints as in
    ``q``; and the solution as a CoM height hold (its rates with the height held), for FF's to start from.
    """
    solved = compensate_knee(robot, pattern, legs=q)
    out, rpy = solved.pattern, solved.pattern.body_rpy
    body = np.stack([out.columns["body_x"], out.columns["body_y"], rpy[:, 0], rpy[:, 1]])
    hold = HeightHold(np.zeros(len(out)), body, solved.legs, solved.held)
    return out, configurations(robot, out, solved.legs, q), hold


def _diverged(robot, pattern, models, stages: dict, error: DivergenceError) -> "Compensation":
    """The stages done, plus the diverging stage's output up to the time it diverged."""
    stages = dict(stages)
    partial = getattr(error, "partial", None)
    if partial is not None:
        k = len(partial.pendulum)
        head = pattern.head(k)
        before = list(stages.values())[-1].modification
        motion = Modification(before.pendulum[:k] + partial.pendulum, before.flywheel[:k] + partial.flywheel,
                              partial.moment, partial.force)
        modified, dynamics, _ = apply_modification(robot, head, motion, models)
        stages[error.stage] = Stage(modified, dynamics, motion, robot)
    return Compensation(stages, 0.0, {"diverged": True})


def _best_refinement(candidates: list, before: Report):
    """The refinement to keep: the smallest ZMP shift among passes whose max error is within
    ``max(tolerance, error before refining)``; else the smallest error if it beats the error
    before; else None (refining did not help)."""
    bound = max(REFINE_TOLERANCE_MM, before.max_error_mm)
    good = [c for c in candidates if c.report.max_error_mm <= bound]
    if good:
        return min(good, key=lambda c: (c.report.summary["zmp_shift"]["rms_mm"], c.report.max_error_mm))
    best = min(candidates, key=lambda c: c.report.max_error_mm)
    return best if best.report.max_error_mm < before.max_error_mm else None


def output_pattern(result: Compensation, robot, joints: bool = False) -> GaitPattern:
    """The output pattern, with a ``q_<joint>`` column per actuated joint when ``joints``."""
    return with_joint_columns(result.pattern, robot, result.output.dynamics.q) if joints else result.pattern


def with_joint_columns(pattern: GaitPattern, robot, q: np.ndarray) -> GaitPattern:
    """``pattern`` with a ``q_<joint>`` column per actuated joint from its configurations ``q`` (N, nq)."""
    model = robot.model
    columns = {f"q_{name}": q[:, model.idx_qs[model.getJointId(name)]] for name in robot.actuated_joints}
    return pattern.replaced(**columns)
