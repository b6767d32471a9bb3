"""Newton–Broyden over many independent systems: gaitfix.compensation.newton."""

from __future__ import annotations

import numpy as np
import pytest

from gaitfix.compensation.newton import NewtonSettings, solve_all

SETTINGS = NewtonSettings(tolerance=1e-9, step=1e-6, contraction=0.1, max_iterations=30)


def systems(n: int, seed: int = 0):
    """``r_i(u) = A_i u + 0.3 sin(u) − b_i``, each with its own A_i (well conditioned) and b_i."""
    rng = np.random.default_rng(seed)
    a = np.eye(3) * 2.0 + 0.3 * rng.normal(size=(n, 3, 3))
    b = rng.normal(size=(n, 3))
    calls = []

    def residual(rows, at, trial):
        calls.append((len(rows), trial))
        return np.einsum("nij,nj->ni", a[rows], at) + 0.3 * np.sin(at) - b[rows]

    return residual, calls


def test_every_system_converges_far_below_the_tolerance():
    residual, calls = systems(200)
    u, r, steps = solve_all(residual, np.zeros((200, 3)), SETTINGS, on_stuck=None)
    assert np.max(np.abs(r)) < 1e-2 * SETTINGS.tolerance and np.all(steps >= 1)  # the extra step
    np.testing.assert_allclose(residual(np.arange(200), u, True), r, rtol=0, atol=1e-15)
    assert max(count for count, _ in calls) == 200 and any(trial for _, trial in calls)  # together; differences


def test_systems_are_independent_of_their_grouping():
    residual, _ = systems(60)
    whole = solve_all(residual, np.zeros((60, 3)), SETTINGS, on_stuck=None)[0]
    parts = []
    for chunk in np.array_split(np.arange(60), 7):
        def part(rows, at, trial, chunk=chunk):
            return residual(chunk[rows], at, trial)
        parts.append(solve_all(part, np.zeros((len(chunk), 3)), SETTINGS, on_stuck=None)[0])
    np.testing.assert_allclose(np.concatenate(parts), whole, rtol=0, atol=1e-14)


def test_a_system_at_its_solution_takes_no_step():
    residual, _ = systems(5)
    u, _, _ = solve_all(residual, np.zeros((5, 3)), SETTINGS, on_stuck=None)
    again, _, steps = solve_all(residual, u, SETTINGS, on_stuck=None)
    assert np.all(steps == 0) and np.array_equal(again, u)


def test_a_stuck_system_is_reported():
    residual, _ = systems(4)

    def stuck(row, r, steps):
        raise RuntimeError(f"row {row} after {steps} steps")

    with pytest.raises(RuntimeError, match="row 0 after 0 steps"):
        solve_all(residual, np.zeros((4, 3)), NewtonSettings(1e-9, 1e-6, 0.1, 0), stuck)
