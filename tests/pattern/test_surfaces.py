"""The contact surfaces: sole normals and slopes, the surface under the ZMP, soles at rest on any ground."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import assert_names, standing_columns

from gaitfix.errors import PatternError
from gaitfix.pattern.contract import MAX_SLOPE, contact_phase_starts
from gaitfix.pattern.gait_pattern import GaitPattern
from gaitfix.pattern.surfaces import sole_normals, sole_slope, surface_height, zmp_height


def test_level_soles_have_the_vertical_normal_exactly():
    cols = standing_columns()
    normals = sole_normals(cols, "lfoot")
    assert normals.tobytes() == np.tile([0.0, 0.0, 1.0], (len(cols["t"]), 1)).tobytes()
    assert np.all(sole_slope(cols, "rfoot") == 0.0)


def test_the_normal_is_the_rotations_z_axis_and_the_plane_holds_the_sole():
    from gaitfix.geometry.lie import rpy_matrix

    rng = np.random.default_rng(4)
    cols = {f"lfoot_{a}": rng.uniform(-0.4, 0.4, 50) for a in ("roll", "pitch", "yaw")}
    cols.update({f"lfoot_{a}": rng.uniform(-1, 1, 50) for a in "xyz"})
    rotation = rpy_matrix(np.stack([cols["lfoot_roll"], cols["lfoot_pitch"], cols["lfoot_yaw"]], axis=1))
    np.testing.assert_allclose(sole_normals(cols, "lfoot"), rotation[:, :, 2], atol=1e-15)
    np.testing.assert_allclose(np.cos(sole_slope(cols, "lfoot")), rotation[:, 2, 2], atol=1e-15)
    # a point of the sole plane (x, y along the sole's own axes) is at the plane's height
    origin = np.stack([cols[f"lfoot_{a}"] for a in "xyz"], axis=1)
    point = origin + np.einsum("nij,j->ni", rotation, [0.07, -0.03, 0.0])
    np.testing.assert_allclose(surface_height(cols, "lfoot", point[:, 0], point[:, 1]), point[:, 2], atol=1e-14)


def test_the_zmp_height_is_the_common_height_of_level_soles_bit_for_bit():
    cols = standing_columns()
    assert np.all(zmp_height(cols) == 0.0)
    lifted = {**cols, **{c: cols[c] + 1.0 for c in ("lfoot_z", "rfoot_z")},
              "zmp_x": np.linspace(-0.3, 0.4, len(cols["t"]))}
    assert np.all(zmp_height(lifted) == 1.0)
    pattern = GaitPattern.from_columns(lifted)
    assert np.all(pattern.zmp[:, 2] == 1.0)
    assert np.all(GaitPattern.from_columns({**lifted, "zmp_z": np.full(len(cols["t"]), 0.5)}).zmp[:, 2] == 0.5)


def test_the_zmp_height_blends_across_double_support_and_follows_time_in_flight():
    cols = standing_columns(n=5)
    cols.update(lfoot_x=np.zeros(5), rfoot_x=np.full(5, 0.4), lfoot_y=np.zeros(5), rfoot_y=np.zeros(5),
                lfoot_z=np.zeros(5), rfoot_z=np.full(5, 0.08), zmp_y=np.zeros(5),
                zmp_x=np.array([0.0, 0.1, 0.3, 0.4, 0.4]),
                lfoot_contact=np.array([1.0, 1, 1, 0, 0]), rfoot_contact=np.array([1.0, 1, 1, 1, 0]))
    height = zmp_height(cols)
    np.testing.assert_allclose(height[:4], [0.0, 0.02, 0.06, 0.08], atol=1e-15)
    assert height[4] == 0.08  # in flight: held after the last contact
    cols["lfoot_contact"][4] = 1.0
    cols["rfoot_contact"][3] = 0.0
    assert zmp_height(cols)[3] == pytest.approx(0.5 * (0.06 + 0.0))  # flight between two contacts: linear in time


def test_a_sole_on_a_slope_gives_the_height_of_the_slope_under_the_zmp():
    cols = standing_columns(n=3)
    pitch = np.radians(10.0)  # toes down: the plane falls by tan(10°) per metre forward
    cols.update(lfoot_pitch=np.full(3, pitch), rfoot_contact=np.zeros(3), rfoot_z=np.full(3, 0.05),
                zmp_x=np.full(3, 0.1), zmp_y=cols["lfoot_y"].copy())
    np.testing.assert_allclose(zmp_height(cols), -0.1 * np.tan(pitch), rtol=1e-14)


def test_contact_phases_start_at_touchdown():
    contact = np.array([1.0, 1, 0, 0, 1, 1, 1, 0, 1])
    assert contact_phase_starts(contact).tolist() == [0, 0, -1, -1, 4, 4, 4, -1, 8]


def test_a_sole_resting_on_a_stair_or_a_slope_is_valid():
    cols = standing_columns()
    n = len(cols["t"])
    cols.update(lfoot_z=np.full(n, 0.16), lfoot_pitch=np.full(n, 0.9 * MAX_SLOPE), rfoot_z=np.full(n, -1.0),
                rfoot_roll=np.full(n, -0.2))
    GaitPattern.from_columns(cols)


def test_a_sole_moving_vertically_in_contact_is_refused_with_its_touchdown_row():
    cols = standing_columns()
    cols["rfoot_z"] = cols["rfoot_z"] + 0.3
    cols["rfoot_z"][12:] += 0.0025  # 2.5 mm down from where it touched down at row 1
    with pytest.raises(PatternError) as info:
        GaitPattern.from_columns(cols)
    assert_names(info.value, "<pattern>", 13, "rfoot_z", "2.5 mm off the ground (above where it touched down at row 1")


@pytest.mark.parametrize("angle", ["roll", "pitch"])
def test_a_sole_in_contact_on_a_steeper_slope_is_refused(angle):
    cols = standing_columns()
    cols[f"lfoot_{angle}"][:] = -1.01 * MAX_SLOPE
    with pytest.raises(PatternError) as info:
        GaitPattern.from_columns(cols)
    assert_names(info.value, "<pattern>", 1, f"lfoot_{angle}", "sloping 30.3 degrees")
    cols["lfoot_contact"][:] = 0.0
    GaitPattern.from_columns(cols)  # in the air, a tilt up to 90° is fine
