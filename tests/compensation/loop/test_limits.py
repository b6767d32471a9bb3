"""Tests of the per-sample force and moment limits (friction boxes, shrunk support polygon, chords, the\nlimiter's prepared polygons)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from references import signed_distance
from scipy.spatial import ConvexHull

from gaitfix.compensation.loop.limits import PreparedPolygon, friction_boxes, polygon_shape
from gaitfix.geometry.polygons import chord, shrink_polygon

FAST = settings(max_examples=150, deadline=None)
# Physical magnitudes (no subnormals: μF_z·|F| / |F| underflows for |F| ~ 1e-185 N).
forces = st.one_of(st.just(0.0), st.floats(1e-6, 2000.0), st.floats(-2000.0, -1e-6))
mu_fzs = st.one_of(st.just(0.0), st.floats(1e-3, 2000.0))
unit = st.floats(-1.0, 1.0, allow_nan=False)


def rectangle(x0, x1, y0, y1):
    return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], dtype=float)  # CCW


def hull(*polygons):
    points = np.concatenate(polygons)
    return points[ConvexHull(points).vertices]  # CCW for 2D


def area(polygon):
    x, y = polygon[:, 0], polygon[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def perimeter(polygon):
    return float(np.sum(np.linalg.norm(np.roll(polygon, -1, axis=0) - polygon, axis=1)))


def interior_angles(polygon):
    before, after = np.roll(polygon, 1, axis=0) - polygon, np.roll(polygon, -1, axis=0) - polygon
    cos = np.einsum("ij,ij->i", before, after) / np.linalg.norm(before, axis=1) / np.linalg.norm(after, axis=1)
    return np.arccos(np.clip(cos, -1.0, 1.0))


def edge_lines(polygon):
    """Inward unit normals n_i and offsets c_i of a CCW polygon's edges: inside ⇔ n_i·p ≥ c_i."""
    edge = np.roll(polygon, -1, axis=0) - polygon
    normal = np.stack([-edge[:, 1], edge[:, 0]], axis=1) / np.linalg.norm(edge, axis=1)[:, None]
    return normal, np.einsum("ij,ij->i", normal, polygon)


# two feet: an octagon (cross of two rectangles) and a hexagon (diagonal stance)
OCTAGON = hull(rectangle(-0.10, 0.10, -0.05, 0.05), rectangle(-0.05, 0.05, -0.10, 0.10))
HEXAGON = hull(rectangle(0.0, 0.20, 0.05, 0.15), rectangle(0.10, 0.30, -0.15, -0.05))
SQUARE = rectangle(-1.0, 1.0, -1.0, 1.0)
TRIANGLE = np.array([[0.0, 0.0], [2.0, 0.0], [1.0, 1.0]])
DIAMOND = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]])


def test_fixture_shapes():
    assert len(OCTAGON) == 8 and len(HEXAGON) == 6
    assert area(OCTAGON) > 0 and area(HEXAGON) > 0


# --- friction_boxes -------------------------------------------------------------------------


@pytest.mark.slow
@FAST
@given(forces, forces, mu_fzs)
def test_friction_box_half_widths_fill_the_disc(f_s, f_l, mu_fz):
    half_s, half_l = friction_boxes(f_s, f_l, mu_fz)
    assert half_s >= 0 and half_l >= 0
    assert math.hypot(half_s, half_l) == pytest.approx(mu_fz, rel=1e-12, abs=1e-300)


@pytest.mark.slow
@FAST
@given(forces, forces, mu_fzs)
def test_friction_box_holds_a_force_inside_the_disc(f_s, f_l, mu_fz):
    norm = math.hypot(f_s, f_l)
    if norm > mu_fz:  # scale into the disc (also onto its edge)
        f_s, f_l = f_s * mu_fz / norm, f_l * mu_fz / norm
    half_s, half_l = friction_boxes(f_s, f_l, mu_fz)
    assert abs(f_s) <= half_s * (1 + 1e-12) + 1e-12
    assert abs(f_l) <= half_l * (1 + 1e-12) + 1e-12


@pytest.mark.slow
@FAST
@given(forces, forces, mu_fzs, unit, unit)
def test_friction_box_is_inside_the_disc(f_s, f_l, mu_fz, a, b):
    half_s, half_l = friction_boxes(f_s, f_l, mu_fz)
    assert math.hypot(a * half_s, b * half_l) <= mu_fz * (1 + 1e-12)
    # the box's corner is on the circle
    assert math.hypot(half_s, half_l) == pytest.approx(mu_fz, rel=1e-12, abs=1e-300)


@pytest.mark.slow
@FAST
@given(forces, forces, st.floats(1.0, 2000.0))
def test_friction_box_clamp_projects_radially(f_s, f_l, mu_fz):
    norm = math.hypot(f_s, f_l)
    if norm <= mu_fz:
        f_s, f_l = f_s * 2 * mu_fz / max(norm, 1e-9), f_l * 2 * mu_fz / max(norm, 1e-9)
        norm = math.hypot(f_s, f_l)
        if norm <= mu_fz:
            f_s, norm = 2 * mu_fz, 2 * mu_fz
    half_s, half_l = friction_boxes(f_s, f_l, mu_fz)
    clamped = (min(max(f_s, -half_s), half_s), min(max(f_l, -half_l), half_l))
    np.testing.assert_allclose(clamped, np.array([f_s, f_l]) * mu_fz / norm, rtol=1e-12, atol=1e-9)


def test_friction_box_special_cases():
    assert friction_boxes(0.0, 0.0, 100.0) == pytest.approx((100 / math.sqrt(2), 100 / math.sqrt(2)))
    assert friction_boxes(30.0, 0.0, 100.0) == pytest.approx((100.0, 0.0))
    assert friction_boxes(0.0, -5.0, 100.0) == pytest.approx((0.0, 100.0))
    assert friction_boxes(-3.0, 4.0, 100.0) == pytest.approx((60.0, 80.0))
    assert friction_boxes(3.0, 4.0, 0.0) == (0.0, 0.0)


# --- shrink_polygon -------------------------------------------------------------------------


def same_vertex_set(a, b, tol=1e-12):
    a = np.unique(np.round(a / tol) * tol, axis=0)
    b = np.unique(np.round(b / tol) * tol, axis=0)
    return a.shape == b.shape and np.allclose(a, b, atol=10 * tol)


@pytest.mark.parametrize("margin", [0.0, 0.005, 0.02, 0.049])
def test_shrink_rectangle(margin):
    shrunk = shrink_polygon(rectangle(-0.05, 0.15, -0.1, 0.1), margin)
    expected = rectangle(-0.05 + margin, 0.15 - margin, -0.1 + margin, 0.1 - margin)
    assert same_vertex_set(shrunk, expected)
    assert area(shrunk) == pytest.approx((0.2 - 2 * margin) ** 2, rel=1e-9)


@pytest.mark.parametrize("polygon", [OCTAGON, HEXAGON], ids=["octagon", "hexagon"])
@pytest.mark.parametrize("margin", [0.003, 0.01, 0.02])
def test_shrink_hull_edges_move_in_by_the_margin(polygon, margin):
    shrunk = shrink_polygon(polygon, margin)
    assert len(shrunk) == len(polygon)  # no edge vanishes at these margins
    assert area(shrunk) > 0  # still CCW
    # every vertex of the result is at distance ≥ margin from every original edge, = margin from two
    normal, offset = edge_lines(polygon)
    distances = shrunk @ normal.T - offset  # (vertex, edge)
    assert np.all(distances >= margin - 1e-12)
    assert np.all(np.sum(np.isclose(distances, margin, atol=1e-12), axis=1) == 2)
    for vertex in shrunk:
        assert signed_distance(vertex, polygon) == pytest.approx(margin, abs=1e-12)
    # each original edge has a parallel edge of the result at distance margin (edge midpoints)
    s_normal, s_offset = edge_lines(shrunk)
    for n in normal:
        j = int(np.argmax(s_normal @ n))
        assert s_normal[j] @ n == pytest.approx(1.0, abs=1e-12)
    for i in range(len(shrunk)):
        midpoint = 0.5 * (shrunk[i] + shrunk[(i + 1) % len(shrunk)])
        assert signed_distance(midpoint, polygon) == pytest.approx(margin, abs=1e-12)
    # the inner parallel body's area: A − P d + d² Σ cot(α_i / 2)
    expected = area(polygon) - perimeter(polygon) * margin + margin**2 * float(
        np.sum(1.0 / np.tan(interior_angles(polygon) / 2)))
    assert area(shrunk) == pytest.approx(expected, rel=1e-9)


@pytest.mark.slow
@pytest.mark.parametrize("polygon", [OCTAGON, HEXAGON], ids=["octagon", "hexagon"])
def test_shrunk_polygon_is_the_set_at_distance_margin(polygon):
    margin = 0.012
    shrunk = shrink_polygon(polygon, margin)
    rng = np.random.default_rng(7)
    low, high = polygon.min(axis=0) - 0.02, polygon.max(axis=0) + 0.02
    for point in rng.uniform(low, high, size=(600, 2)):
        depth = signed_distance(point, polygon)
        if depth > margin + 1e-9:
            assert signed_distance(point, shrunk) > 0
        elif depth < margin - 1e-9:
            assert signed_distance(point, shrunk) < 0


@pytest.mark.parametrize("polygon, margin", [
    (rectangle(0.0, 0.008, 0.0, 0.2), 0.005),  # 8 mm wide, needs 10 mm
    (rectangle(0.0, 0.2, 0.0, 0.2), 0.11),
    (OCTAGON, 0.11),
    (TRIANGLE, 0.5),  # inradius 0.4142
])
def test_shrink_too_narrow_is_empty(polygon, margin):
    shrunk = shrink_polygon(polygon, margin)
    assert shrunk.shape == (0, 2)


def test_shrink_triangle_just_wide_enough():
    inradius = 2.0 / (2.0 + 2.0 * math.sqrt(2.0))  # area / semi-perimeter = 1 / (1 + √2)
    shrunk = shrink_polygon(TRIANGLE, 0.9 * inradius)
    assert len(shrunk) == 3
    # a homothetic copy about the incentre, scaled by 1 − d/r
    assert area(shrunk) == pytest.approx(area(TRIANGLE) * 0.1**2, rel=1e-9)


# --- chord ----------------------------------------------------------------------------------


@pytest.mark.parametrize("polygon", [SQUARE, SQUARE[::-1]], ids=["ccw", "cw"])
def test_chord_square(polygon):
    assert chord(polygon, 0, 0.5) == pytest.approx((-1.0, 1.0))
    assert chord(polygon, 1, -0.3) == pytest.approx((-1.0, 1.0))
    assert chord(polygon, 0, 1.0) == pytest.approx((-1.0, 1.0))  # along the top edge
    assert chord(polygon, 1, -1.0) == pytest.approx((-1.0, 1.0))  # along the left edge
    assert chord(polygon, 0, 1.0001) is None
    assert chord(polygon, 1, -3.0) is None


@pytest.mark.parametrize("polygon", [TRIANGLE, TRIANGLE[::-1]], ids=["ccw", "cw"])
def test_chord_triangle(polygon):
    assert chord(polygon, 0, 0.5) == pytest.approx((0.5, 1.5))
    assert chord(polygon, 0, 0.0) == pytest.approx((0.0, 2.0))  # the base edge
    assert chord(polygon, 0, 1.0) == pytest.approx((1.0, 1.0))  # tangent at the apex
    assert chord(polygon, 0, 1.01) is None
    assert chord(polygon, 0, -0.01) is None
    assert chord(polygon, 1, 0.5) == pytest.approx((0.0, 0.5))
    assert chord(polygon, 1, 1.5) == pytest.approx((0.0, 0.5))
    assert chord(polygon, 1, 1.0) == pytest.approx((0.0, 1.0))  # through the apex
    assert chord(polygon, 1, 0.0) == pytest.approx((0.0, 0.0))  # tangent at a base vertex
    assert chord(polygon, 1, 2.0) == pytest.approx((0.0, 0.0))
    assert chord(polygon, 1, 2.1) is None


def test_chord_diamond_through_vertices():
    assert chord(DIAMOND, 0, 0.0) == pytest.approx((-1.0, 1.0))
    assert chord(DIAMOND, 0, 0.5) == pytest.approx((-0.5, 0.5))
    assert chord(DIAMOND, 1, -0.25) == pytest.approx((-0.75, 0.75))
    assert chord(DIAMOND, 0, 1.0) == pytest.approx((0.0, 0.0))
    assert chord(DIAMOND, 1, 1.2) is None


@pytest.mark.parametrize("polygon", [OCTAGON, HEXAGON], ids=["octagon", "hexagon"])
@pytest.mark.parametrize("axis", [0, 1])
def test_chord_ends_on_the_boundary(polygon, axis):
    other = 1 - axis
    lo, hi = polygon[:, other].min(), polygon[:, other].max()
    for at in np.linspace(lo, hi, 23)[1:-1]:
        low, high = chord(polygon, axis, at)
        assert low < high
        for value, expected in ((low, 0.0), (high, 0.0), (0.5 * (low + high), None)):
            point = np.empty(2)
            point[axis], point[other] = value, at
            if expected is None:
                assert signed_distance(point, polygon) > 0
            else:
                assert signed_distance(point, polygon) == pytest.approx(0.0, abs=1e-12)
        for outside in (low - 1e-6, high + 1e-6):
            point = np.empty(2)
            point[axis], point[other] = outside, at
            assert signed_distance(point, polygon) < 0
    assert chord(polygon, axis, hi + 1e-6) is None
    assert chord(polygon, axis, lo - 1e-6) is None


# --- PreparedPolygon, polygon_shape, the polygon table --------------------------------------------------------------


def random_polygons(rng, count):
    """Convex hulls, axis-aligned and turned rectangles, two-feet hulls, snapped (ties, collinear),
    degenerate (a point, a segment, repeated vertices, zero coordinates), either orientation."""
    out = []
    for i in range(count):
        kind = i % 6
        if kind == 0:
            points = rng.normal(size=(int(rng.integers(3, 12)), 2)) * rng.choice([0.01, 0.1, 1.0])
            polygon = points[ConvexHull(points).vertices]
        elif kind == 1:
            x0, y0, width, depth = *rng.normal(size=2) * 0.3, *rng.uniform(0.02, 0.3, 2)
            polygon = rectangle(x0, x0 + width, y0, y0 + depth)
        elif kind == 2:
            c, s = np.cos(rng.uniform(0, np.pi)), np.sin(rng.uniform(0, np.pi))
            polygon = rectangle(-0.1, 0.15, -0.05, 0.05) @ np.array([[c, s], [-s, c]]) + rng.normal(size=2)
        elif kind == 3:
            a, b = rng.uniform(-0.2, 0.2, 2), rng.uniform(-0.2, 0.2, 2)
            polygon = hull(rectangle(a[0], a[0] + 0.2, a[1], a[1] + 0.1), rectangle(b[0], b[0] + 0.2, b[1], b[1] + 0.1))
        elif kind == 4:
            points = np.round(rng.normal(size=(10, 2)) * 4) / 4
            polygon = points[ConvexHull(points).vertices] if len(np.unique(points, axis=0)) > 3 else SQUARE
        else:
            polygon = rng.normal(size=(int(rng.integers(1, 6)), 2))
            polygon[-1] = polygon[0] if len(polygon) > 2 else polygon[-1]
            polygon[:, int(rng.integers(2))] *= float(rng.choice([1.0, 0.0, -0.0]))
        out.append(polygon[::-1] if rng.random() < 0.5 else polygon)
    return out


def test_polygon_shape_is_counter_clockwise_with_its_area():
    rng = np.random.default_rng(7)
    for polygon in [SQUARE, TRIANGLE, DIAMOND, OCTAGON, HEXAGON, *random_polygons(rng, 300)]:
        vertices, area2 = polygon_shape(polygon.tolist())
        following = np.roll(polygon, -1, axis=0)
        signed = float(np.sum(polygon[:, 0] * following[:, 1] - following[:, 0] * polygon[:, 1]))
        assert vertices == [tuple(v) for v in (polygon[::-1] if signed < 0.0 else polygon).tolist()]
        true_area2 = abs(signed)
        assert area2 == pytest.approx(true_area2, rel=1e-12, abs=1e-15) and area2 >= 0.0
    assert polygon_shape([]) == ([], 0.0)  # no vertex: no interior
    prepared = PreparedPolygon(SQUARE[::-1])
    assert prepared.vertices == [tuple(v) for v in SQUARE.tolist()] and prepared.area2 > 0.0


def test_shrink_a_point_or_a_segment_is_empty():
    assert shrink_polygon(np.array([[0.1, 0.2]]), 0.01).shape == (0, 2)
    assert shrink_polygon(np.array([[0.0, 0.0], [1.0, 0.0]]), 0.01).shape == (0, 2)


def test_polygon_table_prepares_each_entry_once():
    """The run's table (one entry per polygon object) gives each entry's PreparedPolygon, made once, the
    vertices counter-clockwise and the area of polygon_shape."""
    from gaitfix.compensation.loop.limits import polygon_table

    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    triangle = np.array([[0.0, 0.0], [0.0, 1.0], [1.0, 0.0]])  # clockwise
    table = polygon_table([square] * 4 + [None, triangle])
    assert table.index.tolist() == [0, 0, 0, 0, -1, 1] and table[4] is None
    assert table.prepared(0) is table.prepared(0)
    assert table.prepared(1).vertices == [(1.0, 0.0), (0.0, 1.0), (0.0, 0.0)]
    for entry, polygon in enumerate((square, triangle)):
        vertices, area2 = polygon_shape(polygon.tolist())
        prepared = table.prepared(entry)
        assert (prepared.vertices, prepared.area2) == (vertices, area2)