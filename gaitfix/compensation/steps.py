"""The pipeline's steps, each from the pattern it is given to the :class:`~gaitfix.compensation.stages.Stage` it returns.

- :func:`knee_step` (Takenaka 2009, Sec. V): the knee-compensated pattern, its dynamics and CoM height hold.
- :func:`loop_step` (Sec. IV A–E): one causal pass of the compensation loop with an FF variant,
  ``M_err = M_full(pattern) − M_mdfd`` cancelled by a pendulum and a flywheel, added to the total
  modification; in a window it starts from a :class:`Carry` and returns the next one.
- :func:`refine_steps`: the non-causal passes on the residual (:mod:`~gaitfix.compensation.refine`),
  the one to keep chosen by :func:`best_refinement`.

Each step takes the :class:`Setup` of the run, the :class:`Basis` the passes share and the
:class:`Progress` so far (the knee step: the input stage), and returns the next :class:`Progress`
(the refinement: the stage to keep); none changes what it is given.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gaitfix.compensation.apply import HeightHold, Modification, apply_modification
from gaitfix.compensation.knee.stage import compensate_knee
from gaitfix.compensation.loop.feedforward import LoopInputs, LoopState, run_loop
from gaitfix.compensation.options import MAX_REFINE_PASSES, Options
from gaitfix.compensation.planes import moments_to_planes, world_to_heading
from gaitfix.compensation.refine import refine_step
from gaitfix.compensation.stages import Stage
from gaitfix.dynamics.centroidal import Dynamics, evaluate
from gaitfix.kinematics.trajectory import configurations
from gaitfix.pattern.gait_pattern import GaitPattern
from gaitfix.reporting.metrics import Report

REFINE_TOLERANCE_MM = 0.5
"""Refine stops when the max ZMP error is below this [mm]."""
MARGIN = 16
"""Rows a window computes before its first own row, and carries to the next window (each pass spoils two)."""


@dataclass(frozen=True)
class Setup:
    """What every run of the stages on one pattern shares.

    Attributes:
        robot: The :class:`~gaitfix.model.robot.Robot`.
        models: The :class:`~gaitfix.compensation.identify.CompensationModels`.
        options: The run's :class:`~gaitfix.compensation.options.Options`.
    """

    robot: object
    models: object
    options: Options

    @property
    def config(self):
        """The robot config's ``[compensation]`` table (gains, bounds, margins)."""
        return self.robot.config.compensation

    @property
    def friction(self) -> float:
        """The friction coefficient the loops keep to: ``(1 − friction_margin) μ``."""
        return (1.0 - self.config.friction_margin) * self.robot.config.friction


@dataclass(frozen=True)
class Carry:
    """What one loop pass hands from a window to the next: the loops' state before the next window's
    first own row, and the pass's total modification of the :data:`MARGIN` rows before that row."""

    state: LoopState
    rows: Modification


@dataclass(frozen=True)
class Start:
    """Where a pass's loop starts in the rows it is given.

    Attributes:
        row: The first row the loop computes; the rows before it are ``carried``'s.
        snapshot: The row before which the loop's state is handed on (:class:`Carry`).
        carried: The previous window's :class:`Carry` of this pass, None from rest (``row`` 0).
    """

    row: int
    snapshot: int
    carried: Carry | None = None


@dataclass(frozen=True)
class Basis:
    """What every pass of one run works on: the rows after the knee step, their support and limits.

    Attributes:
        pattern: The pattern the passes modify (knee-compensated when the knee step ran).
        support: Per sample the support polygon (world frame), or None in flight.
        polygons: The loops' limits: per sample that polygon shrunk by the margin, heading frame.
        prepared: ``polygons`` prepared for the loops.
        height: The detailed model's CoM height [m] (N,) the passes keep (that of ``pattern``).
    """

    pattern: GaitPattern
    support: list
    polygons: list
    prepared: object
    height: np.ndarray


@dataclass(frozen=True)
class Progress:
    """The last step's output and what the next step starts from.

    Attributes:
        stage: The last step's :class:`Stage` (its ``modification`` the total so far).
        about_input: Its dynamics about the input's desired ZMP (the next pass's ``M_full``).
        hold: Where its CoM height hold ended, or None.
    """

    stage: Stage
    about_input: Dynamics
    hold: HeightHold | None = None


def knee_step(setup: Setup, before: Stage) -> Progress:
    """:func:`~gaitfix.compensation.knee.stage.compensate_knee` of the input stage ``before``'s pattern,
    the legs' IK from its joint trajectory.

    Returns the knee-compensated pattern's stage: its joint trajectory the root at its body, the solution's
    legs (on their soles within :data:`~gaitfix.compensation.knee.solve.ON_SOLES`), the other joints as in
    the input's; and the solution as a CoM height hold (its rates with the height held), for FF's to start from.
    """
    robot, q = setup.robot, before.dynamics.q
    solved = compensate_knee(robot, before.pattern, legs=q)
    out, rpy = solved.pattern, solved.pattern.body_rpy
    body = np.stack([out.columns["body_x"], out.columns["body_y"], rpy[:, 0], rpy[:, 1]])
    hold = HeightHold(np.zeros(len(out)), body, solved.legs, solved.held)
    dynamics = evaluate(robot, out, configurations(robot, out, solved.legs, q))
    return Progress(Stage(out, dynamics, before.modification, robot, before.support), dynamics, hold)


def loop_inputs(setup: Setup, basis: Basis, before: Progress) -> LoopInputs:
    """Loop inputs cancelling ``M_full − M_mdfd`` of ``before`` (taken about the input's desired ZMP)."""
    pattern, dynamics, declared = basis.pattern, before.about_input, before.stage.modification.moment
    yaw = pattern.body_rpy[:, 2]
    return LoopInputs(
        t=pattern.t,
        fz=dynamics.force[:, 2],
        force=world_to_heading(dynamics.force[:, :2], yaw),
        moment_error=moments_to_planes(dynamics.moment, yaw) - declared,
        moment_base=declared,
        zmp=world_to_heading(pattern.zmp[:, :2], yaw),
        polygons=basis.polygons,
        mass=dynamics.mass,
        friction=setup.friction,
        prepared=basis.prepared,
    )


def loop_step(setup: Setup, basis: Basis, before: Progress, name: str, variant: str, start: Start | None = None,
              follow: bool = True) -> tuple[Progress, Carry | None]:
    """One pass ``name`` (``"ff"``, ``"fb"``) of the loop with FF ``variant`` on ``before``'s residual.

    ``start``: the loop starts at its row from its carried state (None: at row 0 from rest, nothing
    carried on). ``follow``: whether a step follows (:func:`~gaitfix.compensation.apply.apply_modification`).

    Returns the next progress and what the next window takes (None without ``start``).

    Raises:
        DivergenceError: a model beyond its bound (its ``partial`` the loop's output up to there).
    """
    total = before.stage.modification
    inputs = loop_inputs(setup, basis, before)
    if start is None:
        loop = run_loop(inputs, setup.models, setup.config, variant, stage=name)
        modification, carry = _added(total, loop), None
    else:
        begin, carried = start.row, start.carried
        loop = run_loop(inputs.tail(begin), setup.models, setup.config, variant, stage=name,
                        start=None if carried is None else carried.state, snapshot=start.snapshot - begin)
        modification = _added(total, loop, begin)
        modification = modification if carried is None else carried.rows.then(modification)
        carry = Carry(loop.state, modification.rows(start.snapshot - MARGIN, start.snapshot))
    return _applied(setup, basis, before, modification, follow), carry


def _added(total: Modification, loop, begin: int = 0) -> Modification:
    """``total`` from row ``begin`` on plus the loop's pendulum and flywheel; the loop's declared moment and force."""
    return Modification(total.pendulum[begin:] + loop.pendulum, total.flywheel[begin:] + loop.flywheel,
                        loop.moment, loop.force)


def _applied(setup: Setup, basis: Basis, before: Progress, modification: Modification, follow: bool) -> Progress:
    """The progress of ``modification`` applied to the basis pattern, its CoM height held."""
    modified, dynamics, hold = apply_modification(setup.robot, basis.pattern, modification, setup.models,
                                                  basis.height, guess=before.about_input.q, hold=before.hold,
                                                  follow=follow)
    stage = Stage(modified, dynamics, modification, setup.robot, basis.support)
    return Progress(stage, dynamics.about(basis.pattern.zmp), hold)


def refine_steps(setup: Setup, basis: Basis, before: Progress) -> Stage | None:
    """The refinement to keep (:func:`best_refinement`) of up to :data:`MAX_REFINE_PASSES` non-causal
    passes on the residual, each on the previous one's (the loop's FF-3 pass where friction cannot be
    kept), stopping below :data:`REFINE_TOLERANCE_MM` or when the max error stops falling; None when
    refining does not help.

    Raises:
        DivergenceError: a fallback loop's model beyond its bound (stage ``refine``).
    """
    refined: list[Stage] = []
    unrefined = before.stage.report
    for index in range(MAX_REFINE_PASSES):
        step = refine_step(loop_inputs(setup, basis, before), setup.models, before.stage.modification.force)
        if step is None:
            after, _ = loop_step(setup, basis, before, "refine", "ff3", follow=index + 1 < MAX_REFINE_PASSES)
        else:
            total = before.stage.modification
            modification = Modification(total.pendulum + step.pendulum, total.flywheel, step.moment, step.force)
            after = _applied(setup, basis, before, modification, follow=index + 1 < MAX_REFINE_PASSES)
        error = after.stage.report.max_error_mm
        if refined and error >= refined[-1].report.max_error_mm:
            break
        refined.append(after.stage)
        if error < REFINE_TOLERANCE_MM:
            break
        before = after
    return best_refinement(refined, unrefined) if refined else None


def best_refinement(candidates: list[Stage], before: Report) -> Stage | None:
    """The refinement to keep: the smallest ZMP shift among passes whose max error is within
    ``max(tolerance, error before refining)``; else the smallest error if it beats the error
    before; else None (refining did not help)."""
    bound = max(REFINE_TOLERANCE_MM, before.max_error_mm)
    good = [c for c in candidates if c.report.max_error_mm <= bound]
    if good:
        return min(good, key=lambda c: (c.report.summary["zmp_shift"]["rms_mm"], c.report.max_error_mm))
    best = min(candidates, key=lambda c: c.report.max_error_mm)
    return best if best.report.max_error_mm < before.max_error_mm else None
