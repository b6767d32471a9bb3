"""The compensation loop in Python, written with the models' objects: the reference of the compiled loop.

Per sample k and plane j (:mod:`~gaitfix.compensation.loop.feedforward` states the equations), the
pendulum and flywheel are :class:`~gaitfix.compensation.loop.models.PlaneState`, their stabilisers
:class:`~gaitfix.compensation.loop.models.Stabilizer`, the limits the variant's
(:mod:`~gaitfix.compensation.loop.variants`). The compiled loop (``_loop.c``) computes the same and is
tested against this one to ``1e-12`` relative (``tests/compensation/loop/test_compiled.py``); this one runs where the
extension is not built.
"""

from __future__ import annotations

import numpy as np

from gaitfix.compensation.loop.models import Stabilizer, pendulum_acceleration
from gaitfix.compensation.loop.values import LoopInputs, LoopResult, LoopState, divergence, where_rejected
from gaitfix.compensation.loop.variants import SampleLimits, Variant


def run_reference(inputs: LoopInputs, planes: tuple, config, variant: Variant, stage: str, start: LoopState,
                  snapshot: int | None, dt: float) -> LoopResult:
    """The loop over all samples, as :func:`~gaitfix.compensation.loop.feedforward.run_loop` states it.

    Args:
        inputs: The per-sample inputs.
        planes: The sagittal and lateral :class:`~gaitfix.compensation.loop.values.Plane`.
        config: :class:`~gaitfix.model.config.CompensationConfig` (gains, bounds).
        variant: What limits the force and moment.
        stage: Stage name for errors.
        start: The models' state before the first sample.
        snapshot: The sample before which the state is returned (N: after the last), or None.
        dt: The time step Δt [s].

    Raises:
        DivergenceError: a model beyond its bound after a sample (the result before it attached).
        ValueError: a limit the variant's limiter rejects (with a note of the sample).
    """
    n = len(inputs.t)
    pid = Stabilizer(config.pendulum_frequency, config.pendulum_damping, config.pendulum_integral)
    pd = Stabilizer(config.flywheel_frequency, config.flywheel_damping)
    running = LoopState.of(start.pendulums, start.flywheels)  # copies, stepped in place
    pendulums, flywheels = running.pendulums, running.flywheels
    slopes = (planes[0].h, planes[1].h)
    mass, friction = float(inputs.mass), float(inputs.friction)  # Python floats: numpy scalars are slow
    times = inputs.t.tolist()
    out = {name: [] for name in ("pendulum", "flywheel", "moment", "force")}  # per sample sagittal, lateral
    state = None
    samples = zip(inputs.fz.tolist(), inputs.polygons.index.tolist(), inputs.force.tolist(),
                  inputs.moment_error.tolist(), inputs.moment_base.tolist(), inputs.zmp.tolist())
    for k, (fz, entry, detailed, error, base, zmp) in enumerate(samples):
        if k == snapshot:
            state = LoopState.of(pendulums, flywheels)
        g = max(fz / mass, 0.0)  # g_eff = F_z / m, 0 in flight
        polygon = inputs.polygons.prepared(entry) if entry >= 0 and fz > 0.0 else None
        out["pendulum"] += pendulums[0].current, pendulums[1].current
        out["flywheel"] += flywheels[0].current, flywheels[1].current

        bias, force, moment = [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]
        for j, (model, x, w) in enumerate(zip(planes, pendulums, flywheels)):
            stab = pid.pendulum_moment(x.current, x.rate(dt), x.integral, model.m_p, model.h, g)
            wheel = pd.flywheel_moment(w.current, w.rate(dt), model.I) if variant.flywheel else 0.0
            bias[j] = detailed[j] + (model.m_p * g * x.current - error[j]) / model.h  # Eq. 6
            force[j] = stab / model.h + bias[j]  # Eq. 7
            moment[j] = base[j] + stab + wheel  # Fig. 9
        try:
            force, moment = variant.limit((force[0], force[1]), (moment[0], moment[1]),
                                          SampleLimits(fz, friction * fz, (zmp[0], zmp[1]), slopes, polygon))
        except ValueError as rejected:
            raise where_rejected(rejected, stage, variant.name, k, times[k]) from None
        declared = [0.0, 0.0]
        for j, (model, x, w) in enumerate(zip(planes, pendulums, flywheels)):
            stab = model.h * (force[j] - bias[j])  # Eq. 8: M_pend_stab_ltd
            wheel = moment[j] - base[j] - stab if variant.flywheel else 0.0  # Eq. 14: M_wheel_stab_ltd
            declared[j] = base[j] + stab + wheel  # Eq. 13
            x.advance(pendulum_acceleration(x.current, stab - error[j], model.m_p, model.h, g), dt)  # Eq. 1, 9
            w.advance(wheel / model.I, dt)  # Eq. 4, 10
        out["moment"] += declared
        out["force"] += force

        for j in range(2):
            for model, value, bound in (("pendulum", pendulums[j].current, config.max_pendulum),
                                        ("flywheel", flywheels[j].current, config.max_flywheel)):
                if not -bound <= value <= bound:  # NaN fails too
                    raise divergence(j, model, value, config, times[min(k + 1, n - 1)], stage, _result(out))
    if snapshot == n:
        state = LoopState.of(pendulums, flywheels)
    return _result(out, state)


def _result(out: dict, state: LoopState | None = None) -> LoopResult:
    """The :class:`LoopResult` of ``out``'s lists, two floats per sample (lists of floats: nothing for the
    cyclic garbage collector to scan, whose passes over per-sample tuples would cost a third of the loop)."""
    return LoopResult(*(np.array(out[name], dtype=float).reshape(-1, 2)
                        for name in ("pendulum", "flywheel", "moment", "force")), state=state)
