"""ZMP preview control of the cart-table model (gaitfix.generate.preview)."""

import numpy as np
import pytest

from gaitfix.generate.preview import cart_table, preview_control, preview_gains

DT = 0.005  # [s]
Z_C = 0.73  # [m]
G = 9.81  # [m/s²]


def step_reference(t_step: float = 2.0, duration: float = 6.0, height: float = 0.1) -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(int(round(duration / DT)) + 1) * DT
    return t, np.where(t >= t_step, height, 0.0)


def test_step_settles_and_zmp_tracks_outside_the_transition():
    t, ref = step_reference()
    x, xd, xdd, zmp = preview_control(ref, DT, Z_C)
    # Settles on the new value, at rest.
    assert x[-1] == pytest.approx(0.1, abs=1e-5)
    assert abs(xd[-1]) < 1e-4 and abs(xdd[-1]) < 1e-3
    # The cart moves before the step (the preview lead) ...
    assert x[t < 2.0].max() > 0.03
    # ... while its ZMP follows the reference within a few mm, except right at the jump.
    error = np.abs(zmp - ref)
    assert error[(t < 1.95) | (t > 2.1)].max() < 3e-3
    assert error[t > 2.5].max() < 1e-5


def test_output_zmp_is_the_cart_table_zmp_of_its_own_states():
    t, ref = step_reference()
    x, xd, xdd, zmp = preview_control(ref + 0.02 * np.sin(3 * t), DT, Z_C, g=G)
    assert np.array_equal(zmp, x - Z_C / G * xdd)


def test_states_follow_the_discrete_jerk_model():
    t, ref = step_reference()
    x, xd, xdd, _ = preview_control(ref, DT, Z_C)
    A, B, _ = cart_table(DT, Z_C)
    states = np.stack([x, xd, xdd], axis=1)
    jerk = np.diff(xdd) / DT  # u_k, piecewise constant
    predicted = states[:-1] @ A.T + jerk[:, None] * B
    assert np.allclose(predicted, states[1:], atol=1e-12)


def test_constant_reference_stays_exactly_at_rest():
    ref = np.full(400, 0.037)
    x, xd, xdd, zmp = preview_control(ref, DT, Z_C)
    assert np.all(x == 0.037) and np.all(xd == 0.0) and np.all(xdd == 0.0) and np.all(zmp == 0.037)


def test_gains_shape_and_decay():
    gains = preview_gains(DT, Z_C, horizon=1.6)
    assert len(gains.gd) == 320
    assert gains.gd[0] == -gains.gi
    assert gains.gi > 0
    assert abs(gains.gd[-1]) < 1e-2 * abs(gains.gd).max()  # the horizon covers the preview's reach


def test_end_of_reference_is_held_for_the_preview():
    t, ref = step_reference(t_step=2.0, duration=2.0 + DT)  # the step is the last sample
    x, *_ = preview_control(ref, DT, Z_C)
    assert x[-1] > 0.03  # the cart already moves towards the held final value


def test_deterministic():
    t, ref = step_reference()
    first = preview_control(ref, DT, Z_C)
    second = preview_control(ref.copy(), DT, Z_C)
    for a, b in zip(first, second):
        assert np.array_equal(a, b)


def test_bad_arguments():
    with pytest.raises(ValueError):
        preview_gains(0.0, Z_C)
    with pytest.raises(ValueError):
        preview_gains(DT, -1.0)


def test_shifting_the_reference_shifts_the_motion():
    t, ref = step_reference()
    x, xd, xdd, zmp = preview_control(ref, DT, Z_C)
    x5, xd5, xdd5, zmp5 = preview_control(ref + 5.0, DT, Z_C)
    assert np.allclose(x5 - 5.0, x, atol=1e-12) and np.allclose(zmp5 - 5.0, zmp, atol=1e-12)
    assert np.allclose(xd5, xd, atol=1e-12) and np.allclose(xdd5, xdd, atol=1e-10)
