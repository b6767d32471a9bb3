"""The replay's terrain (gaitfix.replay.terrain): boxes on the pattern's contact surfaces, the flat floor as before."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from robots import PATTERNS, WALK_4KMH, standing_pattern_of

from gaitfix.generate import generate_walk
from gaitfix.io import read_pattern
from gaitfix.replay import replay, replay_settings
from gaitfix.replay.scene import GROUND, build_scene
from gaitfix.replay.terrain import contact_surfaces, footprint, terrain_of

STAIRS = ("biped130_stairs_up", "biped130_stairs_down")


def lifted(pattern, height: float):
    """``pattern`` with every height raised by ``height`` [m]."""
    columns = {name: pattern.columns[name] + height for name in ("body_z", "lfoot_z", "rfoot_z")}
    return pattern.with_columns(**columns, zmp_z=pattern.zmp[:, 2] + height)


def geoms(model) -> dict:
    """The compiled model's geoms, every array that says where and how they touch."""
    names = ("geom_type", "geom_pos", "geom_quat", "geom_size", "geom_friction", "geom_solref", "geom_solimp",
             "geom_contype", "geom_conaffinity", "geom_bodyid")
    return {name: np.array(getattr(model, name)) for name in names}


@pytest.fixture(scope="module", params=STAIRS)
def stairs(request):
    return read_pattern(PATTERNS / f"{request.param}.csv")


def test_boxes_are_the_contact_surfaces(stairs, biped130):
    """Every footprint lies in the top face of its surface's box (or on the floor) to 1e-9 m, inside its
    rectangle; no box reaches over a footprint of a lower surface."""
    terrain = terrain_of(stairs, biped130)
    surfaces = contact_surfaces(stairs, biped130)
    assert not terrain.flat and len(terrain.boxes) == len(surfaces) - 1 == 5
    floor_z = terrain.floor_origin[2]
    assert floor_z == min(s.origin[2] for s in surfaces)
    boxes = iter(terrain.boxes)
    for surface in surfaces:
        if surface.origin[2] == floor_z:
            assert np.max(np.abs(surface.footprints[..., 2] - floor_z)) <= 1e-9
            continue
        box = next(boxes)
        top = box.centre + box.rotation[:, 2] * box.half[2]
        local = (surface.footprints.reshape(-1, 3) - top) @ box.rotation
        assert np.max(np.abs(local[:, 2])) <= 1e-9  # on the top face's plane
        assert np.all(np.abs(local[:, :2]) <= box.half[:2] + 1e-12)  # inside it
        assert box.centre[2] - box.half[2] == pytest.approx(floor_z, abs=1e-12)  # down to the floor
        for other in surfaces:
            if other.origin[2] < surface.origin[2]:
                p = (other.footprints.reshape(-1, 3) - top) @ box.rotation
                assert np.all(np.any(np.abs(p[:, :2]) >= box.half[:2], axis=1))


def test_a_flat_pattern_keeps_today_s_floor(biped130):
    walk = read_pattern(WALK_4KMH)
    settings = replay_settings(biped130)
    assert terrain_of(walk, biped130).flat
    today, with_pattern = build_scene(biped130, settings), build_scene(biped130, settings, pattern=walk)
    assert today.model.ngeom == with_pattern.model.ngeom
    for name, values in geoms(today.model).items():
        assert np.array_equal(values, geoms(with_pattern.model)[name]), name


def test_one_surface_is_one_plane(biped130):
    """A walk lifted by 1 m stands on the plane z = 1 m; a walk on a slope on the slope's plane."""
    settings = replay_settings(biped130)
    scene = build_scene(biped130, settings, pattern=lifted(standing_pattern_of(biped130, 1.0), 1.0))
    ground = scene.ground
    assert scene.model.geom_pos[ground][2] == pytest.approx(1.0, abs=1e-12)
    assert scene.model.geom_quat[ground].tolist() == pytest.approx([1.0, 0.0, 0.0, 0.0], abs=1e-12)
    slope = generate_walk(biped130, 1.5, 6, step_time=0.6, slope=math.radians(10.0))
    scene = build_scene(biped130, settings, pattern=slope)
    assert scene.model.ngeom == build_scene(biped130, settings).model.ngeom  # no boxes
    mjdata = mujoco.MjData(scene.model)
    mujoco.mj_kinematics(scene.model, mjdata)
    normal = mjdata.geom_xmat[ground].reshape(3, 3)[:, 2]
    assert normal.tolist() == pytest.approx([-math.sin(math.radians(10.0)), 0.0, math.cos(math.radians(10.0))],
                                            abs=1e-12)
    corners = footprint(slope, biped130, "left", 0)
    assert np.max(np.abs((corners - mjdata.geom_xpos[ground]) @ normal)) <= 1e-9
    assert scene.model.geom(ground).name == GROUND


@pytest.mark.slow
def test_standing_on_a_raised_floor_measures_as_on_the_floor(biped130):
    """The CoP on a floor 1 m up (about the desired ZMP's height) is the one on the floor (MuJoCo's floats apart)."""
    standing = standing_pattern_of(biped130, 1.0)
    low, high = replay(standing, biped130).replay, replay(lifted(standing, 1.0), biped130).replay
    assert not low.fell and not high.fell
    assert np.nanmax(np.abs(low.zmp - high.zmp)) < 1e-5
    assert high.initial_height == pytest.approx(low.initial_height + 1.0, abs=1e-5)


DOWN_WITH_MOTORS = pytest.mark.xfail(strict=True, reason=(
    "issue 17 open: with the URDF's effort limits (the replay's default since issue 18) the stairs-down sample falls "
    "open loop, raw at 5.78 s and compensated at 5.17 s: each touchdown on the lower tread (contact force up to "
    "6.6 x the weight) saturates the leg motors; with --stabilizer or --no-effort-limits the compensated one stands"))


@pytest.fixture(scope="module")
def compensated_stairs(biped130):
    from gaitfix.compensation.pipeline import compensate, output_pattern

    return {name: output_pattern(compensate(read_pattern(PATTERNS / f"{name}.csv"), biped130), biped130)
            for name in STAIRS}


def judge(result) -> None:
    assert not result.replay.fell, result.replay
    assert result.summary["slip"]["max_mm"] < 5.0
    assert result.summary["placement"]["max_mm"] < 5.0


@pytest.mark.slow
@pytest.mark.parametrize("name", [STAIRS[0], pytest.param(STAIRS[1], marks=DOWN_WITH_MOTORS)])
@pytest.mark.parametrize("which", ["raw", "compensated"])
def test_stairs_replay_without_falling_on_the_urdf_motors(biped130, compensated_stairs, name, which):
    """The stair samples replayed open loop with the default settings (effort limits on)."""
    pattern = read_pattern(PATTERNS / f"{name}.csv") if which == "raw" else compensated_stairs[name]
    judge(replay(pattern, biped130))


@pytest.mark.slow
@pytest.mark.parametrize("settings", ["stabilizer", "ideal motors"])
def test_compensated_stairs_down_stands_with_the_stabilizer_or_ideal_motors(biped130, compensated_stairs, settings):
    from dataclasses import replace as replaced

    change = {"stabilizer": {"stabilizer": True}, "ideal motors": {"effort_limits": False}}[settings]
    result = replay(compensated_stairs[STAIRS[1]], biped130, replaced(replay_settings(biped130), **change))
    assert not result.replay.fell
