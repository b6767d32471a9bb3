"""The compensation loop: FF-1, FF-2, FF-3 of Takenaka 2009 (Sec. IV A–C), run per sample.

One planar algorithm, run for the sagittal and the lateral plane (their
limits are coupled per sample, :mod:`gaitfix.compensation.limits`). At
sample k, with the pendulum at x (rate ẋ) and the flywheel at θ (rate θ̇):

    M_pend_stab  = PID(x),  M_wheel_stab = PD(θ)                     (stabilisers, models.Stabilizer)
    F_bias       = F_full + (m_p g x − M_err) / h                  (Eq. 6, current sample: exact offline)
    F_unltd      = M_pend_stab / h + F_bias                          (Eq. 7)
    M_unltd      = M_base + M_pend_stab + M_wheel_stab               (Fig. 9)
    FF-1: nothing limited;  FF-2: F clamped (Eq. 8), no flywheel;
    FF-3: (F, M) moved into the limits' rectangle along slope h (Fig. 10)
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
from dataclasses import dataclass, replace

import numpy as np

from gaitfix.compensation.limiter import limit_force, limit_force_moment
from gaitfix.compensation.limits import chord, friction_boxes
from gaitfix.compensation.models import PlaneState, Stabilizer, pendulum_acceleration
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

    def tail(self, start: int) -> "LoopInputs":
        """The inputs from sample ``start`` on."""
        return LoopInputs(self.t[start:], self.fz[start:], self.force[start:], self.moment_error[start:],
                          self.moment_base[start:], self.zmp[start:], self.polygons[start:], self.mass, self.friction)


@dataclass(frozen=True)
class LoopResult:
    """What the loop produced, per sample; plane arrays (N, 2).

    Attributes:
        pendulum: Pendulum displacement x_p [m].
        flywheel: Flywheel inclination θ_w [rad].
        moment: Declared moment M_mdfd about the desired ZMP [N·m].
        force: Declared horizontal force F_mdfd [N].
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

    @classmethod
    def of(cls, pendulums, flywheels) -> "LoopState":
        """A snapshot (copies) of the loop's running states."""
        return cls(tuple(replace(s) for s in pendulums), tuple(replace(s) for s in flywheels))


def _moment_interval(fz: float, point: float, span: tuple[float, float]) -> tuple[float, float]:
    """Moments keeping ``p − M / F_z`` in ``span`` (heading coordinate ``point`` of p)."""
    low, high = span
    return (point - high) * fz, (point - low) * fz


@timed("loop")
def run_loop(inputs: LoopInputs, models, config, variant: str = "ff3", stage: str = "ff",
             start: LoopState | None = None, snapshot: int | None = None) -> LoopResult:
    """Run the compensation loop over all samples (module docstring).

    Args:
        inputs: The per-sample inputs.
        models: :class:`~gaitfix.compensation.identify.CompensationModels`.
        config: :class:`~gaitfix.robot.config.CompensationConfig` (gains, bounds).
        variant: ``"ff1"``, ``"ff2"`` or ``"ff3"``.
        stage: Stage name for error messages.
        start: The models' state before the first sample (default: at rest), e.g. the
            ``state`` of the run over the samples before these.
        snapshot: Return in ``LoopResult.state`` the state before sample ``snapshot``
            (``0 ≤ snapshot ≤ N``); None: no state.

    Raises:
        DivergenceError: a state beyond its bound (``max_pendulum``, ``max_flywheel``).
    """
    if variant not in VARIANTS:
        raise ValueError(f"variant {variant!r}; valid: {', '.join(VARIANTS)}")
    n = len(inputs.t)
    dt = float((inputs.t[-1] - inputs.t[0]) / (n - 1))
    planes = [models.plane(name) for name in PLANES]
    pendulum_stabilizer = Stabilizer(config.pendulum_frequency, config.pendulum_damping, config.pendulum_integral)
    flywheel_stabilizer = Stabilizer(config.flywheel_frequency, config.flywheel_damping)
    start = start or LoopState.at_rest()
    pendulums, flywheels = [replace(s) for s in start.pendulums], [replace(s) for s in start.flywheels]
    state = None
    out_pendulum, out_flywheel, out_moment, out_force = [], [], [], []
    use_flywheel = variant == "ff3"
    error, base, force, zmp = (a.tolist() for a in (inputs.moment_error, inputs.moment_base, inputs.force, inputs.zmp))
    fzs, times = inputs.fz.tolist(), inputs.t.tolist()
    polygons = _prepared(inputs.polygons)
    bounds = [(config.max_pendulum, config.max_flywheel)] * 2

    constants = [(model.m_p, model.h, model.I) for model in planes]
    pendulum_moment, flywheel_moment = pendulum_stabilizer.pendulum_moment, flywheel_stabilizer.flywheel_moment
    with _without_gc():
        for k in range(n):
            if k == snapshot:
                state = LoopState.of(pendulums, flywheels)
            fz = fzs[k]
            g = max(fz / inputs.mass, 0.0)
            polygon = polygons[k]
            supported = polygon is not None and fz > 0.0
            bias, f_unltd, m_unltd, p_stab = [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]
            out_pendulum.append((pendulums[0].current, pendulums[1].current))
            out_flywheel.append((flywheels[0].current, flywheels[1].current))
            error_k, base_k, force_k = error[k], base[k], force[k]
            for j, (m_p, h, inertia) in enumerate(constants):
                x, w = pendulums[j], flywheels[j]
                p_stab[j] = pendulum_moment(x.current, x.rate(dt), x.integral, m_p, h, g)
                w_stab = flywheel_moment(w.current, w.rate(dt), inertia) if use_flywheel else 0.0
                bias[j] = force_k[j] + (m_p * g * x.current - error_k[j]) / h
                f_unltd[j] = p_stab[j] / h + bias[j]
                m_unltd[j] = base_k[j] + p_stab[j] + w_stab

            f_ltd, m_ltd = f_unltd, m_unltd
            if variant != "ff1":
                half = friction_boxes(f_unltd[0], f_unltd[1], inputs.friction * fz) if supported else (0.0, 0.0)
                if variant == "ff2":
                    f_ltd = [limit_force(f_unltd[j], -half[j], half[j]) for j in range(2)]
                else:
                    f_ltd, m_ltd = _limit_both(f_unltd, m_unltd, half, planes, fz, zmp[k], polygon, supported)

            moments = []
            for j, (m_p, h, inertia) in enumerate(constants):
                p_stab_ltd = h * (f_ltd[j] - bias[j])
                w_stab_ltd = m_ltd[j] - base_k[j] - p_stab_ltd if use_flywheel else 0.0
                moments.append(base_k[j] + p_stab_ltd + w_stab_ltd)
                x, w = pendulums[j], flywheels[j]
                x.advance(pendulum_acceleration(x.current, -error_k[j] + p_stab_ltd, m_p, h, g), dt)
                w.advance(w_stab_ltd / inertia, dt)
            out_moment.append(moments)
            out_force.append(f_ltd)
            for j, (max_pendulum, max_flywheel) in enumerate(bounds):
                if not (abs(pendulums[j].current) <= max_pendulum and abs(flywheels[j].current) <= max_flywheel):
                    partial = LoopResult(*(np.array(a, dtype=float).reshape(-1, 2) for a in
                                           (out_pendulum, out_flywheel, out_moment, out_force)))
                    _diverged(pendulums[j].current, flywheels[j].current, config, times[min(k + 1, n - 1)], stage,
                              PLANES[j], partial)

    if snapshot == n:
        state = LoopState.of(pendulums, flywheels)
    return LoopResult(*(np.array(a, dtype=float).reshape(n, 2) for a in
                        (out_pendulum, out_flywheel, out_moment, out_force)), state=state)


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


_PREPARED: list = [None, None]
"""The last polygon list prepared and its :class:`_Polygon` s (FF and FB passes share one list)."""


def _prepared(polygons: list) -> list:
    """:class:`_Polygon` per sample (None in flight), reused while the same list comes again."""
    if _PREPARED[0] is not polygons:
        _PREPARED[:] = polygons, [_Polygon(polygon) if polygon is not None else None for polygon in polygons]
    return _PREPARED[1]


class _Polygon:
    """A support polygon (M, 2) prepared for the per-sample limiter: vertices as Python floats, coordinate ranges."""

    __slots__ = ("high", "low", "vertices")

    def __init__(self, polygon: np.ndarray):
        self.vertices = polygon.tolist()
        xs, ys = zip(*self.vertices)
        self.low, self.high = (min(xs), min(ys)), (max(xs), max(ys))

    def clamp(self, axis: int, value: float) -> float:
        """:func:`~gaitfix.compensation.limits.clamp_into` of ``value`` for coordinate ``axis``."""
        return min(max(value, self.low[axis]), self.high[axis])


def _limit_both(f_unltd, m_unltd, half, planes, fz, zmp, polygon, supported):
    """FF-3's limiter for both planes: sagittal first, then lateral on the chord through its result."""
    if not supported:
        return [0.0, 0.0], [0.0, 0.0]
    # Sagittal: chord along heading x through the lateral coordinate asked for.
    asked_lateral = polygon.clamp(1, zmp[1] - m_unltd[1] / fz)
    span = chord(polygon.vertices, 0, asked_lateral) or (zmp[0], zmp[0])
    m_lo, m_hi = _moment_interval(fz, zmp[0], span)
    f_s, m_s = limit_force_moment(f_unltd[0], m_unltd[0], planes[0].h, -half[0], half[0], m_lo, m_hi)
    # Lateral: chord along heading y through the sagittal coordinate just chosen.
    sagittal = polygon.clamp(0, zmp[0] - m_s / fz)
    span = chord(polygon.vertices, 1, sagittal) or (zmp[1], zmp[1])
    m_lo, m_hi = _moment_interval(fz, zmp[1], span)
    f_l, m_l = limit_force_moment(f_unltd[1], m_unltd[1], planes[1].h, -half[1], half[1], m_lo, m_hi)
    return [f_s, f_l], [m_s, m_l]


def _diverged(pendulum: float, flywheel: float, config, t: float, stage: str, plane: str, partial: LoopResult):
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
