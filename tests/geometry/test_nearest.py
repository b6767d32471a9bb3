"""FF-3's 2-D limiter geometry (gaitfix.geometry.nearest) and its rule (limiter.limit_planes), against
brute force: exact enumeration over the polygon's edges (its nearest point), the polygon clipped by the
box (P ∩ B), vertex-to-edge distances (the least flywheel distance d*) and dense samples of the edges
(the least move among the pairs at d*), on random convex polygons, yawed soles, two-foot hulls, shrunk
soles (edges at rounding distance, polygons narrower than two margins) and degenerate ones."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, event, given, settings
from hypothesis import strategies as st
from scipy.spatial import ConvexHull

from gaitfix.compensation.loop.limiter import limit_planes, limit_support
from gaitfix.compensation.loop.limits import PreparedPolygon
from gaitfix.geometry.nearest import box_gap, zmp_target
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


@st.composite
def boxes(draw, polygon):
    """A box (lo_x, lo_y, hi_x, hi_y) near the polygon: thin, flat, large or a point, apart or across."""
    centre = polygon.mean(axis=0) + [draw(st.floats(-0.4, 0.4)), draw(st.floats(-0.4, 0.4))]
    half = [draw(st.sampled_from([0.0, 1e-3, 0.02, 0.1, 0.3, 10.0])) for _ in range(2)]
    return (centre[0] - half[0], centre[1] - half[1], centre[0] + half[0], centre[1] + half[1])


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


def clipped(polygon, box, tolerance=0.0):
    """P ∩ B by clipping P's vertices against B's four sides, moved out by ``tolerance`` (an empty array
    when apart)."""
    lo_x, lo_y, hi_x, hi_y = box
    points = [tuple(p) for p in ccw(polygon)]
    for axis, bound, keep in ((0, lo_x, 1), (0, hi_x, -1), (1, lo_y, 1), (1, hi_y, -1)):
        out = []
        for i, p in enumerate(points):
            q = points[(i + 1) % len(points)]
            dp, dq = keep * (p[axis] - bound) + tolerance, keep * (q[axis] - bound) + tolerance
            if dp >= 0:
                out.append(p)
            if dp * dq < 0:
                s = dp / (dp - dq)
                out.append((p[0] + s * (q[0] - p[0]), p[1] + s * (q[1] - p[1])))
        points = out
        if not points:
            break
    return np.array(points).reshape(-1, 2)


def brute_apart(polygon, box):
    """d* = dist(P, B): 0 when they meet, else the least vertex-to-edge distance either way."""
    lo_x, lo_y, hi_x, hi_y = box
    corners = np.array([[lo_x, lo_y], [hi_x, lo_y], [hi_x, hi_y], [lo_x, hi_y]])
    if len(clipped(polygon, box, 1e-13)) or inside(polygon, corners.mean(axis=0), 1e-13):
        return 0.0
    from_vertices = min(box_gap(x, y, box) for x, y in ccw(polygon).tolist())
    return min(from_vertices, min(distance_to(polygon, c) for c in corners))


def least_move_at(polygon, box, z, level):
    """Brute min ‖q − z‖ over the points of P's edges with gap ≤ level (dense samples and the exact
    candidates: vertices, the box corners' nearest points, the nearest points to z)."""
    a, d = edges(polygon)
    lo_x, lo_y, hi_x, hi_y = box
    t = np.linspace(0.0, 1.0, 4001)
    samples = [a[:, None, :] + t[None, :, None] * d[:, None, :]]
    for c in ([lo_x, lo_y], [hi_x, lo_y], [hi_x, hi_y], [lo_x, hi_y], z):
        samples.append(on_edges(polygon, np.asarray(c, dtype=float))[:, None, :])
    points = np.concatenate([s.reshape(-1, 2) for s in samples])
    gaps = np.hypot(np.maximum.reduce([lo_x - points[:, 0], 0 * points[:, 0], points[:, 0] - hi_x]),
                    np.maximum.reduce([lo_y - points[:, 1], 0 * points[:, 1], points[:, 1] - hi_y]))
    moves = np.hypot(*(points - z).T)[gaps <= level]
    return float(moves.min()) if moves.size else math.inf


def target(polygon, box, z):
    prepared = PreparedPolygon(polygon)
    box, z = tuple(map(float, box)), tuple(map(float, z))  # Python floats, as the loop has them
    return np.array(zmp_target(prepared.vertices, prepared.area2, prepared.slack, box, *z)), prepared


# --- the properties --------------------------------------------------------------------------------


@pytest.mark.slow
@PROPERTY
@given(data=st.data())
def test_where_friction_does_not_bind_the_zmp_goes_to_the_nearest_point(data):
    """B holds the polygon's nearest point to z: the target is that point (to 1e-9 m)."""
    polygon = data.draw(polygons())
    z = polygon.mean(axis=0) + [data.draw(st.floats(-0.4, 0.4)), data.draw(st.floats(-0.4, 0.4))]
    expected = brute_nearest(polygon, z)
    box = data.draw(st.one_of(st.just((-10.0, -10.0, 10.0, 10.0)), boxes(polygon)))
    assume(box_gap(*expected, box) == 0.0)
    got, _ = target(polygon, box, z)
    assert np.hypot(*(got - expected)) <= TOL, (polygon.tolist(), box, z.tolist(), got, expected)


@pytest.mark.slow
@PROPERTY
@given(data=st.data())
def test_the_target_minimises_the_flywheel_then_the_move(data):
    """In P (to rounding); its gap to B is the least one d* (the flywheel's moment F_z d*, brute force) to
    within ε; it moves no further than the nearest of the exact least-gap points; where P meets B it is
    at least as near as the point of P ∩ B nearest to z, B widened by 2ε (the ties)."""
    polygon = data.draw(polygons())
    box = data.draw(boxes(polygon))
    z = polygon.mean(axis=0) + [data.draw(st.floats(-0.4, 0.4)), data.draw(st.floats(-0.4, 0.4))]
    got, prepared = target(polygon, box, z)
    assert distance_to(polygon, got) <= 1e-12
    apart = brute_apart(polygon, box)
    gap = box_gap(*got, box)
    assert apart - 1e-12 <= gap <= apart + prepared.slack + 1e-12
    move = float(np.hypot(*(got - z)))
    assert move <= least_move_at(polygon, box, z, apart + 0.1 * prepared.slack) + TOL  # ties: ours reach ε
    if apart == 0.0:
        slack = 2.0 * prepared.slack
        wide = (box[0] - slack, box[1] - slack, box[2] + slack, box[3] + slack)
        meet = clipped(polygon, wide)
        if len(meet):
            assert move >= distance_to(meet, z) - TOL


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
def test_limit_planes_keeps_friction_and_polygon_and_the_least_flywheel(data):
    """The limiter's outputs: F in the friction disc (its box along the force N that puts the ZMP at P's
    nearest point), the ZMP p − M / F_z in P, the flywheel moment ‖M − M_u − h (F − F_u)‖ equal to F_z d*
    (brute) to within F_z ε; the ZMP at P's nearest point when N is in the disc; unchanged when nothing binds."""
    polygon, fz, mu_fz, slope, force, p, z = limiter_case(data)
    moment = ((p - z) * fz).tolist()  # Python floats, as the loop has them
    prepared = PreparedPolygon(polygon)
    f_s, m_s, f_l, m_l = limit_planes(force[0], moment[0], force[1], moment[1], *slope, fz, mu_fz, *p.tolist(),
                                      prepared)
    out_f, out_m = np.array([f_s, f_l]), np.array([m_s, m_l])
    near = brute_nearest(polygon, z)
    need = np.array([force[j] + (z[j] - near[j]) * fz / slope[j] if slope[j] else force[j] for j in range(2)])
    norm = np.hypot(*need)
    half = mu_fz * np.abs(need) / norm if norm > 0 else np.full(2, mu_fz * math.sqrt(0.5))
    assert np.all(np.abs(out_f) <= half * (1 + 1e-12) + 1e-12)
    q = p - out_m / fz
    assert distance_to(polygon, q) <= 1e-12
    if norm < mu_fz * (1 - 1e-9) and all(slope):
        assert np.hypot(*(q - near)) <= TOL
    reach = []  # B per plane: z − h s / F_z, |F + s| ≤ half
    for j in range(2):
        ends = sorted((z[j] - slope[j] * (half[j] - force[j]) / fz, z[j] + slope[j] * (half[j] + force[j]) / fz))
        reach.append(ends)
    box = (reach[0][0], reach[1][0], reach[0][1], reach[1][1])
    wheel = out_m - np.array(moment) - np.array(slope) * (out_f - force)
    apart = brute_apart(polygon, box)
    assert fz * (apart - 1e-11) <= np.hypot(*wheel) <= fz * (apart + prepared.slack + 1e-11), (
        polygon.tolist(), fz, mu_fz, slope, force, p.tolist(), z.tolist(), (f_s, m_s, f_l, m_l))
    if all(abs(force[j]) <= half[j] for j in range(2)) and inside(polygon, z):
        assert (f_s, m_s, f_l, m_l) == (force[0], moment[0], force[1], moment[1])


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
    for dy in (0.009, 0.015, 0.024):
        for x in (-0.05, 0.0, 0.03):
            z = np.array([x, top + dy])
            for box in ((-10.0, -10.0, 10.0, 10.0), (x - 0.01, top + 0.03, x + 0.01, top + 0.05)):  # B above P
                got, _ = target(polygon, box, z)
                assert abs(got[0] - x) <= TOL and abs(got[1] - top) <= 1e-15, (dy, x, box, got)
