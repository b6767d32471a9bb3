"""Newton's method over many independent systems: gaitfix.numerics.newton."""

from __future__ import annotations

import numpy as np
import pytest

from gaitfix.numerics import newton
from gaitfix.numerics.newton import NewtonSettings, solve_all

SETTINGS = NewtonSettings(tolerance=1e-9, max_iterations=30)


def systems(n: int, seed: int = 0):
    """``r_i(u) = A_i u + 0.3 sin(u) − b_i``, each with its own A_i (well conditioned) and b_i, and its
    Jacobian ``A_i + 0.3 diag(cos u)``; ``calls`` records (rows evaluated, Jacobian threshold)."""
    rng = np.random.default_rng(seed)
    a = np.eye(3) * 2.0 + 0.3 * rng.normal(size=(n, 3, 3))
    b = rng.normal(size=(n, 3))
    calls = []

    def evaluate(rows, at, threshold):
        calls.append((len(rows), threshold))
        r = np.einsum("nij,nj->ni", a[rows], at) + 0.3 * np.sin(at) - b[rows]
        if threshold is None:
            return r, None
        jacobian = a[rows] + 0.3 * np.cos(at)[:, None, :] * np.eye(3)
        jacobian[np.abs(r).max(axis=1) <= threshold] = np.nan  # rows the solver must not use
        return r, jacobian

    return evaluate, calls


def test_every_system_converges_to_rounding():
    evaluate, calls = systems(200)
    u, r, steps = solve_all(evaluate, np.zeros((200, 3)), SETTINGS, on_stuck=None)
    assert calls[0] == (200, newton.FRESH * SETTINGS.tolerance)  # all together, first with their Jacobians
    assert calls[-1] == (200, None)  # the final residuals without
    assert len(calls) == steps.max() + 2 and steps.max() <= 5  # one evaluation a step; quadratic convergence
    assert np.max(np.abs(r)) < 1e-14 and np.all(steps >= 1)  # the extra step, to rounding
    np.testing.assert_array_equal(evaluate(np.arange(200), u, None)[0], r)


def test_systems_are_independent_of_their_grouping():
    evaluate, _ = systems(60)
    whole = solve_all(evaluate, np.zeros((60, 3)), SETTINGS, on_stuck=None)[0]
    parts = []
    for chunk in np.array_split(np.arange(60), 7):
        def part(rows, at, threshold, chunk=chunk):
            return evaluate(chunk[rows], at, threshold)
        parts.append(solve_all(part, np.zeros((len(chunk), 3)), SETTINGS, on_stuck=None)[0])
    np.testing.assert_array_equal(np.concatenate(parts), whole)


def test_a_system_at_its_solution_takes_no_step():
    evaluate, _ = systems(5)
    u, _, _ = solve_all(evaluate, np.zeros((5, 3)), SETTINGS, on_stuck=None)
    again, _, steps = solve_all(evaluate, u, SETTINGS, on_stuck=None)
    assert np.all(steps == 0) and np.array_equal(again, u)


def test_a_stuck_system_is_reported():
    evaluate, _ = systems(4)

    def stuck(row, r, steps):
        raise RuntimeError(f"row {row} after {steps} steps")

    with pytest.raises(RuntimeError, match="row 0 after 0 steps"):
        solve_all(evaluate, np.zeros((4, 3)), NewtonSettings(1e-9, 0), stuck)
