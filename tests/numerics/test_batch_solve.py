"""Many small linear systems at once, samples last: gaitfix.numerics.batch_solve."""

from __future__ import annotations

import numpy as np
import pytest

from gaitfix.numerics import batch_solve
from gaitfix.numerics.batch_solve import pivot_order, solve


def _columns(a: np.ndarray) -> np.ndarray:
    """Samples first (N, …) to samples last (…, N)."""
    return np.ascontiguousarray(np.moveaxis(a, 0, -1))


@pytest.mark.parametrize("rhs_columns", [1, 5])
def test_solutions_are_lapacks(rhs_columns):
    """Systems that all want the same pivots (a permuted, diagonally dominant pattern): LAPACK's solutions."""
    rng = np.random.default_rng(0)
    permutation = rng.permutation(6)
    a = np.eye(6)[permutation] * 6.0 + rng.normal(size=(500, 6, 6))
    b = rng.normal(size=(500, 6, rhs_columns))
    order = pivot_order(a[0])
    x = solve(_columns(a), _columns(b), order)
    assert np.linalg.cond(a).max() < 100
    np.testing.assert_allclose(np.moveaxis(x, -1, 0), np.linalg.solve(a, b), rtol=0, atol=1e-13)
    one = solve(_columns(a), _columns(b[:, :, 0]), order)  # a single right-hand side (m, N)
    np.testing.assert_allclose(one.T, np.linalg.solve(a, b[:, :, :1])[:, :, 0], rtol=0, atol=1e-13)


def test_samples_that_want_other_pivots_are_solved_with_partial_pivoting(monkeypatch):
    """Random systems (each wanting its own pivots) against the natural order: the ones whose pivot is
    small against the entries below it are solved again by LAPACK, and every solution is LAPACK's."""
    rng = np.random.default_rng(1)
    a, b = rng.normal(size=(300, 6, 6)), rng.normal(size=(300, 6, 2))
    again = []
    pivoted = batch_solve._pivoted

    def counting(matrix, rhs):
        again.append(len(matrix))
        return pivoted(matrix, rhs)

    monkeypatch.setattr(batch_solve, "_pivoted", counting)
    x = solve(_columns(a), _columns(b))
    assert 0 < sum(again) < 300
    error = np.abs(np.moveaxis(x, -1, 0) - np.linalg.solve(a, b)).max(axis=(1, 2))
    size = np.abs(np.linalg.solve(a, b)).max(axis=(1, 2))
    assert np.all(error <= 1e-14 * np.linalg.cond(a) * size)


def test_a_singular_system_gets_least_squares_and_the_others_are_exact():
    rng = np.random.default_rng(2)
    a, b = np.eye(3)[None] * 2.0 + 0.1 * rng.normal(size=(4, 3, 3)), rng.normal(size=(4, 3, 1))
    a[2] = np.outer([1.0, 2.0, 3.0], [1.0, 0.0, 1.0])  # rank one
    x = np.moveaxis(solve(_columns(a), _columns(b)), -1, 0)
    np.testing.assert_allclose(x[2], np.linalg.lstsq(a[2], b[2], rcond=1e-10)[0], rtol=0, atol=1e-12)
    for k in (0, 1, 3):
        np.testing.assert_allclose(x[k], np.linalg.solve(a[k], b[k]), rtol=0, atol=1e-14)


def test_each_sample_depends_on_its_own_system_only():
    rng = np.random.default_rng(3)
    a, b = np.eye(6)[None] * 3.0 + rng.normal(size=(64, 6, 6)), rng.normal(size=(64, 6, 5))
    whole = solve(_columns(a), _columns(b), pivot_order(a[0]))
    for part in (slice(0, 1), slice(5, 6), slice(3, 40), slice(60, 64)):
        np.testing.assert_array_equal(solve(_columns(a[part]), _columns(b[part]), pivot_order(a[0])), whole[..., part])


def test_pivot_order_is_partial_pivotings():
    a = np.array([[0.0, 1.0, 0.0], [0.5, 0.0, 1.0], [2.0, 1.0, 0.0]])
    assert list(pivot_order(a)) == [2, 0, 1]
