"""The compensation loop: FF-1, FF-2, FF-3 of Takenaka 2009 (Sec. IV A–C), run per sample.

One planar algorithm, run for the sagittal and the lateral plane (their
limits are coupled per sample, :mod:`gaitfix.compensation.loop.limits`). At
sample k, with the pendulum at x (rate ẋ) and the flywheel at θ (rate θ̇):

    M_pend_stab  = PID(x),  M_wheel_stab = PD(θ)                     (stabilisers, models.Stabilizer)
    F_bias       = F_full + (m_p g x − M_err) / h                  (Eq. 6, current sample: exact offline)
    F_unltd      = M_pend_stab / h + F_bias                          (Eq. 7)
    M_unltd      = M_base + M_pend_stab + M_wheel_stab               (Fig. 9)
    FF-1: nothing limited;  FF-2: F clamped (Eq. 8), no flywheel;
    FF-3: (F, M) of both planes limited together (limiter.limit_support: Fig. 10 in 2-D where
          friction binds; else the force as asked, the flywheel taking what the polygon cuts)
    M_pend_stab_ltd  = h (F_ltd − F_bias)                            (Eq. 8)
    M_wheel_stab_ltd = M_ltd − M_base − M_pend_stab_ltd              (Eq. 14)
    M_pend  = −M_err + M_pend_stab_ltd,  M_wheel = M_wheel_stab_ltd   (Eq. 9, 10)
    M_mdfd  = M_base + M_pend_stab_ltd + M_wheel_stab_ltd             (Eq. 13),  F_mdfd = F_ltd

``M_err`` is the moment the models must cancel and ``M_base`` the moment the
pattern already declares: FF runs with ``M_err = M_full``, ``M_base = 0``;
FB (:mod:`gaitfix.compensation.feedback`) with the residual of the
FF-modified pattern and its ``M_mdfd``. ``F_bias`` uses the current
sample's ``F_full`` and ``M_full`` (the paper's real-time loop had only the
previous one's).
"""

from __future__ import annotations

import gc
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np

from gaitfix.compensation.loop import compiled as compiled_loop
from gaitfix.compensation.loop.compiled import PolygonTable, polygon_table
from gaitfix.compensation.loop.limiter import check_slope, limit_force, limit_support
from gaitfix.compensation.loop.limits import friction_boxes, prepare_polygons
from gaitfix.compensation.loop.models import PlaneState, Stabilizer
from gaitfix.compensation.planes import PLANES
from gaitfix.errors import DivergenceError
from gaitfix.timing import timed

VARIANTS = ("ff1", "ff2", "ff3")


@dataclass(frozen=True)
class LoopInputs:
    """Per-sample inputs of the loop; plane arrays are (N, 2), columns sagittal and lateral.

    Attributes:
        t: Time [s], shape (N,).
        fz: Detailed-model vertical force [N], shape (N,).
        force: Detailed-model horizontal force, heading frame [N].
        moment_error: Moment the models must cancel [N·m].
        moment_base: Moment the pattern already declares [N·m].
        zmp: The desired ZMP the moments are about, heading frame [m].
        polygons: Per sample the shrunk support polygon in the heading frame (M, 2), or None in flight.
        mass: Total mass [kg].
        friction: Friction coefficient used for the limits (margin applied).
        prepared: ``polygons`` as :func:`prepare_loop_polygons` gives them, when prepared once for several
            passes; None: the loop prepares them.
    """

    t: np.ndarray
    fz: np.ndarray
    force: np.ndarray
    moment_error: np.ndarray
    moment_base: np.ndarray
    zmp: np.ndarray
    polygons: list
    mass: float
    friction: float
    prepared: list | PolygonTable | None = None

    def tail(self, start: int) -> "LoopInputs":
        """The inputs from sample ``start`` on."""
        return LoopInputs(self.t[start:], self.fz[start:], self.force[start:], self.moment_error[start:],
                          self.moment_base[start:], self.zmp[start:], self.polygons[start:], self.mass,
                          self.friction, None if self.prepared is None else self.prepared[start:])


@dataclass(frozen=True)
class LoopResult:
    """What the loop produced, per sample; plane arrays (N, 2).

    Attributes:
        pendulum: Pendulum displacement x_p [m].
        flywheel: Flywheel inclination θ_w [rad].
        moment: Declared moment M_mdfd about the desired ZMP [N·m].
        force: Declared horizontal force F_mdfd [N].
        state: The models' state before the sample ``run_loop`` was asked to snapshot, or None.
    """

    pendulum: np.ndarray
    flywheel: np.ndarray
    moment: np.ndarray
    force: np.ndarray
    state: "LoopState | None" = None


@dataclass(frozen=True)
class LoopState:
    """The models' state before a sample: enough to go on with the loop from there (a long pattern in windows).

    Attributes:
        pendulums: Sagittal and lateral pendulum :class:`PlaneState` (copies).
        flywheels: Sagittal and lateral flywheel :class:`PlaneState` (copies).
    """

    pendulums: tuple[PlaneState, PlaneState]
    flywheels: tuple[PlaneState, PlaneState]

    @classmethod
    def at_rest(cls) -> "LoopState":
        """All models at 0, at rest (the start of a pattern)."""
        return cls((PlaneState(), PlaneState()), (PlaneState(), PlaneState()))


@timed("loop")
def run_loop(inputs: LoopInputs, models, config, variant: str = "ff3", stage: str = "ff",
             start: LoopState | None = None, snapshot: int | None = None) -> LoopResult:
    """Run the compensation loop over all samples (module docstring).

    Both planes are written out (``_s`` sagittal, ``_l`` lateral) on local floats: the models'
    state (previous, current, integral) of :class:`~gaitfix.compensation.loop.models.PlaneState`,
    stepped as its ``advance``; the stabilisers as
    :class:`~gaitfix.compensation.loop.models.Stabilizer`'s moments, the same floating-point
    operations in the same order (tests compare with the per-object loop bit for bit).
    What does not depend on the state is computed before the loop, in numpy:
    ``g = max(F_z / m, 0)``, ``m_p g`` per plane and ``μ F_z``. Where the C extension is built the
    same loop runs compiled (:mod:`~gaitfix.compensation.loop.compiled`: the same floats, ~200 ×
    faster); this one then raises the errors below.

    Args:
        inputs: The per-sample inputs.
        models: :class:`~gaitfix.compensation.identify.CompensationModels`.
        config: :class:`~gaitfix.model.config.CompensationConfig` (gains, bounds).
        variant: ``"ff1"``, ``"ff2"`` or ``"ff3"``.
        stage: Stage name for error messages.
        start: The models' state before the first sample (default: at rest), e.g. the
            ``state`` of the run over the samples before these.
        snapshot: Return in ``LoopResult.state`` the state before sample ``snapshot``
            (``0 ≤ snapshot ≤ N``); None: no state.

    Raises:
        DivergenceError: a state beyond its bound (``max_pendulum``, ``max_flywheel``).
        ValueError: an unknown variant; for FF-3 a pendulum height ``h`` that is negative,
            infinite or NaN (:func:`~gaitfix.compensation.loop.limiter.check_slope`).
    """
    if variant not in VARIANTS:
        raise ValueError(f"variant {variant!r}; valid: {', '.join(VARIANTS)}")
    ff2, ff3 = variant == "ff2", variant == "ff3"
    n = len(inputs.t)
    dt = float((inputs.t[-1] - inputs.t[0]) / (n - 1))
    dt2 = dt * dt
    # Python floats throughout (float() is exact): a numpy scalar (identify gives h as one) makes every
    # product it enters several times slower
    (m_p_s, h_s, inertia_s), (m_p_l, h_l, inertia_l) = (
        (float(model.m_p), float(model.h), float(model.I)) for model in map(models.plane, PLANES))
    if ff3:  # once here rather than per sample
        check_slope(h_s)
        check_slope(h_l)
    k_p, k_d, k_i = map(float, Stabilizer(config.pendulum_frequency, config.pendulum_damping,
                                          config.pendulum_integral).pendulum_gains())
    k_theta, k_rate = map(float, Stabilizer(config.flywheel_frequency, config.flywheel_damping).flywheel_gains())
    # M_pend_stab = −m_p h (k_p x + k_d ẋ + k_i ∫x) − m_p g x;  M_wheel_stab = −I (ω² θ + 2ζω θ̇)
    neg_mph_s, neg_mph_l, neg_inertia_s, neg_inertia_l = -m_p_s * h_s, -m_p_l * h_l, -inertia_s, -inertia_l
    max_pendulum, max_flywheel = float(config.max_pendulum), float(config.max_flywheel)

    ratio = inputs.fz / inputs.mass
    g = np.where(0.0 > ratio, 0.0, ratio)  # max(F_z / m, 0) as Python's max (NaN kept)
    per_sample = np.concatenate([np.stack([inputs.fz, g, m_p_s * g, m_p_l * g, inputs.friction * inputs.fz]),
                                 inputs.moment_error.T, inputs.moment_base.T, inputs.force.T, inputs.zmp.T])
    start = start or LoopState.at_rest()
    floats = [float(getattr(model, name)) for model in (*start.pendulums, *start.flywheels)
              for name in ("previous", "current", "integral")]
    if compiled_loop.ENABLED and n > 1:
        table = inputs.prepared if isinstance(inputs.prepared, PolygonTable) else polygon_table(inputs.polygons)
        ran = compiled_loop.run((dt, dt2, m_p_s, h_s, inertia_s, m_p_l, h_l, inertia_l, k_p, k_d, k_i, k_theta,
                                 k_rate, max_pendulum, max_flywheel), per_sample, table, inputs.fz > 0.0, floats,
                                variant, snapshot)
        if ran is not None:  # else it stopped where the Python loop below raises
            out, taken = ran
            return LoopResult(*(out[i:i + 2].T.copy() for i in range(0, 8, 2)),
                              state=None if taken is None else _state(*taken))
    prepared = inputs.prepared if isinstance(inputs.prepared, list) else prepare_polygons(inputs.polygons)
    polygons = [polygon if polygon is not None and fz > 0.0 else None  # None: not supported, no limits
                for polygon, fz in zip(prepared, inputs.fz.tolist())]
    samples = zip(*per_sample.tolist(), polygons)
    xp_s, x_s, xi_s, xp_l, x_l, xi_l, wp_s, w_s, wi_s, wp_l, w_l, wi_l = floats
    out = [[0.0] * n for _ in range(8)]
    out_x_s, out_x_l, out_w_s, out_w_l, out_m_s, out_m_l, out_f_s, out_f_l = out
    state = None

    with _without_gc():
        for k, (fz, g_k, mg_s, mg_l, mu_fz, e_s, e_l, b_s, b_l, force_s, force_l, p_s, p_l, polygon) in \
                enumerate(samples):
            if k == snapshot:
                state = _state(xp_s, x_s, xi_s, xp_l, x_l, xi_l, wp_s, w_s, wi_s, wp_l, w_l, wi_l)
            out_x_s[k], out_x_l[k], out_w_s[k], out_w_l[k] = x_s, x_l, w_s, w_l

            # stabilisers, with backward rates
            mgx_s, mgx_l = mg_s * x_s, mg_l * x_l  # m_p g x
            stab_s = neg_mph_s * (k_p * x_s + k_d * ((x_s - xp_s) / dt) + k_i * xi_s) - mgx_s
            stab_l = neg_mph_l * (k_p * x_l + k_d * ((x_l - xp_l) / dt) + k_i * xi_l) - mgx_l
            if ff3:
                wheel_s = neg_inertia_s * (k_theta * w_s + k_rate * ((w_s - wp_s) / dt))
                wheel_l = neg_inertia_l * (k_theta * w_l + k_rate * ((w_l - wp_l) / dt))
            else:
                wheel_s = wheel_l = 0.0
            bias_s = force_s + (mgx_s - e_s) / h_s  # Eq. 6
            bias_l = force_l + (mgx_l - e_l) / h_l
            f_s, f_l = stab_s / h_s + bias_s, stab_l / h_l + bias_l  # Eq. 7
            m_s, m_l = b_s + stab_s + wheel_s, b_l + stab_l + wheel_l  # Fig. 9

            if ff3:  # Fig. 10 (limiter.limit_support)
                if polygon is None:
                    f_s = m_s = f_l = m_l = 0.0
                else:
                    f_s, m_s, f_l, m_l = _limit_both(f_s, m_s, f_l, m_l, h_s, h_l, fz, mu_fz, p_s, p_l, polygon)
            elif ff2:  # Eq. 8
                half_s, half_l = friction_boxes(f_s, f_l, mu_fz) if polygon is not None else (0.0, 0.0)
                f_s, f_l = limit_force(f_s, -half_s, half_s), limit_force(f_l, -half_l, half_l)

            stab_s, stab_l = h_s * (f_s - bias_s), h_l * (f_l - bias_l)  # Eq. 8: M_pend_stab_ltd
            if ff3:  # Eq. 14: M_wheel_stab_ltd
                wheel_s, wheel_l = m_s - b_s - stab_s, m_l - b_l - stab_l
            else:
                wheel_s = wheel_l = 0.0
            out_m_s[k], out_m_l[k] = b_s + stab_s + wheel_s, b_l + stab_l + wheel_l  # Eq. 13
            out_f_s[k], out_f_l[k] = f_s, f_l

            # Eq. 1, 4 (M_pend = M_pend_stab_ltd − M_err), stepped to k + 1 (PlaneState.advance)
            x_next = 2.0 * x_s - xp_s + dt2 * ((g_k * x_s + (stab_s - e_s) / m_p_s) / h_s)
            xi_s += x_s * dt
            xp_s, x_s = x_s, x_next
            x_next = 2.0 * x_l - xp_l + dt2 * ((g_k * x_l + (stab_l - e_l) / m_p_l) / h_l)
            xi_l += x_l * dt
            xp_l, x_l = x_l, x_next
            w_next = 2.0 * w_s - wp_s + dt2 * (wheel_s / inertia_s)
            wi_s += w_s * dt
            wp_s, w_s = w_s, w_next
            w_next = 2.0 * w_l - wp_l + dt2 * (wheel_l / inertia_l)
            wi_l += w_l * dt
            wp_l, w_l = w_l, w_next

            # |x| ≤ bound as −bound ≤ x ≤ bound (the same test, NaN failing it; no calls)
            if not (-max_pendulum <= x_s <= max_pendulum and -max_flywheel <= w_s <= max_flywheel
                    and -max_pendulum <= x_l <= max_pendulum and -max_flywheel <= w_l <= max_flywheel):
                sagittal_out = not (-max_pendulum <= x_s <= max_pendulum and -max_flywheel <= w_s <= max_flywheel)
                _diverged(*((x_s, w_s, PLANES[0]) if sagittal_out else (x_l, w_l, PLANES[1])), config,
                          inputs.t[min(k + 1, n - 1)].item(), stage, _result(out, k + 1))

    if snapshot == n:
        state = _state(xp_s, x_s, xi_s, xp_l, x_l, xi_l, wp_s, w_s, wi_s, wp_l, w_l, wi_l)
    return _result(out, n, state)


def _limit_both(f_s, m_s, f_l, m_l, h_s, h_l, fz, mu_fz, p_s, p_l, polygon):
    """FF-3's limiter for both planes (supported sample): :func:`~gaitfix.compensation.loop.limiter.limit_support`.

    Args:
        f_s, m_s, f_l, m_l: Unlimited sagittal and lateral force [N] and moment [N·m].
        h_s, h_l: The planes' pendulum heights [m], already checked (``check_slope``).
        fz: Vertical force [N], > 0.
        mu_fz: ``μ F_z`` [N].
        p_s, p_l: The desired ZMP the moments are about, heading frame [m].
        polygon: The shrunk support polygon, :class:`~gaitfix.compensation.loop.limits.PreparedPolygon`.

    Returns:
        ``(F_s, M_s, F_l, M_l)`` limited.
    """
    return limit_support(f_s, m_s, f_l, m_l, h_s, h_l, fz, mu_fz, p_s, p_l, polygon)


def _state(xp_s, x_s, xi_s, xp_l, x_l, xi_l, wp_s, w_s, wi_s, wp_l, w_l, wi_l) -> LoopState:
    """The :class:`LoopState` of the loop's local floats (previous, current, integral per model)."""
    return LoopState((PlaneState(xp_s, x_s, xi_s), PlaneState(xp_l, x_l, xi_l)),
                     (PlaneState(wp_s, w_s, wi_s), PlaneState(wp_l, w_l, wi_l)))


def _result(out: list, rows: int, state: LoopState | None = None) -> LoopResult:
    """The :class:`LoopResult` of the first ``rows`` samples of the output lists (x_s, x_l, θ_s, θ_l,
    M_s, M_l, F_s, F_l)."""
    columns = [np.array(column[:rows] if rows < len(column) else column, dtype=float) for column in out]
    return LoopResult(*(np.column_stack(columns[i:i + 2]) for i in range(0, 8, 2)), state=state)


@contextmanager
def _without_gc():
    """No cyclic garbage collection inside: the loop makes many small objects and no cycles, and the
    collector's passes over them cost ~30 % of its time (more the longer the pattern)."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()


def prepare_loop_polygons(polygons: list) -> list | PolygonTable:
    """The loop's ``polygons`` prepared once for several passes (:attr:`LoopInputs.prepared`): the
    compiled loop's :class:`~gaitfix.compensation.loop.compiled.PolygonTable` where it runs, else
    :func:`~gaitfix.compensation.loop.limits.prepare_polygons`."""
    return polygon_table(polygons) if compiled_loop.ENABLED else prepare_polygons(polygons)


def _diverged(pendulum: float, flywheel: float, plane: str, config, t: float, stage: str, partial: LoopResult):
    """Raise the DivergenceError for the state beyond its bound (the pendulum's first), with ``partial`` attached."""
    pendulum_out = not (abs(pendulum) <= config.max_pendulum)
    value, bound = (pendulum, config.max_pendulum) if pendulum_out else (flywheel, config.max_flywheel)
    quantity, unit, key = ((f"{plane} pendulum displacement", "m", "max_pendulum") if pendulum_out
                           else (f"{plane} flywheel inclination", "rad", "max_flywheel"))
    error = DivergenceError(
        f"{value:.4g} {unit} is beyond the bound {bound:g} {unit} ([compensation] {key}); the compensation "
        "models ran away (the limits may be impossible to keep: more friction or support needed)",
        t,
        stage,
        quantity,
    )
    error.partial = partial
    raise error
