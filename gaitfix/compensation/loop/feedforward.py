"""The compensation loop: FF-1, FF-2, FF-3 of Takenaka 2009 (Sec. IV A–C), run per sample.

One planar algorithm, run for the sagittal and the lateral plane (their
limits are coupled per sample, :mod:`gaitfix.compensation.loop.limits`). At
sample k, with the pendulum at x (rate ẋ) and the flywheel at θ (rate θ̇):

    M_pend_stab  = PID(x),  M_wheel_stab = PD(θ)                     (stabilisers, models.Stabilizer)
    F_bias       = F_full + (m_p g x − M_err) / h                  (Eq. 6, current sample: exact offline)
    F_unltd      = M_pend_stab / h + F_bias                          (Eq. 7)
    M_unltd      = M_base + M_pend_stab + M_wheel_stab               (Fig. 9)
    (F_ltd, M_ltd) = the variant's limit of (F_unltd, M_unltd)      (variants: FF-1, FF-2, FF-3)
    M_pend_stab_ltd  = h (F_ltd − F_bias)                            (Eq. 8)
    M_wheel_stab_ltd = M_ltd − M_base − M_pend_stab_ltd              (Eq. 14)
    M_pend  = −M_err + M_pend_stab_ltd,  M_wheel = M_wheel_stab_ltd   (Eq. 9, 10)
    M_mdfd  = M_base + M_pend_stab_ltd + M_wheel_stab_ltd             (Eq. 13),  F_mdfd = F_ltd

and the models step to k + 1 (:mod:`~gaitfix.compensation.loop.models`, Eq. 1, 4). A variant without
flywheel (FF-1, FF-2) has ``M_wheel_stab = M_wheel_stab_ltd = 0``.

``M_err`` is the moment the models must cancel and ``M_base`` the moment the
pattern already declares: FF runs with ``M_err = M_full``, ``M_base = 0``;
FB (the pipeline's ``fb`` stage, :mod:`gaitfix.compensation.pipeline`) runs FF-3's loop with the
residual of the FF-modified pattern and its ``M_mdfd``. ``F_bias`` uses the current
sample's ``F_full`` and ``M_full`` (the paper's real-time loop had only the
previous one's).

The loop runs compiled where the extension is built (:mod:`~gaitfix.compensation.loop.compiled`),
else as its Python reference (:mod:`~gaitfix.compensation.loop.reference`).
"""

from __future__ import annotations

import numpy as np

from gaitfix.compensation.loop import compiled as compiled_loop
from gaitfix.compensation.loop.limits import PolygonTable, polygon_table
from gaitfix.compensation.loop.models import Stabilizer
from gaitfix.compensation.loop.reference import run_reference
from gaitfix.compensation.loop.values import (
    LoopInputs,
    LoopResult,
    LoopState,
    Plane,
    divergence,
    where_rejected,
)
from gaitfix.compensation.loop.variants import VARIANTS as VARIANT_TYPES
from gaitfix.compensation.loop.variants import SampleLimits, Variant, variant_named
from gaitfix.compensation.planes import PLANES
from gaitfix.timing import timed

__all__ = ["VARIANTS", "LoopInputs", "LoopResult", "LoopState", "prepare_loop_polygons", "run_loop"]

VARIANTS = tuple(VARIANT_TYPES)
"""The variants' names."""


@timed("loop")
def run_loop(inputs: LoopInputs, models, config, variant: str = "ff3", stage: str = "ff",
             start: LoopState | None = None, snapshot: int | None = None) -> LoopResult:
    """Run the compensation loop over all samples (module docstring).

    Args:
        inputs: The per-sample inputs.
        models: :class:`~gaitfix.compensation.identify.CompensationModels`.
        config: :class:`~gaitfix.model.config.CompensationConfig` (gains, bounds).
        variant: A name of :data:`VARIANTS`.
        stage: Stage name for error messages.
        start: The models' state before the first sample (default: at rest), e.g. the
            ``state`` of the run over the samples before these.
        snapshot: Return in ``LoopResult.state`` the state before sample ``snapshot``
            (``0 ≤ snapshot ≤ N``); None: no state.

    Raises:
        DivergenceError: a state beyond its bound (``max_pendulum``, ``max_flywheel``), the result of
            the samples before attached (``partial``).
        ValueError: an unknown variant; for FF-3 a pendulum height ``h`` that is negative,
            infinite or NaN (:func:`~gaitfix.compensation.loop.limiter.check_slope`); a sample's force or
            moment the limiter rejects (not finite), with a note of the sample.
    """
    kind = variant_named(variant)
    planes = tuple(Plane.of(models.plane(name)) for name in PLANES)
    kind.check((planes[0].h, planes[1].h))
    start = start or LoopState.at_rest()
    n = len(inputs.t)
    dt = float((inputs.t[-1] - inputs.t[0]) / (n - 1))
    if compiled_loop.ENABLED and n > 1:
        return _run_compiled(inputs, planes, config, kind, stage, start, snapshot, dt)
    return run_reference(inputs, planes, config, kind, stage, start, snapshot, dt)


def _run_compiled(inputs: LoopInputs, planes: tuple, config, variant: Variant, stage: str, start: LoopState,
                  snapshot: int | None, dt: float) -> LoopResult:
    """:func:`run_loop` in C (:func:`~gaitfix.compensation.loop.compiled.run`), raising where it stopped."""
    (m_p_s, h_s, inertia_s), (m_p_l, h_l, inertia_l) = planes
    k_p, k_d, k_i = Stabilizer(config.pendulum_frequency, config.pendulum_damping,
                               config.pendulum_integral).pendulum_gains()
    k_theta, k_rate = Stabilizer(config.flywheel_frequency, config.flywheel_damping).flywheel_gains()
    ratio = inputs.fz / inputs.mass
    g = np.where(0.0 > ratio, 0.0, ratio)  # max(F_z / m, 0) as the reference's max (NaN kept)
    per_sample = np.concatenate([np.stack([inputs.fz, g, m_p_s * g, m_p_l * g, inputs.friction * inputs.fz]),
                                 inputs.moment_error.T, inputs.moment_base.T, inputs.force.T, inputs.zmp.T])
    params = (dt, dt * dt, m_p_s, h_s, inertia_s, m_p_l, h_l, inertia_l, float(k_p), float(k_d), float(k_i),
              float(k_theta), float(k_rate), float(config.max_pendulum), float(config.max_flywheel))
    out, taken, stop = compiled_loop.run(params, per_sample, inputs.polygons, inputs.fz > 0.0, start.floats(),
                                         variant.name, snapshot)
    columns = [out[i:i + 2].T for i in range(0, 8, 2)]
    if stop is None:
        return LoopResult(*(column.copy() for column in columns),
                          state=None if taken is None else LoopState.of_floats(taken))
    k, t = stop.sample, inputs.t
    if stop.diverged:
        partial = LoopResult(*(column[:k + 1].copy() for column in columns))
        raise divergence(stop.plane, stop.model, stop.value, config, float(t[min(k + 1, len(t) - 1)]), stage,
                         partial)
    entry = int(inputs.polygons.index[k])
    fz = float(inputs.fz[k])
    limits = SampleLimits(fz, inputs.friction * fz, tuple(inputs.zmp[k].tolist()), (h_s, h_l),
                          inputs.polygons.prepared(entry) if entry >= 0 and fz > 0.0 else None)
    try:  # the limiter's own check states why
        variant.limit(stop.force, stop.moment, limits)
    except ValueError as rejected:
        raise where_rejected(rejected, stage, variant.name, k, float(t[k])) from None
    raise where_rejected(ValueError(f"the compiled loop's limit rejected force {stop.force} N, moment "
                                    f"{stop.moment} N·m, which {variant.name}'s limiter takes"),
                         stage, variant.name, k, float(t[k]))


def prepare_loop_polygons(polygons: list | PolygonTable) -> PolygonTable:
    """The loop's per-sample ``polygons`` as the run's table (:func:`~gaitfix.compensation.loop.limits.polygon_table`;
    a table as it is)."""
    return polygon_table(polygons)
