"""The report's mergeable statistics: any split into blocks gives the whole's answer."""

import math

import numpy as np

from gaitfix.reporting.sections import MAX_LISTED_TIMES, Largest, Squares, Times, mm


def test_largest_keeps_the_first_of_equal_values_across_blocks():
    largest = Largest()
    assert largest.offer(np.array([1.0, 3.0, 2.0]), np.array([0.0, 0.1, 0.2])) == 1
    assert largest.offer(np.array([3.0, 0.5]), np.array([0.3, 0.4])) is None  # a tie: the earlier stays
    assert (largest.value, largest.t) == (3.0, 0.1)
    assert largest.offer(np.array([0.0, 4.0]), np.array([0.5, 0.6])) == 1
    assert (largest.value, largest.t) == (4.0, 0.6)
    assert largest.offer(np.zeros(0)) is None


def test_squares_of_blocks_are_the_whole_to_the_bit():
    values = np.random.default_rng(3).normal(size=1001) * 1e-3
    whole, parts = Squares(), Squares()
    whole.add(values)
    for block in np.array_split(values, 7):
        parts.add(block)
    assert parts.count == whole.count == 1001
    assert parts.rms == whole.rms
    assert math.isclose(whole.rms, float(np.sqrt(np.mean(values**2))), rel_tol=1e-14)
    assert Squares().rms == 0.0


def test_times_lists_only_the_first_ones():
    times = Times()
    for start in range(0, 200, 30):
        times.add(np.arange(start, start + 30) * 0.01)
    assert times.times == [k * 0.01 for k in range(MAX_LISTED_TIMES)]


def test_millimetres_are_rounded_to_a_tenth_of_a_micrometre():
    assert mm(0.0123456789) == 12.3457
