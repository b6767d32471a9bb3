"""ExactSum: the correctly rounded sum of everything added, however it was split (checked against Fraction)."""

import itertools
import math
from fractions import Fraction

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from gaitfix.reporting.exact_sum import ExactSum

# Finite doubles of every exponent, subnormals included; small enough that no sum leaves the double range.
_VALUES = st.lists(st.floats(-1e300, 1e300, allow_nan=False, allow_infinity=False), max_size=40)


def exact(values) -> float:
    """The exact rational sum rounded once to the nearest double (Fraction → float rounds correctly)."""
    return float(sum((Fraction(x) for x in values), Fraction(0)))


def summed(values, cuts) -> float:
    total = ExactSum()
    bounds = [0, *sorted(c for c in cuts if 0 < c < len(values)), len(values)]
    for a, b in itertools.pairwise(bounds):
        total.add(np.array(values[a:b], dtype=float))
    return total.value


@given(_VALUES, st.lists(st.integers(0, 40), max_size=8))
def test_any_split_gives_the_correctly_rounded_sum(values, cuts):
    assert summed(values, cuts) == exact(values)


def test_cancellation_and_subnormals_are_exact():
    values = [1e16, 1.0, -1e16, 5e-324, 2.5e-308, -2.5e-308, 1e-300]
    assert np.sum(values) != exact(values)  # floating point loses the 1.0
    assert summed(values, [1, 3, 5]) == exact(values) == 1.0


def test_many_squares_as_a_report_sums_them():
    rng = np.random.default_rng(3)
    squares = (rng.standard_normal(200_001) * 0.04) ** 2
    one = ExactSum()
    one.add(squares)
    assert one.value == math.fsum(squares.tolist())  # fsum is correctly rounded too
    assert summed(squares.tolist(), list(range(0, 200_001, 997))) == one.value


def test_non_finite_values_propagate_as_in_numpy():
    for values in ([1.0, math.inf], [math.inf, -math.inf], [2.0, math.nan], [-math.inf, 3.0]):
        total = ExactSum()
        total.add(np.array(values))
        with np.errstate(invalid="ignore"):
            np.testing.assert_equal(total.value, np.sum(values))
    assert ExactSum().value == 0.0
