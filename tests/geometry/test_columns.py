"""Products of vectors and rotations stored components first, samples last."""

import numpy as np
from references import in_order

from gaitfix.geometry.columns import cross_columns, dot, right_times, rotated, times_columns, transposed_times

EPS = np.finfo(float).eps


def assert_sums_close(got, expected, magnitude):
    """Sums of two or three products against numpy's, summed in another order or with fused multiply-adds
    (numpy's SIMD einsum): each differs from the exact value by at most γ₃ Σ|a_j b_j| (γ₃ ≈ 3ε/2), so from
    each other by 3ε times ``magnitude`` = Σ|a_j b_j| (measured: 0 here, the same order)."""
    assert np.all(np.abs(got - expected) <= 3 * EPS * magnitude), np.max(np.abs(got - expected) / magnitude)


def test_products_samples_last():
    """Cross products and rotations of vectors stored components first, samples last, against numpy's."""
    rng = np.random.default_rng(5)
    a, b, rotation = rng.normal(size=(3, 4, 10)), rng.normal(size=(3, 4, 10)), rng.normal(size=(3, 3, 10))
    assert_sums_close(cross_columns(a, b), np.cross(a, b, axis=0), np.abs(a).sum(0) * np.abs(b).sum(0))
    expected = np.einsum("ijn,jkn->ikn", rotation, a)
    assert_sums_close(times_columns(rotation, a), expected, np.einsum("ijn,jkn->ikn", abs(rotation), abs(a)))
    assert_sums_close(transposed_times(rotation, a), np.einsum("jin,jkn->ikn", rotation, a),
                      np.einsum("jin,jkn->ikn", abs(rotation), abs(a)))


def test_products_by_one_constant_and_sums_in_order():
    rng = np.random.default_rng(6)
    rotation, constant, vector = rng.normal(size=(3, 3, 10)), rng.normal(size=(3, 3)), np.array([0.5, 0.0, -2.0])
    assert_sums_close(right_times(rotation, constant), np.einsum("ijn,jk->ikn", rotation, constant),
                      np.einsum("ijn,jk->ikn", abs(rotation), abs(constant)))
    assert_sums_close(rotated(rotation, vector), np.einsum("ijn,j->in", rotation, vector),
                      np.einsum("ijn,j->in", abs(rotation), abs(vector)))
    assert not rotated(rotation, np.zeros(3)).any()
    values = rng.normal(size=(3, 5, 10))
    total = in_order(values)
    np.testing.assert_array_equal(total, (((values[:, 0] + values[:, 1]) + values[:, 2]) + values[:, 3]) + values[:, 4])
    normal, rates = rng.normal(size=(3, 10)), rng.normal(size=(3, 6, 10))  # broadcast: (3, 1, N) against (3, 6, N)
    np.testing.assert_array_equal(dot(normal[:, None], rates),
                                  (normal[0] * rates[0] + normal[1] * rates[1]) + normal[2] * rates[2])


def test_a_samples_product_does_not_depend_on_the_batch():
    rng = np.random.default_rng(7)
    rotation, a = rng.normal(size=(3, 3, 4, 500)), rng.normal(size=(3, 4, 500))
    whole = times_columns(rotation, a)
    np.testing.assert_array_equal(times_columns(rotation[..., 123:124], a[..., 123:124])[..., 0], whole[..., 123])
