"""Support polygon geometry: hull, signed distances, polygons of a pattern."""

import numpy as np
import pytest
from references import signed_distance

from gaitfix.dynamics.support import support_polygons
from gaitfix.geometry.polygons import convex_hull, margins
from gaitfix.kinematics.standard_posture import standard_posture

SQUARE = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])


def test_hull_of_square_with_interior_points_is_the_square_ccw():
    points = np.vstack([SQUARE[::-1], [[0.5, 0.5], [0.2, 0.7]]])
    hull = convex_hull(points)
    assert len(hull) == 4
    assert {tuple(p) for p in hull} == {tuple(p) for p in SQUARE}
    area = 0.5 * np.sum(hull[:, 0] * np.roll(hull[:, 1], -1) - np.roll(hull[:, 0], -1) * hull[:, 1])
    assert area == pytest.approx(1.0)  # positive: counter-clockwise


@pytest.mark.parametrize(
    "point, expected",
    [
        ((0.5, 0.5), 0.5),
        ((0.1, 0.5), 0.1),
        ((1.0, 0.3), 0.0),
        ((1.3, 0.5), -0.3),
        ((2.0, 2.0), -np.sqrt(2.0)),  # outside, nearest is the corner
        ((-0.4, -0.3), -0.5),
    ],
)
def test_signed_distance_inside_positive_outside_negative(point, expected):
    assert signed_distance(np.array(point), SQUARE) == pytest.approx(expected)


def test_double_support_polygon_spans_both_feet(biped130, standing_pattern):
    polygons = support_polygons(biped130, standing_pattern)
    x0, x1, y0, y1 = biped130.legs["left"].sole_rect
    feet_y = standard_posture(biped130).feet["left"][1]
    hull = polygons[0]
    assert hull[:, 0].min() == pytest.approx(x0) and hull[:, 0].max() == pytest.approx(x1)
    assert hull[:, 1].max() == pytest.approx(feet_y + y1)
    assert hull[:, 1].min() == pytest.approx(-feet_y - y1)
    (d,) = margins(polygons, np.zeros((len(standing_pattern), 2)))
    assert np.allclose(d, min(-x0, x1, feet_y + y1))


def test_single_support_and_flight_polygons(biped130, standing_pattern):
    n = len(standing_pattern)
    contact = np.zeros(n)
    contact[: n // 2] = 1.0
    pattern = standing_pattern.with_columns(
        rfoot_contact=contact, lfoot_contact=np.zeros(n), lfoot_z=np.full(n, 0.05)
    )
    polygons = support_polygons(biped130, pattern)
    assert polygons[-1] is None
    assert len(polygons[0]) == 4
    assert np.all(polygons[0][:, 1] < 0)  # the right foot only
    assert np.isnan(margins(polygons, np.zeros((n, 2)))[0][-1])


def test_tilted_foot_in_contact_is_rejected_with_row_and_column(biped130, standing_pattern):
    from gaitfix.dynamics.support import check_soles_on_ground
    from gaitfix.errors import PatternError

    n = len(standing_pattern)
    pitch = np.zeros(n)
    pitch[7] = 0.05  # toe 7 mm down, heel 4 mm up
    with pytest.raises(PatternError) as info:
        check_soles_on_ground(biped130, standing_pattern.with_columns(lfoot_pitch=pitch))
    assert info.value.row == 8 and info.value.column == "lfoot_pitch"
    check_soles_on_ground(biped130, standing_pattern)


@pytest.mark.slow
def test_distances_match_a_dense_boundary_search():
    from references import signed_distances
    rng = np.random.default_rng(3)
    points = rng.uniform(-1.0, 2.0, (200, 2))
    hexagon = convex_hull(np.array([[0, 0], [1, 0], [1.5, 0.6], [1, 1.2], [0, 1.2], [-0.4, 0.6]], float))
    s = np.linspace(0.0, 1.0, 4001)[:, None]
    boundary = np.concatenate([a + s * (b - a) for a, b in zip(hexagon, np.roll(hexagon, -1, axis=0))])
    nearest = np.min(np.linalg.norm(points[:, None] - boundary[None], axis=2), axis=1)
    got = signed_distances(points, hexagon)
    assert np.abs(np.abs(got) - nearest).max() < 1e-3
    edges = list(zip(hexagon, np.roll(hexagon, -1, axis=0)))
    inside = np.array([all((b - a)[0] * (p - a)[1] - (b - a)[1] * (p - a)[0] >= 0 for a, b in edges)
                       for p in points])
    assert np.array_equal(got > 0, inside)


@pytest.mark.slow
def test_each_samples_polygon_is_its_own_hull_shared_by_the_samples_like_it(biped130, walk_pattern):
    from gaitfix.dynamics.support import sole_corners_world

    polygons = support_polygons(biped130, walk_pattern)
    corners = {side: sole_corners_world(biped130, walk_pattern, side)[:, :, :2] for side in biped130.legs}
    keys = []
    for k, polygon in enumerate(polygons):
        touching = [side for side in biped130.legs if walk_pattern.foot(side).contact[k]]
        points = np.concatenate([corners[side][k] for side in touching]) if touching else None
        keys.append((tuple(touching), None if points is None else points.tobytes()))
        if points is None:
            assert polygon is None
        else:
            np.testing.assert_array_equal(polygon, convex_hull(points))
    objects = {}
    for key, polygon in zip(keys, polygons):  # one object per key, a different one for each key
        if polygon is not None:
            assert objects.setdefault(key, polygon) is polygon
    assert len({id(p) for p in objects.values()}) == len(objects) > 10


def test_margins_are_each_samples_own_signed_distances_bit_for_bit():
    """margins measures all the samples at once (by corner count, each point against its own polygon's edges):
    the floats of signed_distances of each point and polygon alone, the sign of a zero included (points on
    corners and edges), NaN in flight."""
    from references import signed_distances
    rng = np.random.default_rng(5)
    hulls = [convex_hull(rng.normal(size=(m, 2))) for m in (3, 4, 4, 6, 9, 12)] + [SQUARE]
    polygons = [None if rng.random() < 0.1 else hulls[rng.integers(len(hulls))] for _ in range(600)]
    desired, real = rng.normal(size=(600, 2)), rng.normal(size=(600, 2))
    for k, polygon in enumerate(polygons):  # a third of the points on a corner or the middle of an edge
        if polygon is not None and k % 3 == 0:
            i = rng.integers(len(polygon))
            desired[k] = polygon[i] if k % 2 else 0.5 * (polygon[i] + polygon[(i + 1) % len(polygon)])
    got = margins(polygons, desired, real)
    for points, distances in zip((desired, real), got):
        for k, polygon in enumerate(polygons):
            if polygon is None:
                assert np.isnan(distances[k])
            else:
                alone = signed_distances(points[k:k + 1], polygon)[0]
                assert distances[k] == alone and np.signbit(distances[k]) == np.signbit(alone), k
    assert np.any(got[0] == 0.0)
