"""FF-3's limiter geometry (gaitfix.geometry.nearest) and its rule (limiter.limit_support), against
brute force (exact enumeration over the polygon's edges for its nearest point), on random convex
polygons, yawed soles, two-foot hulls, shrunk soles (edges at rounding distance, polygons narrower
than two margins) and degenerate ones."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, event, given, settings
from hypothesis import strategies as st
from scipy.spatial import ConvexHull

from gaitfix.compensation.loop.limiter import limit_support
from gaitfix.compensation.loop.limits import PreparedPolygon
from gaitfix.geometry.nearest import nearest_point
from gaitfix.geometry.polygons import shrink_polygon

PROPERTY = settings(max_examples=400, deadline=None)
TOL = 1e-9  # [m] against brute force
MARGIN = 0.015
SOLE = np.array([[-0.11, -0.04], [0.11, -0.04], [0.11, 0.04], [-0.11, 0.04]])  # 0.22 × 0.08 m
# the issue's straight-walk sole shrunk by 5 mm: the top edge from (0.095, −0.02500000000000001) to
# (−0.095, −0.025000000000000005), not level by rounding
ISSUE_SOLE = shrink_polygon(np.array([[-0.1, -0.08], [0.1, -0.08], [0.1, -0.020000000000000004],
                                      [-0.1, -0.020000000000000004]]), 0.005)


def turned(points, yaw, offset=(0.0, 0.0)):
    c, s = math.cos(yaw), math.sin(yaw)
    return np.asarray(points, dtype=float) @ np.array([[c, s], [-s, c]]) + np.asarray(offset)


def shrunk(polygon):
    """As the pipeline gives it: shrunk by the margin, its centre when narrower than two margins."""
    small = shrink_polygon(polygon, MARGIN)
    return small if len(small) else polygon.mean(axis=0, keepdims=True)


coordinate = st.floats(-0.3, 0.3, allow_nan=False)
angle = st.floats(-math.pi, math.pi, allow_nan=False)


@st.composite
def polygons(draw):
    """A convex polygon (M, 2) [m] of one of the kinds the loop meets, either orientation."""
    kind = draw(st.sampled_from(["hull", "yawed", "two feet", "shrunk sole", "shrunk two feet", "narrow",
                                 "segment", "point", "straight sole"]))
    offset = (draw(coordinate), draw(coordinate))
    if kind == "hull":
        points = np.array(draw(st.lists(st.tuples(coordinate, coordinate), min_size=3, max_size=10)))
        assume(len(np.unique(points, axis=0)) >= 3)
        try:
            polygon = points[ConvexHull(points).vertices]
        except Exception:  # collinear
            assume(False)
    elif kind in ("yawed", "shrunk sole"):
        polygon = turned(SOLE, draw(angle), offset)
    elif kind in ("two feet", "shrunk two feet"):
        yaw = draw(angle)
        left = turned(SOLE, yaw + draw(st.floats(-0.2, 0.2)), offset)
        right = turned(SOLE, yaw, np.asarray(offset) + turned([[draw(st.floats(-0.3, 0.3)), -0.18]], yaw)[0])
        points = np.concatenate([left, right])
        polygon = points[ConvexHull(points).vertices]
    elif kind == "narrow":  # narrower than (or exactly) two margins: a point or a sliver
        width = draw(st.sampled_from([0.02, 2 * MARGIN, 2 * MARGIN + 1e-12, 0.031]))
        polygon = turned(np.array([[-0.1, -width / 2], [0.1, -width / 2], [0.1, width / 2], [-0.1, width / 2]]),
                         draw(angle), offset)
    elif kind == "segment":
        polygon = np.array([offset, (draw(coordinate), draw(coordinate))])
    elif kind == "point":
        polygon = np.array([offset])
    else:
        polygon = ISSUE_SOLE
    if kind.startswith("shrunk") or kind == "narrow":
        polygon = shrunk(polygon)
    return polygon[::-1] if draw(st.booleans()) else polygon


# --- brute force --------------------------------------------------------------------------------


def ccw(polygon):
    """The polygon's vertices counter-clockwise (as given when it has no area)."""
    p = np.asarray(polygon, dtype=float)
    area2 = np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1])
    return p[::-1] if area2 < 0 else p


def edges(polygon):
    p = ccw(polygon)
    return p, np.roll(p, -1, axis=0) - p


def on_edges(polygon, z):
    """Nearest point of each edge to z, (M, 2)."""
    a, d = edges(polygon)
    length2 = np.sum(d * d, axis=1)
    t = np.where(length2 > 0, np.sum((z - a) * d, axis=1) / np.where(length2 > 0, length2, 1.0), 0.0)
    return a + np.clip(t, 0.0, 1.0)[:, None] * d


def inside(polygon, z, tolerance=0.0):
    a, d = edges(polygon)
    area2 = np.sum(a[:, 0] * np.roll(a[:, 1], -1) - np.roll(a[:, 0], -1) * a[:, 1])
    length = np.hypot(d[:, 0], d[:, 1])
    cross = d[:, 0] * (z[1] - a[:, 1]) - d[:, 1] * (z[0] - a[:, 0])
    return area2 > 0 and bool(np.all(cross >= -tolerance * length))


def brute_nearest(polygon, z):
    z = np.asarray(z, dtype=float)
    if inside(polygon, z):
        return z
    points = on_edges(polygon, z)
    return points[np.argmin(np.hypot(*(points - z).T))]


def distance_to(polygon, z):
    return float(np.hypot(*(brute_nearest(polygon, z) - z)))


# --- the properties --------------------------------------------------------------------------------


@pytest.mark.slow
@PROPERTY
@given(data=st.data())
def test_the_nearest_point_is_the_polygons_nearest_point(data):
    """nearest_point of any point, inside or out, is the polygon's point nearest to it (to 1e-9 m)."""
    polygon = data.draw(polygons())
    z = polygon.mean(axis=0) + [data.draw(st.floats(-0.4, 0.4)), data.draw(st.floats(-0.4, 0.4))]
    prepared = PreparedPolygon(polygon)
    got = np.array(nearest_point(prepared.vertices, prepared.area2, *z))
    expected = brute_nearest(polygon, z)
    assert np.hypot(*(got - expected)) <= TOL, (polygon.tolist(), z.tolist(), got, expected)


def limiter_case(data):
    """A limiter's inputs: polygon, F_z [N], μ F_z [N], slopes [m], asked force [N], desired ZMP p and asked
    ZMP z [m] (the moments are ``(p − z) F_z``)."""
    polygon = data.draw(polygons())
    fz = data.draw(st.floats(50.0, 1500.0))
    mu_fz = data.draw(st.floats(0.0, 800.0))
    slope = [data.draw(st.sampled_from([0.0, 0.6, 0.8, 1.1])) for _ in range(2)]
    force = [data.draw(st.floats(-600.0, 600.0)) for _ in range(2)]
    p = polygon.mean(axis=0) + [data.draw(st.floats(-0.05, 0.05)), data.draw(st.floats(-0.05, 0.05))]
    z = polygon.mean(axis=0) + [data.draw(st.floats(-0.3, 0.3)), data.draw(st.floats(-0.3, 0.3))]
    return polygon, fz, mu_fz, slope, force, p, z


@pytest.mark.slow
@PROPERTY
@given(data=st.data())
def test_limit_support_gives_the_cut_to_the_flywheel_where_friction_allows(data):
    """FF-3's limiter as the loop runs it: the force clamped to the asked force's friction box (the
    asked one where it is inside), the pendulum's moment following it along h, and the ZMP P's point
    nearest the one that leaves (brute force, 1e-9 m), the flywheel taking the whole cut F_z (z − n)."""
    from gaitfix.compensation.loop.limits import friction_boxes

    polygon, fz, mu_fz, slope, force, p, z = limiter_case(data)
    moment = ((p - z) * fz).tolist()
    prepared = PreparedPolygon(polygon)
    args = (force[0], moment[0], force[1], moment[1], *slope, fz, mu_fz, *p.tolist(), prepared)
    got = limit_support(*args)
    half = friction_boxes(force[0], force[1], mu_fz)
    clamped = [min(max(force[j], -half[j]), half[j]) for j in range(2)]
    event("friction binds" if clamped != list(force) else "friction free")
    assert [got[0], got[2]] == clamped
    left = z - np.array([slope[j] * (clamped[j] - force[j]) for j in range(2)]) / fz  # the ZMP friction leaves
    q = p - np.array([got[1], got[3]]) / fz
    near = brute_nearest(polygon, left)
    assert np.hypot(*(q - near)) <= TOL


def test_the_straight_walks_rounded_edge_is_not_a_corner():
    """The issue's case: the shrunk sole's top edge is y = −0.02500000000000001 … −0.025000000000000005
    (not level); an asked ZMP mid-foot, 9–24 mm above it, goes straight down onto it, friction binding or not."""
    polygon = ISSUE_SOLE
    top = polygon[:, 1].max()
    assert {-0.02500000000000001, -0.025000000000000005} <= set(polygon[:, 1].tolist())  # the rounding is there
    prepared = PreparedPolygon(polygon)
    for dy in (0.009, 0.015, 0.024):
        for x in (-0.05, 0.0, 0.03):
            got = nearest_point(prepared.vertices, prepared.area2, x, top + dy)
            assert abs(got[0] - x) <= TOL and abs(got[1] - top) <= 1e-15, (dy, x, got)
            for force in ((0.0, 0.0), (30.0, 0.0), (0.0, 400.0)):  # friction free, and binding (μ F_z = 200 N)
                moment = (0.0, -(top + dy) * 500.0)  # p = 0: the asked ZMP (x, top + dy) … as a moment about p
                f_s, m_s, f_l, m_l = limit_support(force[0], -x * 500.0, force[1], moment[1], 0.0, 0.0, 500.0,
                                                   200.0, 0.0, 0.0, prepared)
                q = (-m_s / 500.0, -m_l / 500.0)
                assert abs(q[0] - x) <= TOL and abs(q[1] - top) <= 1e-12, (dy, x, force, q)
