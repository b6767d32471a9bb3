"""Tests of the compensation models (Takenaka 2009, Eq. 1–5) and their stabilisers, against closed forms.

The models are stepped with :meth:`PlaneState.advance` (Störmer–Verlet,
``x_{k+1} = 2 x_k − x_{k−1} + Δt² a_k``), exactly as
:mod:`gaitfix.compensation.loop.reference` steps them; the reference
solutions are analytic (cosh/sinh, parabola, matrix exponential of the
closed loop's companion matrix).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import expm

from gaitfix.compensation.loop.models import PlaneState, Stabilizer, pendulum_acceleration

G = 9.81  # [m/s²]
M_P, H = 40.0, 0.7  # pendulum mass [kg], height [m]
OMEGA = math.sqrt(G / H)  # pendulum's open-loop rate [1/s]
INERTIA = 2.0  # flywheel [kg m²]


# --- open-loop pendulum: x(t) = x0 cosh(ωt) + (v0/ω) sinh(ωt) -------------------------------


def pendulum_closed_form(t, x0, v0):
    return x0 * np.cosh(OMEGA * t) + v0 / OMEGA * np.sinh(OMEGA * t)


def free_pendulum(x0: float, v0: float, dt: float, duration: float) -> np.ndarray:
    """Verlet trajectory from x0 with rate v0; started with the second-order Taylor value at −dt."""
    state = PlaneState(previous=x0 - v0 * dt + 0.5 * OMEGA**2 * x0 * dt * dt, current=x0)
    xs = [state.current]
    for _ in range(round(duration / dt)):
        state.advance(pendulum_acceleration(state.current, 0.0, M_P, H, G), dt)
        xs.append(state.current)
    return np.array(xs)


def test_pendulum_acceleration_is_eq1():
    # m_p h ẍ = m_p g x + M  →  ẍ = (g x + M / m_p) / h
    assert pendulum_acceleration(0.02, 0.0, M_P, H, G) == pytest.approx(G * 0.02 / H, rel=1e-15)
    assert pendulum_acceleration(0.0, 28.0, M_P, H, G) == pytest.approx(1.0, rel=1e-15)  # 28 / (40 · 0.7)
    assert pendulum_acceleration(0.01, -3.924, M_P, H, G) == pytest.approx(0.0, abs=1e-15)  # M = −m_p g x
    # equilibrium under a constant moment: x = −M / (m_p g)
    assert pendulum_acceleration(-10.0 / (M_P * G), 10.0, M_P, 1.3, G) == pytest.approx(0.0, abs=1e-15)


@pytest.mark.parametrize("x0, v0", [(0.02, 0.0), (0.02, 0.1), (-0.01, 0.05), (0.0, -0.2)])
def test_free_pendulum_matches_cosh_sinh_to_second_order(x0, v0):
    duration, dt = 1.0, 0.005
    t = np.arange(round(duration / dt) + 1) * dt
    exact = pendulum_closed_form(t, x0, v0)
    scale = np.max(np.abs(exact))
    error = np.max(np.abs(free_pendulum(x0, v0, dt, duration) - exact))
    # Verlet's global error is (ω dt)² ω T / 24 · |x| ≈ 5e-5 relative here; bound 1e-3 relative.
    assert error < 1e-3 * scale
    # second order: halving dt cuts the error by 4 (3.6 … 4.4)
    fine = free_pendulum(x0, v0, dt / 2, duration)[::2]
    ratio = error / np.max(np.abs(fine - exact))
    assert 3.6 < ratio < 4.4


def test_free_pendulum_end_value_1s():
    x0, v0, dt = 0.02, 0.1, 0.005
    end = free_pendulum(x0, v0, dt, 1.0)[-1]
    exact = x0 * math.cosh(OMEGA) + v0 / OMEGA * math.sinh(OMEGA)  # 0.98668 m
    assert end == pytest.approx(exact, rel=1e-4)
    assert abs(end - exact) > 0  # not exact: Verlet has an O(dt²) phase error


# --- flywheel with a constant moment: θ(t) = ½ (M / I) t² ----------------------------------


@pytest.mark.parametrize("moment, dt", [(5.0, 0.005), (-12.0, 0.01), (0.3, 0.001)])
def test_flywheel_constant_moment_exact_with_exact_start(moment, dt):
    """Started with θ(−dt) = ½ α dt², Verlet is exact for a constant acceleration α."""
    alpha, n = moment / INERTIA, 400
    state = PlaneState(previous=0.5 * alpha * dt * dt, current=0.0)
    for k in range(1, n + 1):
        state.advance(moment / INERTIA, dt)
        t = k * dt
        assert state.current == pytest.approx(0.5 * alpha * t * t, rel=1e-9, abs=1e-15)
        # the backward-difference rate is the exact rate at t − dt/2
        assert state.rate(dt) == pytest.approx(alpha * (t - dt / 2), rel=1e-9, abs=1e-12)


@pytest.mark.parametrize("moment, dt", [(5.0, 0.005), (-12.0, 0.01)])
def test_flywheel_constant_moment_from_rest_convention(moment, dt):
    """The loop's start-up convention: PlaneState() at rest (θ_{−1} = θ_0 = 0, backward rate 0).

    Then θ_k = α dt² k (k+1) / 2 = ½ α t_k t_{k+1} = ½ α (t_k + dt/2)² − α dt²/8 exactly: the
    parabola started half a step early; the backward rate at k is α t_k exactly, and
    ``integral`` is the rectangle sum Σ_{i<k} θ_i dt.
    """
    alpha, n = moment / INERTIA, 300
    state = PlaneState()
    assert (state.previous, state.current, state.integral, state.rate(dt)) == (0.0, 0.0, 0.0, 0.0)
    history = [0.0]
    for k in range(1, n + 1):
        state.advance(moment / INERTIA, dt)
        history.append(state.current)
        t = k * dt
        assert state.current == pytest.approx(0.5 * alpha * t * (t + dt), rel=1e-9)
        assert state.current != pytest.approx(0.5 * alpha * t * t, rel=1e-6)  # not the t=0 parabola
        assert state.rate(dt) == pytest.approx(alpha * t, rel=1e-9)
        assert state.integral == pytest.approx(dt * sum(history[:-1]), rel=1e-9, abs=1e-18)


def test_advance_is_the_central_difference():
    state = PlaneState(previous=0.3, current=0.5, integral=0.1)
    state.advance(2.0, 0.1)
    assert state.previous == 0.5
    assert state.current == pytest.approx(2 * 0.5 - 0.3 + 0.01 * 2.0, rel=1e-15)
    assert state.integral == pytest.approx(0.1 + 0.5 * 0.1, rel=1e-15)
    assert state.rate(0.1) == pytest.approx((0.72 - 0.5) / 0.1, rel=1e-12)


# --- the stabilisers ------------------------------------------------------------------------


def gains_of(stabilizer: Stabilizer) -> tuple[float, float, float]:
    """(k_p, k_d, k_i) of M_stab = −m_p h (k_p x + k_d ẋ + k_i ∫x) − m_p g x, probed by linearity."""
    def probe(x, rate, integral):
        return -(stabilizer.pendulum_moment(x, rate, integral, M_P, H, G) + M_P * G * x) / (M_P * H)

    return probe(1.0, 0.0, 0.0), probe(0.0, 1.0, 0.0), probe(0.0, 0.0, 1.0)


@pytest.mark.parametrize("w, zeta, a", [(3.0, 1.0, 1.5), (3.0, 1.0, 0.0), (5.0, 0.5, 2.0), (2.0, 0.8, 4.0)])
def test_pendulum_stabiliser_places_the_designed_poles(w, zeta, a):
    k_p, k_d, k_i = gains_of(Stabilizer(w, zeta, a))
    # closed loop on ∫x: s³ + k_d s² + k_p s + k_i = (s + a)(s² + 2ζω s + ω²)
    designed = np.polymul([1.0, a], [1.0, 2 * zeta * w, w * w])
    np.testing.assert_allclose([1.0, k_d, k_p, k_i], designed, rtol=1e-12, atol=1e-12)
    poles = np.sort_complex(np.roots([1.0, k_d, k_p, k_i]))
    expected = np.sort_complex(np.concatenate([[-a], np.roots([1.0, 2 * zeta * w, w * w])]))
    np.testing.assert_allclose(poles, expected, atol=1e-5)  # double roots: only ~sqrt(eps) accurate


def test_flywheel_stabiliser_is_the_pd():
    s = Stabilizer(3.0, 0.7)
    assert s.flywheel_moment(0.1, 0.0, INERTIA) == pytest.approx(-INERTIA * 9.0 * 0.1, rel=1e-15)
    assert s.flywheel_moment(0.0, 0.5, INERTIA) == pytest.approx(-INERTIA * 2 * 0.7 * 3.0 * 0.5, rel=1e-15)


@pytest.mark.parametrize("w, zeta, a", [(3.0, 1.0, 1.5), (4.0, 0.5, 0.0), (2.5, 0.8, 0.3)])
def test_stabiliser_gains_place_the_poles(w, zeta, a):
    """(k_p, k_d, k_i) are the coefficients of (s + a)(s² + 2ζω s + ω²); the flywheel's (ω², 2ζω) of s² + 2ζω s + ω²."""
    stabilizer = Stabilizer(w, zeta, a)
    k_p, k_d, k_i = stabilizer.pendulum_gains()
    np.testing.assert_allclose([1.0, k_d, k_p, k_i], np.polymul([1.0, a], [1.0, 2 * zeta * w, w * w]), rtol=1e-15)
    np.testing.assert_allclose([1.0, *stabilizer.flywheel_gains()[::-1]], [1.0, 2 * zeta * w, w * w], rtol=1e-15)
    # the moments are the gains' PID and PD: M = −m_p h (k_p x + k_d ẋ + k_i ∫x) − m_p g x, −I (ω² θ + 2ζω θ̇)
    x, rate, integral = 0.013, -0.21, 0.004
    expected = -M_P * H * (k_p * x + k_d * rate + k_i * integral) - M_P * G * x
    assert stabilizer.pendulum_moment(x, rate, integral, M_P, H, G) == pytest.approx(expected, rel=1e-14)
    assert stabilizer.flywheel_moment(x, rate, INERTIA) == pytest.approx(
        -INERTIA * (w * w * x + 2 * zeta * w * rate), rel=1e-14)


def closed_loop(stabilizer, dt, duration, x0, error=0.0):
    """Pendulum + stabiliser as in run_loop: M_pend = −M_err + M_stab(x_k, backward rate, Σ_{i<k} x_i dt)."""
    state = PlaneState(previous=x0, current=x0)  # at rest at x0, integral 0
    xs, moments = [], []
    for _ in range(round(duration / dt) + 1):
        xs.append(state.current)
        stab = stabilizer.pendulum_moment(state.current, state.rate(dt), state.integral, M_P, H, G)
        moments.append(stab)
        state.advance(pendulum_acceleration(state.current, -error + stab, M_P, H, G), dt)
    return np.array(xs), np.array(moments), state


def closed_loop_reference(stabilizer, t, x0):
    """x(t) of x''' + (2ζω+a) x'' + (ω²+2ζωa) x' + aω² x = 0 (on z = ∫x), z(0) = 0, x(0) = x0, ẋ(0) = 0."""
    w, zeta, a = stabilizer.frequency, stabilizer.damping, stabilizer.integral
    k_p, k_d, k_i = w * w + 2 * zeta * w * a, 2 * zeta * w + a, a * w * w
    companion = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-k_i, -k_p, -k_d]])
    step = expm(companion * (t[1] - t[0]))
    state, out = np.array([0.0, x0, 0.0]), []
    for _ in t:
        out.append(state[1])
        state = step @ state
    return np.array(out)


@pytest.mark.parametrize("w, zeta, a", [(3.0, 1.0, 1.5), (4.0, 0.5, 1.0)])
def test_stabilised_pendulum_follows_the_designed_closed_loop(w, zeta, a):
    stabilizer, x0, duration = Stabilizer(w, zeta, a), 0.01, 4.0
    errors = []
    for dt in (0.005, 0.0025):
        xs, _, _ = closed_loop(stabilizer, dt, duration, x0)
        t = np.arange(len(xs)) * dt
        errors.append(np.max(np.abs(xs - closed_loop_reference(stabilizer, t, x0))))
    # The stabiliser reads the causal backward-difference rate (a lag of dt/2), so the loop is
    # first order in dt: ~0.7 % of x0 at 200 Hz, halved at 400 Hz.
    assert errors[0] < 0.02 * x0
    assert 1.7 < errors[0] / errors[1] < 2.3


def test_stabilised_pendulum_settles_when_the_poles_say():
    """Poles −3, −3, −1.5 (the config defaults): the tail is c·e^{−1.5 t}; |x| < 1e-4 x0 after t_s."""
    stabilizer, x0, dt, duration = Stabilizer(3.0, 1.0, 1.5), 0.01, 0.005, 10.0
    xs, _, _ = closed_loop(stabilizer, dt, duration, x0)
    t = np.arange(len(xs)) * dt
    reference = closed_loop_reference(stabilizer, t, x0)
    t_settle = t[np.nonzero(np.abs(reference) >= 1e-4 * x0)[0][-1]]  # ≈ 7.06 s
    assert 6.5 < t_settle < 7.5
    assert np.all(np.abs(xs[t >= 1.02 * t_settle]) < 1e-4 * x0)
    assert np.any(np.abs(xs[t >= 0.98 * t_settle]) >= 1e-4 * x0)
    # The slowest pole governs the tail: log-slope −a between 5 s and 9 s. The causal discrete
    # loop (backward rate, rectangle integral) moves that pole by O(dt): −1.551 at 200 Hz,
    # −1.523 at 400 Hz (the analytic reference gives −1.498 over the same window).
    slopes = []
    for step in (dt, dt / 2):
        fine, _, _ = closed_loop(stabilizer, step, 9.0, x0)
        i5, i9 = round(5.0 / step), round(9.0 / step)
        slopes.append(math.log(abs(fine[i9] / fine[i5])) / 4.0)
    i5, i9 = round(5.0 / dt), round(9.0 / dt)
    reference_slope = math.log(abs(reference[i9] / reference[i5])) / 4.0
    assert reference_slope == pytest.approx(-1.5, rel=0.002)
    assert slopes[0] == pytest.approx(-1.5, rel=0.05)
    assert 1.7 < (slopes[0] - reference_slope) / (slopes[1] - reference_slope) < 2.3  # first order


@pytest.mark.parametrize("error", [10.0, -25.0])
def test_pid_rejects_a_constant_moment_error(error):
    """PID: x → 0, ∫x → −M_err/(m_p h a ω²), M_stab → M_err (a ZMP shift of exactly the error)."""
    w, zeta, a = 3.0, 1.0, 1.5
    xs, moments, state = closed_loop(Stabilizer(w, zeta, a), 0.005, 20.0, 0.0, error)
    assert abs(xs[-1]) < 1e-6 * abs(error / (M_P * H * w * w))
    assert state.integral == pytest.approx(-error / (M_P * H * a * w * w), rel=1e-6)
    assert moments[-1] == pytest.approx(error, rel=1e-6)
    assert np.max(np.abs(xs)) > 1e-3 * abs(error) / (M_P * G)  # it did move on the way


@pytest.mark.parametrize("error", [10.0, -25.0])
def test_pd_leaves_the_steady_offset(error):
    """PD (a = 0): x → −M_err/(m_p h ω²) and M_stab → M_err (1 + g/(h ω²))."""
    w, zeta = 3.0, 1.0
    xs, moments, _ = closed_loop(Stabilizer(w, zeta, 0.0), 0.005, 20.0, 0.0, error)
    offset = -error / (M_P * H * w * w)  # −0.0397 m for 10 N·m
    assert xs[-1] == pytest.approx(offset, rel=1e-6)
    assert moments[-1] == pytest.approx(error * (1 + G / (H * w * w)), rel=1e-6)
    assert abs(offset) > 0.01  # a real offset, not rounding
