"""Products of vectors and rotations stored components first, samples last."""

import numpy as np

from gaitfix.robot.columns import cross_columns, dot, in_order, right_times, rotated, times_columns, transposed_times


def test_products_samples_last():
    """Cross products and rotations of vectors stored components first, samples last, against numpy's."""
    rng = np.random.default_rng(5)
    a, b, rotation = rng.normal(size=(3, 4, 10)), rng.normal(size=(3, 4, 10)), rng.normal(size=(3, 3, 10))
    np.testing.assert_allclose(cross_columns(a, b), np.cross(a, b, axis=0), rtol=0, atol=1e-15)
    expected = np.einsum("ijn,jkn->ikn", rotation, a)
    np.testing.assert_allclose(times_columns(rotation, a), expected, rtol=0, atol=1e-15)
    np.testing.assert_allclose(transposed_times(rotation, a), np.einsum("jin,jkn->ikn", rotation, a), rtol=0, atol=1e-15)


def test_products_by_one_constant_and_sums_in_order():
    rng = np.random.default_rng(6)
    rotation, constant, vector = rng.normal(size=(3, 3, 10)), rng.normal(size=(3, 3)), np.array([0.5, 0.0, -2.0])
    np.testing.assert_allclose(right_times(rotation, constant), np.einsum("ijn,jk->ikn", rotation, constant),
                               rtol=0, atol=1e-15)
    np.testing.assert_allclose(rotated(rotation, vector), np.einsum("ijn,j->in", rotation, vector), rtol=0, atol=1e-15)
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
