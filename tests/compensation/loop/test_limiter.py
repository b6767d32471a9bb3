"""Tests of the force and force–moment limiters (Takenaka 2009, Fig. 10 / Eq. 6–8, 13–14)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, event, given, settings
from hypothesis import strategies as st

from gaitfix.compensation.loop.limiter import limit_force, limit_force_moment

RECT = (-100.0, 100.0, -10.0, 10.0)  # F_min, F_max [N], M_min, M_max [N·m]


# --- independent reference computations ------------------------------------------------


def corners(rect):
    f0, f1, m0, m1 = rect
    return [(f0, m0), (f0, m1), (f1, m0), (f1, m1)]


def line_offset(point, force, moment, slope):
    """Signed vertical offset of ``point`` from the line, ``M − M_u − h (F − F_u)`` [N·m]."""
    return point[1] - moment - slope * (point[0] - force)


def line_distance(point, force, moment, slope):
    """Perpendicular distance of ``point`` to the line in the (F [N], M [N·m]) plane."""
    return abs(line_offset(point, force, moment, slope)) / math.hypot(1.0, slope)


def scale_of(force, moment, rect):
    return max(1.0, abs(force), abs(moment), *(abs(b) for b in rect))


def classify(force, moment, slope, rect, eps):
    """'cross' / 'miss' from the corners' sides of the line (None in the rounding band)."""
    offsets = [line_offset(c, force, moment, slope) for c in corners(rect)]
    if min(offsets) < -eps and max(offsets) > eps:
        return "cross"
    if min(offsets) > eps or max(offsets) < -eps:
        return "miss"
    return None


def edge_crossings(force, moment, slope, rect, tol):
    """Parameters s of the points where the line (F_u + s, M_u + h s) meets R's edges (h > 0)."""
    f0, f1, m0, m1 = rect
    found = []
    for f in (f0, f1):  # vertical edges
        s = f - force
        if m0 - tol <= moment + slope * s <= m1 + tol:
            found.append(s)
    for m in (m0, m1):  # horizontal edges
        s = (m - moment) / slope
        if f0 - tol <= force + s <= f1 + tol:
            found.append(s)
    return found


def inside(point, rect, tol=0.0):
    f0, f1, m0, m1 = rect
    return f0 - tol <= point[0] <= f1 + tol and m0 - tol <= point[1] <= m1 + tol


def boundary_samples(rect, n=2001):
    f0, f1, m0, m1 = rect
    t = np.linspace(0.0, 1.0, n)
    fs = f0 + (f1 - f0) * t
    ms = m0 + (m1 - m0) * t
    f = np.concatenate([fs, fs, np.full(n, f0), np.full(n, f1)])
    m = np.concatenate([np.full(n, m0), np.full(n, m1), ms, ms])
    return f, m


# --- strategies -----------------------------------------------------------------------

bound = st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False)


@st.composite
def ranges(draw):
    a, b = draw(bound), draw(bound)
    kind = draw(st.sampled_from(["interval", "interval", "interval", "point", "zero"]))
    if kind == "point":
        return (a, a)
    if kind == "zero":
        return (0.0, 0.0)
    return (min(a, b), max(a, b))


@st.composite
def rects(draw):
    return draw(ranges()) + draw(ranges())


points = st.floats(-3e3, 3e3, allow_nan=False, allow_infinity=False)
slopes = st.one_of(st.just(0.0), st.floats(1e-3, 5.0), st.sampled_from([0.5, 0.8, 1.0]))
positive_slopes = st.floats(1e-2, 5.0)
unit = st.floats(0.0, 1.0)


@st.composite
def crossing_cases(draw, slope_strategy=positive_slopes):
    """(F_u, M_u, h, R) whose line passes through a point of R (drawn first), input outside R."""
    rect = draw(rects())
    f0, f1, m0, m1 = rect
    u, v = draw(unit), draw(unit)
    f_in, m_in = f0 + u * (f1 - f0), m0 + v * (m1 - m0)
    slope = draw(slope_strategy)
    t = draw(st.floats(-3e3, 3e3).filter(lambda x: abs(x) > 1e-3))
    force, moment = f_in + t, m_in + slope * t
    assume(not inside((force, moment), rect))
    return force, moment, slope, rect


# --- limit_force (FF-2) ---------------------------------------------------------------


def test_limit_force_clamps():
    assert limit_force(150.0, -100.0, 100.0) == 100.0
    assert limit_force(-150.0, -100.0, 100.0) == -100.0
    assert limit_force(12.5, -100.0, 100.0) == 12.5
    assert limit_force(3.0, 0.0, 0.0) == 0.0
    assert limit_force(3.0, -math.inf, math.inf) == 3.0
    assert type(limit_force(np.float64(150.0), -100.0, 100.0)) is float


def test_limit_force_rejects_empty_range_and_nan():
    with pytest.raises(ValueError):
        limit_force(0.0, 1.0, -1.0)
    with pytest.raises(ValueError):
        limit_force(0.0, math.nan, 1.0)
    with pytest.raises(ValueError):
        limit_force(math.nan, -1.0, 1.0)


# --- limit_force_moment: worked cases -------------------------------------------------


@pytest.mark.parametrize(
    "point",
    [(0.0, 0.0), (12.3, -4.5), (100.0, 10.0), (-100.0, -10.0), (100.0, 0.0), (0.0, -10.0)],
)
@pytest.mark.parametrize("slope", [0.0, 0.8])
def test_inside_unchanged_exactly(point, slope):
    out = limit_force_moment(point[0], point[1], slope, *RECT)
    assert out == point
    assert all(type(v) is float for v in out)


def test_crossing_nearer_of_two():
    # M = 5 + 0.1 (F − 120): meets F_max = 100 at M = 3 and M_min = −10 at F = −30.
    f, m = limit_force_moment(120.0, 5.0, 0.1, *RECT)
    assert f == 100.0 and m == pytest.approx(3.0, abs=1e-12)
    # M = 50 + 0.8 F: meets M_max = 10 at F = −50 (the other crossing, M_min, at F = −75).
    f, m = limit_force_moment(0.0, 50.0, 0.8, *RECT)
    assert f == pytest.approx(-50.0, abs=1e-12) and m == 10.0


def test_miss_takes_corner():
    # The line is above R (at F_min it is at M = 130): corner (F_min, M_max).
    assert limit_force_moment(-200.0, 50.0, 0.8, *RECT) == (-100.0, 10.0)
    # The line is below R: corner (F_max, M_min).
    assert limit_force_moment(200.0, -50.0, 0.8, *RECT) == (100.0, -10.0)


@pytest.mark.parametrize("point", [(0.0, 0.0), (35.0, -2.0), (-1e3, 4e2), (5.0, 1e-9)])
@pytest.mark.parametrize("slope", [0.0, 0.05, 0.8, 3.0])
def test_flight_gives_zero(point, slope):
    assert limit_force_moment(point[0], point[1], slope, 0.0, 0.0, 0.0, 0.0) == (0.0, 0.0)


def test_force_range_a_point():
    rect = (5.0, 5.0, -10.0, 10.0)
    f, m = limit_force_moment(0.0, 0.0, 0.5, *rect)
    assert (f, m) == (5.0, pytest.approx(2.5, abs=1e-12))
    assert limit_force_moment(0.0, 20.0, 0.5, *rect) == (5.0, 10.0)  # misses, R below
    assert limit_force_moment(0.0, -20.0, 0.5, *rect) == (5.0, -10.0)  # misses, R above


def test_moment_range_a_point():
    rect = (-100.0, 100.0, 0.0, 0.0)
    f, m = limit_force_moment(10.0, 3.0, 0.5, *rect)
    assert (f, m) == (pytest.approx(4.0, abs=1e-12), 0.0)
    assert limit_force_moment(0.0, 100.0, 0.5, *rect) == (-100.0, 0.0)  # misses, R below
    assert limit_force_moment(0.0, -100.0, 0.5, *rect) == (100.0, 0.0)  # misses, R above


def test_both_ranges_a_point():
    rect = (7.0, 7.0, -3.0, -3.0)
    for point in [(0.0, 0.0), (7.0, 10.0), (-50.0, -3.0), (7.0 + 2.0, -3.0 + 1.0)]:
        assert limit_force_moment(*point, 0.5, *rect) == (7.0, -3.0)


def test_slope_zero_moves_force_only_or_clamps():
    assert limit_force_moment(150.0, 5.0, 0.0, *RECT) == (100.0, 5.0)
    assert limit_force_moment(-150.0, -5.0, 0.0, *RECT) == (-100.0, -5.0)
    # M_u outside: the line is parallel to an edge; the edge point nearest the input.
    assert limit_force_moment(150.0, 20.0, 0.0, *RECT) == (100.0, 10.0)
    assert limit_force_moment(50.0, -20.0, 0.0, *RECT) == (50.0, -10.0)


def test_unbounded_moment_reduces_to_force_limiter():
    for force, moment in [(150.0, 3.0), (-320.0, -40.0), (20.0, 1.0)]:
        f, m = limit_force_moment(force, moment, 0.8, -100.0, 100.0, -math.inf, math.inf)
        assert f == limit_force(force, -100.0, 100.0)
        assert m == pytest.approx(moment + 0.8 * (f - force), abs=1e-12)


def test_half_infinite_rectangle():
    # R = [0, ∞) × [0, 1]; the line M = 5 + (F + 10) is above R for all F ≥ 0.
    assert limit_force_moment(-10.0, 5.0, 1.0, 0.0, math.inf, 0.0, 1.0) == (0.0, 1.0)
    # M = F − 110 crosses M = 0 at F = 110.
    f, m = limit_force_moment(10.0, -100.0, 1.0, 0.0, math.inf, 0.0, 1.0)
    assert (f, m) == (pytest.approx(110.0, abs=1e-12), 0.0)


def test_numpy_scalars_give_python_floats():
    out = limit_force_moment(np.float64(120.0), np.float64(5.0), np.float64(0.1), *map(np.float64, RECT))
    assert all(type(v) is float for v in out)


@pytest.mark.parametrize(
    "args",
    [
        (0.0, 0.0, 0.8, 1.0, -1.0, -1.0, 1.0),  # F_min > F_max
        (0.0, 0.0, 0.8, -1.0, 1.0, 1.0, -1.0),  # M_min > M_max
        (0.0, 0.0, -0.1, -1.0, 1.0, -1.0, 1.0),  # negative slope
        (0.0, 0.0, math.nan, -1.0, 1.0, -1.0, 1.0),
        (0.0, 0.0, math.inf, -1.0, 1.0, -1.0, 1.0),
        (math.nan, 0.0, 0.8, -1.0, 1.0, -1.0, 1.0),
        (0.0, math.inf, 0.8, -1.0, 1.0, -1.0, 1.0),
        (0.0, 0.0, 0.8, math.nan, 1.0, -1.0, 1.0),
    ],
)
def test_rejects_bad_arguments(args):
    with pytest.raises(ValueError):
        limit_force_moment(*args)


# --- limit_force_moment: properties ---------------------------------------------------


@pytest.mark.slow
@given(points, points, slopes, rects())
def test_output_inside_and_idempotent(force, moment, slope, rect):
    out = limit_force_moment(force, moment, slope, *rect)
    tol = 1e-9 * scale_of(force, moment, rect)
    assert inside(out, rect, tol)
    assert inside(out, rect)  # in fact exactly
    assert limit_force_moment(out[0], out[1], slope, *rect) == out
    if inside((force, moment), rect):
        assert out == (force, moment)


@pytest.mark.slow
@given(crossing_cases(slopes))
def test_on_line_when_line_crosses(case):
    force, moment, slope, rect = case
    scale = scale_of(force, moment, rect)
    out = limit_force_moment(force, moment, slope, *rect)
    assert abs(line_offset(out, force, moment, slope)) <= 1e-9 * scale


@pytest.mark.slow
@given(crossing_cases())
def test_crossing_is_nearer_edge_crossing(case):
    force, moment, slope, rect = case
    scale = scale_of(force, moment, rect)
    out = limit_force_moment(force, moment, slope, *rect)
    found = edge_crossings(force, moment, slope, rect, 1e-9 * scale)
    assert found
    near = min(found, key=abs)
    s_out = out[0] - force
    tol = 1e-9 * scale / min(1.0, slope)
    assert abs(s_out - near) <= tol
    assert on_boundary(out, rect, 1e-9 * scale)
    for other in found:  # the other crossing is no nearer to the input
        assert abs(s_out) <= abs(other) + tol


def on_boundary(point, rect, tol):
    f0, f1, m0, m1 = rect
    return inside(point, rect, tol) and (
        min(abs(point[0] - f0), abs(point[0] - f1), abs(point[1] - m0), abs(point[1] - m1)) <= tol
    )


@pytest.mark.slow
@given(points, points, positive_slopes, rects())
def test_miss_gives_corner_closest_to_line(force, moment, slope, rect):
    scale = scale_of(force, moment, rect)
    assume(classify(force, moment, slope, rect, 1e-9 * scale) == "miss")
    out = limit_force_moment(force, moment, slope, *rect)
    assert out in corners(rect)
    d_out = line_distance(out, force, moment, slope)
    assert all(d_out <= line_distance(c, force, moment, slope) for c in corners(rect))
    f, m = boundary_samples(rect)
    d = np.abs(m - moment - slope * (f - force)) / math.hypot(1.0, slope)
    assert d_out <= d.min() + 1e-9 * scale


@pytest.mark.slow
@settings(max_examples=200)
@given(st.one_of(crossing_cases(), st.tuples(points, points, positive_slopes, rects())))
def test_brute_force_cross_check(case):
    """Dense 1D search along the line when it crosses, dense boundary search when it misses."""
    force, moment, slope, rect = case
    scale = scale_of(force, moment, rect)
    assume(not inside((force, moment), rect))
    out = limit_force_moment(force, moment, slope, *rect)
    kind = classify(force, moment, slope, rect, 1e-9 * scale)
    f0, f1, m0, m1 = rect
    if kind == "cross":
        # Any point of the line inside R has F in [F_min, F_max]: sample s over that span.
        s = np.linspace(f0 - force, f1 - force, 20001)
        step = (f1 - f0) / 20000
        tol = 1e-9 * scale
        f, m = force + s, moment + slope * s
        ok = (f >= f0 - tol) & (f <= f1 + tol) & (m >= m0 - tol) & (m <= m1 + tol)
        event(f"crosses, dense samples inside: {bool(ok.any())}")
        if ok.any():  # (a crossing shorter than a step may fall between samples)
            s_best = s[ok][np.argmin(np.abs(s[ok]))]
            assert abs((out[0] - force) - s_best) <= step + tol / min(1.0, slope)
    elif kind == "miss":
        event("misses")
        f, m = boundary_samples(rect)
        d = np.abs(m - moment - slope * (f - force)) / math.hypot(1.0, slope)
        k = int(np.argmin(d))
        assert line_distance(out, force, moment, slope) <= d[k] + 1e-9 * scale
        assert math.hypot(out[0] - f[k], out[1] - m[k]) <= 1e-9 * scale or math.isclose(
            d[k], line_distance(out, force, moment, slope), rel_tol=1e-9, abs_tol=1e-9 * scale
        )


# --- both planes against a 2-D polygon (limit_support) ---------------------------------------------


# the issue's straight-walk sole shrunk by 5 mm: its top edge from (0.095, −0.02500000000000001) to
# (−0.095, −0.025000000000000005), not level by rounding
ISSUE_SOLE = np.array([[-0.1, -0.08], [0.1, -0.08], [0.1, -0.020000000000000004], [-0.1, -0.020000000000000004]])


def limited_zmp(polygon, asked, desired=(0.0, -0.05), fz=600.0, force=(0.0, 0.0), mu=0.8, slope=0.8):
    """The ZMP FF-3's limiter gives for the ``asked`` one (heading frame [m]), friction not binding."""
    from gaitfix.compensation.loop.limits import PreparedPolygon
    from gaitfix.compensation.loop.variants import FF3, SampleLimits

    p = np.asarray(desired, dtype=float)
    m = (p - np.asarray(asked, dtype=float)) * fz
    at = SampleLimits(fz, mu * fz, (p[0], p[1]), (slope, slope), PreparedPolygon(polygon))
    _, (m_s, m_l) = FF3().limit(force, (m[0], m[1]), at)
    return p - np.array([m_s, m_l]) / fz


def polygon_distance(polygon, point):
    """Distance [m] from a point outside a convex polygon to it: the nearest of its edges' nearest points."""
    a = np.asarray(polygon, dtype=float)
    d = np.roll(a, -1, axis=0) - a
    t = np.clip(np.sum((point - a) * d, axis=1) / np.sum(d * d, axis=1), 0.0, 1.0)
    return float(np.min(np.hypot(*(a + t[:, None] * d - point).T)))


@pytest.mark.parametrize("outside", [0.009, 0.016, 0.024])
@pytest.mark.parametrize("x", [-0.06, 0.0, 0.05])
def test_a_zmp_beside_a_straight_walks_sole_moves_straight_in(outside, x):
    """Issue 14: asked mid-foot in x and 9–24 mm laterally outside the shrunk sole (whose top edge is not
    level by rounding), the ZMP moves onto the edge by that distance, not to a corner (96 mm before)."""
    from gaitfix.geometry.polygons import shrink_polygon
    polygon = shrink_polygon(ISSUE_SOLE, 0.005)
    assert {-0.02500000000000001, -0.025000000000000005} <= set(polygon[:, 1].tolist())
    asked = np.array([x, -0.025 + outside])
    moved = limited_zmp(polygon, asked)
    assert np.hypot(*(moved - asked)) <= outside + 1e-12
    assert abs(moved[0] - x) <= 1e-12


@pytest.mark.parametrize("yaw_deg", [-20.0, -10.0, 10.0, 20.0])
@pytest.mark.parametrize("outside", [0.009, 0.025, 0.031])
@pytest.mark.parametrize("along", [-0.08, 0.0, 0.08])
def test_a_zmp_beside_a_yawed_sole_moves_to_its_nearest_point(yaw_deg, outside, along):
    """A turning walk's sole is yawed against the heading: the ZMP asked ``outside`` of its long edge moves
    by the distance to the polygon (to 1e-9 m), not to a far vertex (208–249 mm before)."""
    from gaitfix.geometry.polygons import shrink_polygon
    yaw = math.radians(yaw_deg)
    turn = np.array([[math.cos(yaw), math.sin(yaw)], [-math.sin(yaw), math.cos(yaw)]])
    sole = np.array([[-0.1, -0.035], [0.1, -0.035], [0.1, 0.035], [-0.1, 0.035]]) @ turn + [0.02, -0.1]
    polygon = shrink_polygon(sole, 0.01)
    normal = np.array([0.0, 1.0]) @ turn  # the long edge's outward normal, turned
    asked = np.array([0.02, -0.1]) + np.array([along, 0.0]) @ turn + (0.025 + outside) * normal
    distance = polygon_distance(polygon, asked)
    moved = limited_zmp(polygon, asked)
    assert abs(np.hypot(*(moved - asked)) - distance) <= 1e-9
    assert distance <= outside + 1e-12


@pytest.mark.parametrize("yaw_deg", [-10.0, 10.0, 20.0])
@pytest.mark.parametrize("outside", [0.009, 0.024])
@pytest.mark.parametrize("x", [-0.05, 0.0, 0.05])
def test_a_zmp_laterally_beside_a_yawed_sole_moves_to_its_nearest_point(yaw_deg, outside, x):
    """As on a turning walk (issue 14): the ZMP asked ``outside`` beyond the yawed sole's lateral extreme in
    the heading frame, about mid-foot in x: it moves by the distance to the polygon, not to the extreme vertex
    (where the lateral clamp's chord through it was a single point)."""
    from gaitfix.geometry.polygons import shrink_polygon
    yaw = math.radians(yaw_deg)
    turn = np.array([[math.cos(yaw), math.sin(yaw)], [-math.sin(yaw), math.cos(yaw)]])
    polygon = shrink_polygon(np.array([[-0.1, -0.035], [0.1, -0.035], [0.1, 0.035], [-0.1, 0.035]]) @ turn
                             + [0.02, -0.1], 0.01)
    asked = np.array([0.02 + x, polygon[:, 1].max() + outside])
    distance = polygon_distance(polygon, asked)
    moved = limited_zmp(polygon, asked)
    assert abs(np.hypot(*(moved - asked)) - distance) <= 1e-9


@pytest.mark.parametrize("yaw_deg", [-10.0, 10.0, 20.0])
def test_a_sagittal_force_does_not_pin_the_lateral_move(yaw_deg):
    """The asked force almost purely sagittal (as after a lift-off on a turning walk): a friction box along
    *its* direction would leave the pendulum ~1 N laterally, and the ZMP 14 mm outside a yawed sole would
    slide ~107 mm along it to where that box meets the sole; the box along the force that reaches the
    nearest point holds it (friction does not bind), and the ZMP moves by the distance to the polygon."""
    from gaitfix.geometry.polygons import shrink_polygon
    yaw = math.radians(yaw_deg)
    turn = np.array([[math.cos(yaw), math.sin(yaw)], [-math.sin(yaw), math.cos(yaw)]])
    polygon = shrink_polygon(np.array([[-0.08, -0.06], [0.14, -0.06], [0.14, 0.06], [-0.08, 0.06]]) @ turn
                             + [1.1, -0.8], 0.005)
    asked = np.array([1.1, -0.8]) + np.array([0.03, 0.0]) @ turn + 0.069 * (np.array([0.0, 1.0]) @ turn)
    distance = polygon_distance(polygon, asked)
    moved = limited_zmp(polygon, asked, desired=(1.1, -0.8), fz=480.0, force=(-45.0, 0.17), mu=0.7)
    assert abs(np.hypot(*(moved - asked)) - distance) <= 1e-9
