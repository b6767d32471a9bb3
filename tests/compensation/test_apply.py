"""The modified pattern's CoM height hold (apply.hold_com_height, apply_modification)."""

import numpy as np
import pinocchio as pin
import pytest

from gaitfix.compensation import apply
from gaitfix.compensation.apply import (
    Modification,
    apply_modification,
    hold_com_height,
    modified_body,
)
from gaitfix.compensation.identify import identify
from gaitfix.dynamics.centroidal import evaluate
from gaitfix.kinematics.tree import UnsupportedModel


@pytest.fixture(scope="module")
def models(biped130):
    return identify(biped130)


@pytest.fixture(scope="module")
def walk(biped130, walk_pattern):
    """The walk's first 600 samples, their legs and detailed-model CoM heights."""
    pattern = walk_pattern.head(600)
    dynamics = evaluate(biped130, pattern)
    return pattern, dynamics.q, dynamics.com[:, 2]


def _modification(n: int, scale: float = 1.0) -> Modification:
    """A pendulum of a few mm and a flywheel of a few mrad in both planes, times ``scale``."""
    phase = np.linspace(0.0, 9.0, n)[:, None] + np.array([0.0, 1.3])
    zero = np.zeros((n, 2))
    return Modification(scale * 0.006 * np.sin(phase), scale * 0.004 * np.cos(phase), zero, zero)


def _pinocchio_check(robot, pattern, q, target) -> tuple[float, float]:
    """Largest CoM height error [m] and sole pose error [m, rad] of configurations q (N, nq), by Pinocchio."""
    model, data = robot.model, robot.model.createData()
    height, pose = 0.0, 0.0
    for k, qk in enumerate(q):
        height = max(height, abs(pin.centerOfMass(model, data, qk)[2] - target[k]))
        pin.framesForwardKinematics(model, data, qk)
        for side, leg in robot.legs.items():
            foot = pattern.foot(side)
            wanted = pin.SE3(pin.rpy.rpyToMatrix(foot.rpy[k]), foot.position[k])
            pose = max(pose, float(np.abs(pin.log6(data.oMf[leg.sole_frame].actInv(wanted)).vector).max()))
    return height, pose


def _held(robot, walk, models, scale=1.0, **options):
    pattern, q, height = walk
    body = pattern.replaced(**modified_body(pattern, _modification(len(pattern), scale), models))
    return body, hold_com_height(robot, body, height, guess=q, **options)


def test_the_modified_pattern_keeps_the_centre_of_mass_height(biped130, walk, models):
    """The CoM height of apply_modification's dynamics is the one asked for, to rounding (tolerance 1e-9 m),
    with the soles on the pattern's and only body_z changed; checked by Pinocchio."""
    pattern, q, height = walk
    modified, dynamics, hold = apply_modification(biped130, pattern, _modification(len(pattern)), models, height,
                                                  guess=q)
    assert np.max(np.abs(dynamics.com[:, 2] - height)) < 1e-13
    height_error, pose_error = _pinocchio_check(biped130, modified, dynamics.q, height)
    assert height_error < 1e-13 and pose_error < 1e-13
    moved = modified.columns["body_z"] - pattern.columns["body_z"]
    np.testing.assert_array_equal(hold.lift, moved)
    assert 1e-6 < np.max(np.abs(moved)) < 1e-2  # the horizontal motion did move the CoM vertically
    body = modified_body(pattern, _modification(len(pattern)), models)
    for name in ("body_x", "body_y", "body_roll", "body_pitch", "body_yaw"):
        np.testing.assert_array_equal(modified.columns[name], body[name])


def test_a_stage_started_from_the_previous_hold_takes_only_the_last_step(biped130, walk, models, monkeypatch):
    """The next stage's start is the previous hold moved by its rates: a body moved by ~µm starts within
    tolerance (one Newton step, the last), and ends where a cold start ends, to rounding."""
    calls = []
    solve = apply.hold_height

    def spy(*args, **kwargs):
        calls.append(solve(*args, **kwargs))
        return calls[-1]

    monkeypatch.setattr(apply, "hold_height", spy)
    _, (_, _, first) = _held(biped130, walk, models)
    _, (body, q, _) = _held(biped130, walk, models, scale=1.0005, start=first)
    assert calls[0].iterations.min() >= 1 and calls[1].iterations.max() == 0
    _, (cold, q_cold, _) = _held(biped130, walk, models, scale=1.0005)
    assert calls[2].iterations.min() >= 1
    np.testing.assert_allclose(body.columns["body_z"], cold.columns["body_z"], rtol=0, atol=1e-15)
    np.testing.assert_allclose(q, q_cold, rtol=0, atol=1e-14)


def test_samples_the_newton_does_not_hold_are_held_by_the_secant(biped130, walk, models, monkeypatch):
    """A sample the joint Newton reports unconverged goes to the secant iteration on body_z (legs by
    joint_trajectory); it reaches the height within the tolerance, the others are unchanged."""
    pattern, _, height = walk
    body, (held, q, _) = _held(biped130, walk, models)
    solve = apply.hold_height
    failed = np.arange(3, len(pattern), 50)

    def failing(*args, **kwargs):
        out = solve(*args, **kwargs)
        out.residual[failed] = np.inf
        return out

    monkeypatch.setattr(apply, "hold_height", failing)
    _, (patched, q_patched, hold) = _held(biped130, walk, models)
    kept = np.setdiff1d(np.arange(len(pattern)), failed)
    np.testing.assert_array_equal(q_patched[kept], q[kept])
    np.testing.assert_array_equal(patched.columns["body_z"][kept], held.columns["body_z"][kept])
    height_error, pose_error = _pinocchio_check(biped130, body.take(failed), q_patched[failed], height[failed])
    assert height_error <= 1e-9 and pose_error < 1e-12
    np.testing.assert_allclose(patched.columns["body_z"][failed], held.columns["body_z"][failed], rtol=0, atol=2e-9)
    assert np.all(hold.rates[..., failed] == 0.0)  # the next stage starts from those as they are


def test_a_model_without_batched_kinematics_is_held_by_the_secant(biped130, walk, models, monkeypatch):
    height = walk[2]

    def unsupported(*args, **kwargs):
        raise UnsupportedModel("test")

    monkeypatch.setattr(apply, "hold_height", unsupported)
    body, (_, q, hold) = _held(biped130, walk, models)
    height_error, pose_error = _pinocchio_check(biped130, body, q, height)
    assert height_error <= 1e-9 and pose_error < 1e-12
    _, (_, _, again) = _held(biped130, walk, models, scale=1.0005, start=hold)  # and the next stage from it
    assert np.all(again.rates == 0.0)


def test_a_samples_hold_does_not_depend_on_the_window_around_it(biped130, walk, models):
    """Two stages (the second from the first's hold) over a window give the whole pattern's rows bit for bit."""
    pattern, q, height = walk
    results = []
    for rows in (slice(None), slice(200, 330), slice(451, 452)):
        part = pattern.rows(rows.start or 0, rows.stop)
        first = hold_com_height(biped130, part.replaced(**modified_body(part, _modification(len(pattern)).rows(
            rows.start or 0, rows.stop), models)), height[rows], guess=q[rows])
        modification = _modification(len(pattern), 1.001).rows(rows.start or 0, rows.stop)
        second = hold_com_height(biped130, part.replaced(**modified_body(part, modification, models)), height[rows],
                                 guess=first[1], start=first[2])
        results.append((rows, second))
    (_, (whole, q_whole, hold_whole)), *parts = results
    for rows, (body, q_part, hold_part) in parts:
        np.testing.assert_array_equal(body.columns["body_z"], whole.columns["body_z"][rows])
        np.testing.assert_array_equal(q_part, q_whole[rows])
        np.testing.assert_array_equal(hold_part.rates, hold_whole.rates[..., rows])


def test_the_last_stage_skips_the_rates_and_holds_the_same(biped130, walk, models):
    """follow=False: no rates for a next stage (zero), the same pattern and dynamics bit for bit."""
    pattern, q, height = walk
    modification = _modification(len(pattern))
    followed, dynamics, hold = apply_modification(biped130, pattern, modification, models, height, guess=q)
    last, last_dynamics, last_hold = apply_modification(biped130, pattern, modification, models, height, guess=q,
                                                        follow=False)
    assert np.any(hold.rates != 0.0) and np.all(last_hold.rates == 0.0)
    for name, values in followed.columns.items():
        np.testing.assert_array_equal(last.columns[name], values, err_msg=name)
    np.testing.assert_array_equal(last_dynamics.q, dynamics.q)
    np.testing.assert_array_equal(last_dynamics.force, dynamics.force)
