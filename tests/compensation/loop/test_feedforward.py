"""Loop-level tests of FF-1, FF-2, FF-3 (Takenaka 2009, Sec. IV A–C) on synthetic inputs.

No robot: both planes use PlaneModel(m_p=40, h=0.7, I=2, C=−0.14), the gains and
bounds are CompensationConfig()'s defaults, 200 Hz for 3 s, F_z = m g (m = 50 kg),
the desired ZMP at 0 and the (already shrunk) support polygon a ±3 cm square in
heading coordinates, μ = 0.3. The horizontal force runs at up to 90 % of μ F_z
and a short moment-error pulse pushes the pendulum's force the same way, so
the friction and the ZMP limits both bind.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from references import signed_distance
from tolerances import LIMITER_ATOL, LIMITER_RTOL, LOOP_ATOL, LOOP_RTOL, assert_loop_close, assert_states_close

from gaitfix.compensation.identify import CompensationModels, PlaneModel
from gaitfix.compensation.loop import compiled as compiled_loop
from gaitfix.compensation.loop.feedforward import LoopInputs, LoopResult, LoopState, run_loop
from gaitfix.compensation.loop.limiter import limit_force, limit_support
from gaitfix.compensation.loop.limits import (
    PreparedPolygon,
    friction_boxes,
)
from gaitfix.compensation.loop.models import PlaneState, Stabilizer, pendulum_acceleration
from gaitfix.errors import DivergenceError
from gaitfix.model.config import CompensationConfig

ENGINES = ["python", pytest.param("compiled", marks=pytest.mark.skipif(
    compiled_loop._loop is None, reason="the C extension (gaitfix/compensation/loop/_loop.c) was not built"))]


@pytest.fixture(autouse=True, params=ENGINES)
def engine(request, monkeypatch):
    """Every test here runs on the Python reference and on the compiled loop (:mod:`gaitfix.compensation.loop.compiled`)."""
    monkeypatch.setattr(compiled_loop, "ENABLED", request.param == "compiled")
    return request.param


MASS, G, RATE, DURATION = 50.0, 9.81, 200.0, 3.0
MU = 0.3
HALF = 0.03  # [m] half-width of the support square
PLANE = PlaneModel(m_p=40.0, h=0.7, I=2.0, C=-0.14)
MODELS = CompensationModels(sagittal=PLANE, lateral=PLANE, provenance={})
CONFIG = CompensationConfig()
VARIANTS = ("ff1", "ff2", "ff3")


def square(half):
    return np.array([[-half, -half], [half, -half], [half, half], [-half, half]])


def bump(t, start, width):
    """A smooth bump sin² on [start, start + width], peak 1."""
    s = np.clip((t - start) / width, 0.0, 1.0)
    return np.sin(np.pi * s) ** 2


def scenario(friction=MU, half=HALF, error_peak=-80.0, error_width=0.1, force_share=0.9) -> LoopInputs:
    n = round(DURATION * RATE) + 1
    t = np.arange(n) / RATE
    fz = np.full(n, MASS * G)
    force = np.zeros((n, 2))
    force[:, 0] = force_share * MU * MASS * G * bump(t, 0.2, 1.2)  # up to 132 N of μ F_z = 147 N
    force[:, 1] = 0.2 * MU * MASS * G * bump(t, 0.2, 1.2)
    error = np.zeros((n, 2))
    error[:, 0] = error_peak * bump(t, 0.5, error_width)  # −M_err drives the pendulum's force up
    error[:, 1] = 3.0 * bump(t, 0.6, error_width)
    return LoopInputs(t=t, fz=fz, force=force, moment_error=error, moment_base=np.zeros((n, 2)),
                      zmp=np.zeros((n, 2)), polygons=[square(half)] * n, mass=MASS, friction=friction)


@pytest.fixture(scope="module")
def binding():
    inputs = scenario()
    return inputs, {v: run_loop(inputs, MODELS, CONFIG, v) for v in VARIANTS}


def force_ratio(inputs, result):
    """|F_xy| / (μ F_z) per sample."""
    return np.hypot(result.force[:, 0], result.force[:, 1]) / (inputs.friction * inputs.fz)


def modified_zmp(inputs, result):
    """p − M_mdfd / F_z per sample, heading frame (both planes: the plane moment's sign convention)."""
    return inputs.zmp - result.moment / inputs.fz[:, None]


def zmp_depth(inputs, result):
    """Signed distance of the modified ZMP into each sample's polygon (negative: outside)."""
    zmp = modified_zmp(inputs, result)
    return np.array([signed_distance(zmp[k], inputs.polygons[k]) for k in range(len(inputs.t))])


def bias_of(inputs, result):
    """F_bias = F_full + (m_p g x − M_err) / h (Eq. 6) from the loop's own pendulum output."""
    g = (inputs.fz / inputs.mass)[:, None]
    return inputs.force + (PLANE.m_p * g * result.pendulum - inputs.moment_error) / PLANE.h


def second_difference(values, dt):
    """(v_{k+1} − 2 v_k + v_{k−1}) / dt² for k = 0 … N−2, with v_{−1} = 0 (the models start at rest)."""
    padded = np.concatenate([np.zeros((1, values.shape[1])), values])
    return (padded[2:] - 2 * padded[1:-1] + padded[:-2]) / dt**2


# --- the three variants where the limits bind ----------------------------------------------------


def test_ff1_ignores_the_friction_limit(binding):
    inputs, results = binding
    ratio = force_ratio(inputs, results["ff1"])
    assert ratio.max() > 1.02  # F_mdfd beyond μ F_z
    assert np.any(zmp_depth(inputs, results["ff1"]) < -1e-3)  # and the ZMP out of the square
    assert np.all(results["ff1"].flywheel == 0.0)


def test_ff2_keeps_the_friction_disc_but_not_the_polygon(binding):
    inputs, results = binding
    ratio = force_ratio(inputs, results["ff2"])
    assert np.all(ratio <= 1.0 + 1e-12)
    assert ratio.max() == pytest.approx(1.0, abs=1e-9)  # it binds
    assert np.any(np.abs(results["ff2"].force - results["ff1"].force) > 1.0)
    depth = zmp_depth(inputs, results["ff2"])
    assert depth.min() < -1e-3  # modified ZMP leaves the square by more than a millimetre
    assert np.all(results["ff2"].flywheel == 0.0)


def test_ff3_keeps_friction_and_polygon(binding):
    inputs, results = binding
    result = results["ff3"]
    ratio = force_ratio(inputs, result)
    assert np.all(ratio <= 1.0 + 1e-12)
    assert ratio.max() == pytest.approx(1.0, abs=1e-9)
    depth = zmp_depth(inputs, result)
    assert np.all(depth >= -1e-12)
    assert depth.min() == pytest.approx(0.0, abs=1e-12)  # on the edge: the moment limit binds
    # the flywheel had to move (the F–M line missed the rectangle), and only in the sagittal plane
    assert np.abs(result.flywheel[:, 0]).max() > 0.01
    assert np.abs(result.flywheel).max() < CONFIG.max_flywheel
    assert np.abs(result.pendulum).max() < CONFIG.max_pendulum


def test_declared_force_and_moment_are_what_the_models_produce(binding):
    """F_mdfd = F_full + m_p ẍ_p (Eq. 2, 11); M_mdfd = M_err + M_pend + M_wheel (Eq. 12),
    with M_pend = m_p (h ẍ_p − g x_p) and M_wheel = I θ̈_w (Eq. 1, 4), accelerations by the
    same central difference the loop integrates with."""
    inputs, results = binding
    dt = 1.0 / RATE
    g = (inputs.fz / inputs.mass)[:-1, None]
    for variant, result in results.items():
        accel, alpha = second_difference(result.pendulum, dt), second_difference(result.flywheel, dt)
        np.testing.assert_allclose(result.force[:-1], inputs.force[:-1] + PLANE.m_p * accel, atol=1e-7,
                                   err_msg=variant)
        pend = PLANE.m_p * (PLANE.h * accel - g * result.pendulum[:-1])
        np.testing.assert_allclose(result.moment[:-1], inputs.moment_error[:-1] + pend + PLANE.I * alpha,
                                   atol=1e-7, err_msg=variant)


def test_moment_force_relation_eq6(binding):
    """M_pend_stab_ltd = h (F_mdfd − F_bias): all of M_mdfd for FF-1/FF-2, the rest is FF-3's flywheel."""
    inputs, results = binding
    dt = 1.0 / RATE
    for variant, result in results.items():
        pendulum_share = PLANE.h * (result.force - bias_of(inputs, result))
        flywheel_share = result.moment - pendulum_share
        if variant == "ff3":
            alpha = second_difference(result.flywheel, dt)
            np.testing.assert_allclose(flywheel_share[:-1], PLANE.I * alpha, atol=1e-7)
            assert np.abs(flywheel_share[:, 0]).max() > 1.0
        else:
            np.testing.assert_allclose(flywheel_share, 0.0, atol=1e-9, err_msg=variant)


def test_ff1_declares_the_stabiliser_moment(binding):
    """FF-1: M_mdfd = M_pend_stab (method.md), the PID of the pendulum's own output."""
    inputs, results = binding
    result, dt = results["ff1"], 1.0 / RATE
    stabilizer = Stabilizer(CONFIG.pendulum_frequency, CONFIG.pendulum_damping, CONFIG.pendulum_integral)
    x = result.pendulum
    previous = np.concatenate([np.zeros((1, 2)), x[:-1]])
    integral = np.concatenate([np.zeros((1, 2)), np.cumsum(x, axis=0)[:-1]]) * dt
    g = inputs.fz / inputs.mass
    for j in range(2):
        expected = [stabilizer.pendulum_moment(x[k, j], (x[k, j] - previous[k, j]) / dt, integral[k, j],
                                               PLANE.m_p, PLANE.h, g[k]) for k in range(len(x))]
        np.testing.assert_allclose(result.moment[:, j], expected, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(result.moment, PLANE.h * (result.force - bias_of(inputs, result)), atol=1e-9)


def test_ff1_low_passes_the_error(binding):
    """M_mdfd "behaves like low-pass filtered M_full": smaller peak, same sign, after it."""
    inputs, results = binding
    error, moment = inputs.moment_error[:, 0], results["ff1"].moment[:, 0]
    assert 0.2 * abs(error).max() < abs(moment).max() < abs(error).max()
    assert np.sign(moment[np.argmax(abs(moment))]) == np.sign(error[np.argmax(abs(error))])
    assert np.argmax(abs(moment)) > np.argmax(abs(error))


def test_ff3_keeps_the_combined_zmp_in_a_diamond():
    """Per-plane intervals from a 2D polygon could put the point outside at a corner (method.md):
    with a diamond and errors in both planes, FF-3's combined point stays inside, on the slanted edges."""
    d = 0.06
    base = scenario(error_peak=-40.0, error_width=0.2)
    error = base.moment_error.copy()
    error[:, 1] = 40.0 * bump(base.t, 0.5, 0.2)
    diamond = np.array([[d, 0.0], [0.0, d], [-d, 0.0], [0.0, -d]])
    inputs = dataclasses.replace(base, moment_error=error, polygons=[diamond] * len(base.t))
    result = run_loop(inputs, MODELS, CONFIG, "ff3")
    depth, zmp = zmp_depth(inputs, result), modified_zmp(inputs, result)
    assert np.all(depth >= -1e-12)
    on_slanted_edge = (np.abs(depth) < 1e-12) & np.all(np.abs(zmp) > 0.01, axis=1)
    assert on_slanted_edge.sum() > 5
    assert np.all(force_ratio(inputs, result) <= 1.0 + 1e-12)
    # inside the per-plane bounding box [−d, d]² alone would not have been enough
    assert np.max(np.abs(zmp).sum(axis=1)) > d - 1e-12
    ff2 = run_loop(inputs, MODELS, CONFIG, "ff2")
    ff2_zmp = modified_zmp(inputs, ff2)
    assert zmp_depth(inputs, ff2).min() < -0.01
    assert np.any((np.abs(ff2_zmp).max(axis=1) < d) & (np.abs(ff2_zmp).sum(axis=1) > d + 0.005))


def test_ff3_first_sample_closed_form():
    """One sample by hand. At k = 0 the models are at rest, so F_unltd = F_full − M_err/h and
    M_unltd = M_base: ask F = (0, 190) N, M = (9.81, 9.81) N·m (ZMP z = (−0.02, −0.02) m) in a diamond
    |x| + |y| ≤ 0.05 m, μ F_z = 147.15 N. The friction box is (0, 147.15) N (the asked force's direction):
    friction clamps F to (0, 147.15) and the pendulum's moment follows, which puts the ZMP at
    b = (−0.02, z_l + h (190 − 147.15) / F_z), above the diamond (friction and polygon both bind); the
    flywheel takes the cut to b's nearest point q of the diamond's edge y − x = 0.05:
    q = b − (b_y − b_x − 0.05)/2 · (−1, 1) (per plane the corner of Fig. 10 would have put the ZMP at
    (−0.02, 0.03), a flywheel distance 0.011 m against 0.011/√2 m)."""
    n, fz = 3, MASS * G
    force, base = np.zeros((n, 2)), np.zeros((n, 2))
    force[0] = (0.0, 190.0)
    base[0] = (9.81, 9.81)
    diamond = np.array([[0.05, 0.0], [0.0, 0.05], [-0.05, 0.0], [0.0, -0.05]])
    inputs = LoopInputs(t=np.arange(n) / RATE, fz=np.full(n, fz), force=force, moment_error=np.zeros((n, 2)),
                        moment_base=base, zmp=np.zeros((n, 2)), polygons=[diamond] * n, mass=MASS, friction=MU)
    result = run_loop(inputs, MODELS, CONFIG, "ff3")
    mu_fz = MU * fz
    b = np.array([-0.02, -0.02 + PLANE.h * (190.0 - mu_fz) / fz])
    q = b - (b[1] - b[0] - 0.05) / 2.0 * np.array([-1.0, 1.0])
    np.testing.assert_allclose(result.force[0], [0.0, mu_fz], atol=1e-9)
    # the bound the 2-D Fig. 10 rule's ties needed (a slide of √(2 ε d*), ε = 1e-14 m), kept: the nearest
    # point is exact to rounding, well within it
    slide = np.sqrt(2.0 * 1e-14 * np.hypot(*(b - q)))
    np.testing.assert_allclose(result.moment[0], -q * fz, atol=fz * slide)
    assert signed_distance(modified_zmp(inputs, result)[0], diamond) == pytest.approx(0.0, abs=1e-12)
    # the shares, and the models' first step: x_1 = dt² (M_pend / m_p) / h, θ_1 = dt² M_wheel / I
    dt = 1.0 / RATE
    pend = PLANE.h * (mu_fz - 190.0)  # M_pend_stab_ltd = h (F_ltd − F_bias), F_bias = 190
    wheel = -q * fz - 9.81 - np.array([0.0, pend])  # M_wheel_stab_ltd = M_ltd − M_base − M_pend_stab_ltd
    assert np.hypot(*wheel) == pytest.approx(fz * np.hypot(*(b - q)), rel=1e-9)  # F_z ‖b − q‖, q within ε
    assert result.pendulum[1, 1] == pytest.approx(dt**2 * pend / PLANE.m_p / PLANE.h, rel=1e-9)
    np.testing.assert_allclose(result.flywheel[1], dt**2 * wheel / PLANE.I, atol=dt**2 * fz * slide / PLANE.I)
    np.testing.assert_allclose(result.pendulum[:, 0], 0.0, atol=1e-15)  # the sagittal force asked nothing


def test_ff3_gives_what_the_polygon_cuts_to_the_flywheel():
    """Friction never binding (μ = 10⁶) and the square binding: FF-3's ZMP stays in the square, on its edge
    where it binds, with the force as asked, so its pendulum is FF-1's (which limits nothing) and the
    flywheel alone takes the cut (limiter.limit_support). Fig. 10 would push the pendulum instead, which
    gives the cut back later, wherever the asked ZMP then is."""
    inputs = scenario(friction=1e6)
    ff1, ff3 = (run_loop(inputs, MODELS, CONFIG, variant) for variant in ("ff1", "ff3"))
    assert zmp_depth(inputs, ff1).min() < -1e-3  # unlimited, the ZMP leaves the square
    depth = zmp_depth(inputs, ff3)
    assert np.all(depth >= -1e-12) and depth.min() == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(ff3.pendulum, ff1.pendulum, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(ff3.force, ff1.force, rtol=1e-12, atol=1e-12)
    assert np.abs(ff3.flywheel[:, 0]).max() > 1e-3


# --- no limit binding: the three variants agree -----------------------------------------------


def test_variants_agree_when_nothing_binds():
    inputs = dataclasses.replace(scenario(friction=1e6), polygons=[square(1e3)] * len(scenario().t))
    results = {v: run_loop(inputs, MODELS, CONFIG, v) for v in VARIANTS}
    reference = results["ff1"]
    assert np.abs(reference.pendulum).max() > 1e-3  # the pendulum did work
    for variant in ("ff2", "ff3"):
        result = results[variant]
        for name in ("pendulum", "moment", "force"):
            np.testing.assert_allclose(getattr(result, name), getattr(reference, name), rtol=1e-10, atol=1e-12,
                                       err_msg=f"{variant} {name}")
        np.testing.assert_allclose(result.flywheel, 0.0, atol=1e-12)


# --- flight --------------------------------------------------------------------------------


def flight_inputs(consistent: bool) -> tuple[LoopInputs, np.ndarray]:
    """Stance, a flight phase 1.0–1.3 s (polygon None), stance again.

    The detailed model's horizontal force is 0 in flight. consistent: F_z and the moment error are 0
    there too (free flight); otherwise F_z stays m g and the moment error goes on (only the contact
    flags say flight, and they decide, not F_z).
    """
    base = scenario(half=0.1, error_peak=15.0, error_width=0.4)
    t = base.t
    flight = (t >= 1.0) & (t < 1.3)
    fz, force, error = base.fz.copy(), base.force.copy(), base.moment_error.copy()
    error[:, 0] += 3.0 * bump(t, 0.8, 0.8)  # still going on in flight
    force[flight] = 0.0
    if consistent:
        fz[flight], error[flight] = 0.0, 0.0
    polygons = [None if f else p for f, p in zip(flight, base.polygons)]
    inputs = dataclasses.replace(base, fz=fz, force=force, moment_error=error, polygons=polygons)
    return inputs, flight


@pytest.mark.parametrize("consistent", [True, False], ids=["free-flight", "flags-only"])
def test_flight_declares_nothing_ff3(consistent):
    inputs, flight = flight_inputs(consistent)
    result = run_loop(inputs, MODELS, CONFIG, "ff3")
    assert np.all(result.force[flight] == 0.0)
    assert np.all(result.moment[flight] == 0.0)
    assert np.any(result.moment[~flight] != 0.0)
    assert np.abs(result.pendulum[flight]).max() > 1e-4  # the models are not reset in flight


def test_flight_declares_nothing_ff2_in_free_flight():
    inputs, flight = flight_inputs(consistent=True)
    result = run_loop(inputs, MODELS, CONFIG, "ff2")
    assert np.all(result.force[flight] == 0.0)
    assert np.all(result.moment[flight] == 0.0)
    # with no force and no gravity the pendulum coasts: ẍ = 0 in flight
    accel = second_difference(result.pendulum, 1.0 / RATE)
    np.testing.assert_allclose(accel[flight[:-1]], 0.0, atol=1e-9)
    ff1 = run_loop(inputs, MODELS, CONFIG, "ff1")
    assert np.any(ff1.moment[flight] != 0.0)  # FF-1 ignores the limits in flight too


def test_flight_ff2_flags_only_zero_force_moment_follows():
    """FF-2 has no moment limit: with F forced to 0 the pendulum's moment is −h F_bias (Eq. 6–8)."""
    inputs, flight = flight_inputs(consistent=False)
    result = run_loop(inputs, MODELS, CONFIG, "ff2")
    assert np.all(result.force[flight] == 0.0)
    expected = -PLANE.h * bias_of(inputs, result)
    np.testing.assert_allclose(result.moment[flight], expected[flight], atol=1e-9)


# --- the divergence guard ------------------------------------------------------------------


def diverging_inputs() -> LoopInputs:
    base = scenario(friction=0.01)
    error = np.zeros_like(base.moment_error)
    error[(base.t >= 0.5) & (base.t < 2.5), 0] = 2000.0
    return dataclasses.replace(base, moment_error=error)


@pytest.mark.parametrize("variant", VARIANTS)
def test_divergence_guard(variant):
    inputs = diverging_inputs()
    with pytest.raises(DivergenceError) as caught:
        run_loop(inputs, MODELS, CONFIG, variant, stage="fb")
    error = caught.value
    assert error.stage == "fb"
    assert error.exit_code == 3
    assert 0.5 <= error.t < 2.5 and error.t in inputs.t
    keys = {"pendulum": "max_pendulum", "flywheel": "max_flywheel"}
    kind = "pendulum" if "pendulum" in error.quantity else "flywheel"
    assert error.quantity in (f"sagittal {kind} displacement", f"sagittal {kind} inclination")
    assert keys[kind] in str(error)
    assert "stage fb" in str(error)
    if variant != "ff3":
        assert kind == "pendulum"

    partial = error.partial
    assert isinstance(partial, LoopResult)
    # error.t is the first time a state is beyond its bound; partial covers the samples before it.
    k = int(np.nonzero(inputs.t == error.t)[0][0]) - 1
    for name in ("pendulum", "flywheel", "moment", "force"):
        assert getattr(partial, name).shape == (k + 1, 2)

    # the same run without bounds: partial is its prefix, and its state is beyond the bound just after t
    unbounded = dataclasses.replace(CONFIG, max_pendulum=1e12, max_flywheel=1e12)
    full = run_loop(inputs, MODELS, unbounded, variant)
    bound = {"pendulum": CONFIG.max_pendulum, "flywheel": CONFIG.max_flywheel}[kind]
    states = getattr(full, kind)[:, 0]
    assert np.all(np.abs(states[: k + 1]) <= bound)
    assert abs(states[k + 1]) > bound
    limiter = variant == "ff3"  # friction binds (0.01)
    for name in ("pendulum", "flywheel"):  # partial: the rows before the divergence
        assert_loop_floats(getattr(partial, name), getattr(full, name)[: k + 1], limiter=limiter)
    for name in ("moment", "force"):  # every row complete, both planes
        assert_loop_floats(getattr(partial, name), getattr(full, name)[: k + 1], limiter=limiter)


def test_unknown_variant():
    with pytest.raises(ValueError, match="ff4"):
        run_loop(scenario(), MODELS, CONFIG, "ff4")


def test_divergence_partial_last_row_complete():
    inputs = diverging_inputs()
    with pytest.raises(DivergenceError) as caught:
        run_loop(inputs, MODELS, CONFIG, "ff1")
    partial = caught.value.partial
    unbounded = dataclasses.replace(CONFIG, max_pendulum=1e12, max_flywheel=1e12)
    full = run_loop(inputs, MODELS, unbounded, "ff1")
    k = len(partial.moment) - 1
    assert_loop_floats(partial.moment, full.moment[: k + 1])
    assert_loop_floats(partial.force, full.force[: k + 1])


# --- the loop's arithmetic, against the module docstring's equations written out here ---------------


def reference_limit_both(f, m, h, fz, mu_fz, zmp, polygon):
    """FF-3's limiter of both planes called as itself: limit_support for every supported sample (lists
    [sagittal, lateral])."""
    f_s, m_s, f_l, m_l = limit_support(f[0], m[0], f[1], m[1], h[0], h[1], fz, mu_fz, zmp[0], zmp[1],
                                      PreparedPolygon(polygon))
    return [f_s, f_l], [m_s, m_l]


def reference_loop(inputs, models, config, variant, start=None):
    """The module docstring's equations one plane at a time, with PlaneState, Stabilizer,
    pendulum_acceleration and the generic limits (no divergence guard)."""
    n, planes = len(inputs.t), [models.sagittal, models.lateral]
    dt = float((inputs.t[-1] - inputs.t[0]) / (n - 1))
    pid = Stabilizer(config.pendulum_frequency, config.pendulum_damping, config.pendulum_integral)
    pd = Stabilizer(config.flywheel_frequency, config.flywheel_damping)
    start = start or LoopState.at_rest()
    pendulums = [dataclasses.replace(state) for state in start.pendulums]
    flywheels = [dataclasses.replace(state) for state in start.flywheels]
    out = {name: np.zeros((n, 2)) for name in ("pendulum", "flywheel", "moment", "force")}
    for k in range(n):
        fz = float(inputs.fz[k])
        g = max(fz / inputs.mass, 0.0)
        polygon = inputs.polygons[k]
        supported = polygon is not None and fz > 0.0
        bias, f, m = [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]
        error, base = inputs.moment_error[k].tolist(), inputs.moment_base[k].tolist()
        for j, (model, x, w) in enumerate(zip(planes, pendulums, flywheels)):
            out["pendulum"][k, j], out["flywheel"][k, j] = x.current, w.current
            stab = pid.pendulum_moment(x.current, x.rate(dt), x.integral, model.m_p, model.h, g)
            wheel = pd.flywheel_moment(w.current, w.rate(dt), model.I) if variant == "ff3" else 0.0
            bias[j] = float(inputs.force[k, j]) + (model.m_p * g * x.current - error[j]) / model.h  # Eq. 6
            f[j] = stab / model.h + bias[j]  # Eq. 7
            m[j] = base[j] + stab + wheel
        if variant == "ff2":
            half = friction_boxes(f[0], f[1], inputs.friction * fz) if supported else (0.0, 0.0)
            f = [limit_force(f[j], -half[j], half[j]) for j in range(2)]
        elif variant == "ff3":
            f, m = (reference_limit_both(f, m, [model.h for model in planes], fz, inputs.friction * fz,
                                         inputs.zmp[k].tolist(), polygon) if supported else ([0.0, 0.0], [0.0, 0.0]))
        for j, (model, x, w) in enumerate(zip(planes, pendulums, flywheels)):
            stab = model.h * (f[j] - bias[j])  # Eq. 8
            wheel = m[j] - base[j] - stab if variant == "ff3" else 0.0  # Eq. 14
            out["moment"][k, j], out["force"][k, j] = base[j] + stab + wheel, f[j]  # Eq. 13
            x.advance(pendulum_acceleration(x.current, -error[j] + stab, model.m_p, model.h, g), dt)
            w.advance(wheel / model.I, dt)
    return out, LoopState((*pendulums,), (*flywheels,))


def bits(array):
    """Floats as bit patterns: equal bits, not just equal values (signed zeros told apart)."""
    return np.ascontiguousarray(array, dtype=float).view(np.int64)


def assert_loop_floats(got, expected, err_msg="", limiter=False):
    """Loop outputs against the Python reference's arithmetic: from the reference bit for bit (the same
    operations); from the compiled loop to tolerances.LOOP_RTOL and LOOP_ATOL (``limiter``: where FF-3's 2-D
    limiter binds, LIMITER_RTOL and LIMITER_ATOL)."""
    if compiled_loop.ENABLED:
        rtol, atol = (LIMITER_RTOL, LIMITER_ATOL) if limiter else (LOOP_RTOL, LOOP_ATOL)
        assert_loop_close(got, expected, err_msg, rtol=rtol, atol=atol)
    else:
        np.testing.assert_array_equal(bits(got), bits(expected), err_msg=err_msg)


def assert_same_floats(result, expected):
    for name in ("pendulum", "flywheel", "moment", "force"):
        assert_loop_floats(getattr(result, name), expected[name], err_msg=name)


def loop_cases():
    """Inputs where the limits bind (friction, square, diamond), with flight, off-centre ZMP and base moment."""
    binding = scenario()
    diamond = np.array([[0.06, 0.0], [0.0, 0.06], [-0.06, 0.0], [0.0, -0.06]])
    flight, _ = flight_inputs(consistent=False)
    free, _ = flight_inputs(consistent=True)
    n = len(binding.t)
    shifted = dataclasses.replace(binding, zmp=np.column_stack([0.01 * np.sin(binding.t), np.full(n, -0.005)]),
                                  moment_base=0.2 * binding.moment_error[::-1],
                                  polygons=[diamond if k % 50 < 25 else square(HALF) for k in range(n)])
    return {"binding": binding, "flight": flight, "free-flight": free, "shifted": shifted}


@pytest.mark.parametrize("variant", VARIANTS)
@pytest.mark.parametrize("case", ["binding", "flight", "free-flight", "shifted"])
def test_loop_is_the_equations(variant, case):
    """The loop is the module docstring's equations written out with the models' objects (reference_loop):
    the reference the same floats, the compiled loop to tolerances (assert_loop_floats)."""
    inputs = loop_cases()[case]
    expected, state = reference_loop(inputs, MODELS, CONFIG, variant)
    result = run_loop(inputs, MODELS, CONFIG, variant, snapshot=len(inputs.t))
    assert_same_floats(result, expected)
    if compiled_loop.ENABLED:
        assert_states_close(result.state, state)
    else:
        assert result.state == state


def test_loop_with_numpy_scalar_models_and_a_moving_start():
    """identify() gives h as a numpy scalar (the loop takes its float: the same bits); a start state not at rest."""
    inputs = loop_cases()["shifted"]
    plane = PlaneModel(m_p=np.float64(40.0), h=np.float64(0.7), I=2.0, C=-0.14)
    models = CompensationModels(sagittal=plane, lateral=dataclasses.replace(plane, h=np.float64(0.66)), provenance={})
    start = LoopState((PlaneState(0.001, 0.0012, 0.0003), PlaneState(-0.002, -0.0021, 0.0)),
                      (PlaneState(0.01, 0.011, 0.002), PlaneState(0.0, -0.001, -0.0001)))
    expected, _ = reference_loop(inputs, models, CONFIG, "ff3", start)
    assert_same_floats(run_loop(inputs, models, CONFIG, "ff3", start=start), expected)
    assert np.abs(expected["flywheel"]).max() > 0.01  # the flywheel moved: its terms count


@pytest.mark.parametrize("variant", VARIANTS)
def test_loop_in_two_pieces_is_one_run(variant):
    """run_loop to a snapshot, then on from its state (what the windows do), is the one run, bit for bit.

    On a dyadic time grid: run_loop takes Δt = (t_last − t_0) / (N − 1) of the rows it is given,
    which on a grid like k / 200 can differ by an ulp between a tail and the whole."""
    inputs = loop_cases()["flight"]  # limits binding, and a flight phase (samples 200–259)
    n = len(inputs.t)
    inputs = dataclasses.replace(inputs, t=np.arange(n) / 256.0)
    whole = run_loop(inputs, MODELS, CONFIG, variant, snapshot=n)
    for cut in (1, 123, 230, 260, n - 2):
        first = run_loop(inputs, MODELS, CONFIG, variant, snapshot=cut)
        rest = run_loop(inputs.tail(cut), MODELS, CONFIG, variant, start=first.state, snapshot=n - cut)
        for name in ("pendulum", "flywheel", "moment", "force"):
            joined = np.concatenate([getattr(first, name)[:cut], getattr(rest, name)])
            np.testing.assert_array_equal(bits(joined), bits(getattr(whole, name)), err_msg=f"{name} cut {cut}")
        assert rest.state == whole.state
        # the snapshot is the state before sample `cut`: its current and previous values are the outputs'
        for j in range(2):
            assert first.state.pendulums[j].current == whole.pendulum[cut, j]
            assert first.state.pendulums[j].previous == whole.pendulum[cut - 1, j]
            assert first.state.flywheels[j].current == whole.flywheel[cut, j]
    assert run_loop(inputs, MODELS, CONFIG, variant, snapshot=0).state == LoopState.at_rest()
    assert run_loop(inputs, MODELS, CONFIG, variant).state is None


# --- FF-3's fast path: the limiter's answer where nothing needs limiting --------------------------------


def limiter_cases(rng, count):
    """(F, M, h, F_z, μF_z, ZMP, polygon) for FF-3's limiter: random, and on every boundary it tests.

    Dyadic coordinates and F_z = 512 N make the boundary constructions exact: F on the friction disc's
    edge, the asked ZMP on a vertex or between two."""
    polygons = [square(HALF), np.array([[0.06, 0.0], [0.0, 0.06], [-0.06, 0.0], [0.0, -0.06]]),
                np.array([[0.0, 0.0], [0.25, 0.0], [0.25, 0.125], [0.125, 0.25], [0.0, 0.125]]),
                np.array([[0.0625, 0.03125]])]
    for i in range(count):
        polygon = polygons[i % len(polygons)] if i % 3 else (rng.normal(size=(6, 2)) * 0.1)[[0, 1, 2]]
        dyadic = i % 2 == 0
        fz = 512.0 if dyadic else float(rng.uniform(50.0, 1200.0))
        mu_fz = fz * (0.5 if dyadic else float(rng.uniform(0.05, 1.0)))
        zmp = (np.round(rng.normal(size=2) * 0.05 * 256) / 256).tolist()
        h = [float(rng.choice([0.0, 0.25, 0.7])) if dyadic else float(rng.uniform(0.2, 1.2)) for _ in range(2)]
        angle = float(rng.uniform(-np.pi, np.pi))
        radius = mu_fz * float(rng.choice([0.0, 0.5, 1.0, 1.0 - 1e-16, 1.0 + 1e-16, 2.0]))
        f = [radius * math.cos(angle), radius * math.sin(angle)]
        if i % 7 == 0:
            f = [float(rng.choice([mu_fz, -mu_fz])), 0.0]  # on the disc, along an axis
        point = np.asarray(polygon)[int(rng.integers(len(polygon)))]
        target = point + (rng.normal(size=2) * 0.02 if i % 5 else 0.0)  # a vertex, or near one
        m = [(zmp[0] - float(target[0])) * fz, (zmp[1] - float(target[1])) * fz]
        if i % 11 == 0 and len(polygon) > 1:  # the asked ZMP on the middle of an edge
            target = (point + np.asarray(polygon)[(int(rng.integers(len(polygon))))]) / 2.0
            m = [(zmp[0] - float(target[0])) * fz, (zmp[1] - float(target[1])) * fz]
        yield f, m, h, fz, mu_fz, zmp, polygon


@pytest.mark.slow
def test_fast_path_is_case_1(monkeypatch):
    """FF-3's limiter returns its inputs, untouched and without the geometry, exactly when the asked ZMP is in
    the polygon and the force in its friction box; a force outside its box is clamped to it; in between (the
    force inside, the ZMP outside) the force is the asked one and the ZMP the polygon's nearest point."""
    from gaitfix.geometry import nearest
    rng = np.random.default_rng(11)
    fast = limited = cut = 0
    for f, m, h, fz, mu_fz, zmp, polygon in limiter_cases(rng, 6000):
        prepared = PreparedPolygon(polygon)
        got = limit_support(f[0], m[0], f[1], m[1], h[0], h[1], fz, mu_fz, zmp[0], zmp[1], prepared)
        z = (zmp[0] - m[0] / fz, zmp[1] - m[1] / fz)
        half = friction_boxes(f[0], f[1], mu_fz)
        in_box = all(-half[j] <= f[j] <= half[j] for j in range(2))
        near = nearest.nearest_point(prepared.vertices or [tuple(zmp)], prepared.area2, *z)
        case_1 = in_box and near == z
        if not in_box:
            assert [got[0], got[2]] == [min(max(f[j], -half[j]), half[j]) for j in range(2)]
        if case_1:
            assert bits(got).tolist() == bits([f[0], m[0], f[1], m[1]]).tolist()
            fast += 1
        else:
            limited += 1
        if in_box and not case_1:
            assert bits([got[0], got[2]]).tolist() == bits(f).tolist()  # the pendulum's force as asked
            assert zmp[0] - got[1] / fz == pytest.approx(near[0], abs=1e-12)
            assert zmp[1] - got[3] / fz == pytest.approx(near[1], abs=1e-12)
            cut += 1
    assert fast > 1000 and limited > 3000 and cut > 500  # every way taken, many times
