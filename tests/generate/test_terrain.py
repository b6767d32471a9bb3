"""Stairs and slopes under the generated walk (gaitfix.generate.terrain, gaitfix.generate.climb) on biped130."""

import math

import numpy as np
import pytest

from gaitfix.errors import InputError
from gaitfix.generate import generate_walk
from gaitfix.generate.climb import point_mass_zmp, second_difference, zmp_lever
from gaitfix.generate.preview import GRAVITY
from gaitfix.generate.terrain import Slope, Stairs, nose_clearance, stairs_for
from gaitfix.generate.walk import REACH_LIMIT, body_to_com_at_rest, leg_extension, sampled_cart_zmp
from gaitfix.pattern.columns import FOOT_PREFIX

SPEED, STEPS, STEP_TIME = 1.5, 6, 0.6  # the samples' walk: 0.25 m steps
STAIRS = {"up": (0.08, None), "down": (-0.08, None), "tread": (0.06, 0.3)}


@pytest.fixture(scope="module", params=sorted(STAIRS))
def stairs(request, biped130):
    rise, tread = STAIRS[request.param]
    return rise, tread, generate_walk(biped130, SPEED, STEPS, step_time=STEP_TIME, stairs=(rise, tread))


def phases(contact: np.ndarray) -> list[np.ndarray]:
    """The rows of each contact phase (runs of 1)."""
    edges = np.diff(np.concatenate([[0], contact.astype(int), [0]]))
    return [np.arange(a, b) for a, b in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1))]


def test_stairs_height_and_edges():
    stairs = Stairs(rise=0.1, tread=0.3, first_edge=0.2, count=3)
    x = np.array([-1.0, 0.199, 0.2, 0.499, 0.5, 0.8, 5.0])
    assert stairs.height(x).tolist() == pytest.approx([0.0, 0.0, 0.1, 0.1, 0.2, 0.3, 0.3])
    assert stairs.edges().tolist() == pytest.approx([0.2, 0.5, 0.8])
    assert stairs.highest(np.array([0.1]), np.array([0.55])).tolist() == pytest.approx([0.2])
    down = Stairs(rise=-0.1, tread=0.3, first_edge=0.2, count=3)
    assert down.highest(np.array([0.1]), np.array([0.55])).tolist() == pytest.approx([0.0])
    rect = (-0.08, 0.14, -0.06, 0.06)
    assert stairs_for(0.1, 0.3, 4, 0.0, rect) == Stairs(0.1, 0.3, 0.03 + 0.15, 3)
    slope = Slope(angle=math.radians(10.0), origin=1.0)
    assert slope.height(np.array([2.0]))[0] == pytest.approx(math.tan(math.radians(10.0)))
    assert slope.pitch == -slope.angle


def test_nose_clearance_finds_the_sole_cutting_a_stair():
    stairs = Stairs(rise=0.1, tread=0.3, first_edge=0.2, count=3)
    rect = (-0.05, 0.05, -0.05, 0.05)
    x, z = np.array([0.0, 0.17, 0.3]), np.array([0.0, 0.05, 0.12])
    gap, k = nose_clearance(stairs, x, z, rect, np.array([False, True, True]))
    assert (gap, k) == (pytest.approx(-0.05), 1)


def test_soles_flat_and_at_rest_on_the_treads_rise_and_tread_as_asked(stairs, biped130):
    rise, tread, pattern = stairs
    length = SPEED / 3.6 * STEP_TIME if tread is None else tread
    heights = set()
    for side, prefix in FOOT_PREFIX.items():
        foot = pattern.foot(side)
        assert np.all(foot.rpy[:, :2] == 0.0)  # level soles, in the air too
        for rows in phases(foot.contact):
            pose = np.column_stack([foot.position[rows], foot.rpy[rows]])
            assert np.all(pose == pose[0])  # at rest while in contact
            stair = pose[0, 2] / rise
            assert stair == pytest.approx(round(stair), abs=1e-12)
            assert pose[0, 0] == pytest.approx(round(stair) * length, abs=1e-12)  # one tread a step
            heights.add(round(stair))
    assert heights == set(range(STEPS))  # the floor and STEPS - 1 stairs
    final = pattern.foot("left").position[-1]
    assert final[2] == pytest.approx((STEPS - 1) * rise, abs=1e-12)
    assert pattern.body_position[-1, 2] - pattern.body_position[0, 2] == pytest.approx((STEPS - 1) * rise, abs=1e-12)
    assert "stairs" in pattern.source and f"{length:g} m" in pattern.source


def test_soles_lie_inside_their_treads_and_swings_clear_the_noses(stairs, biped130):
    rise, tread, pattern = stairs
    length = SPEED / 3.6 * STEP_TIME if tread is None else tread
    rect = biped130.legs["left"].sole_rect
    ground = stairs_for(rise, length, STEPS, 0.0, rect)
    for side, prefix in FOOT_PREFIX.items():
        foot = pattern.foot(side)
        x, z = foot.position[:, 0], foot.position[:, 2]
        on = foot.contact
        assert np.all(ground.stair(x[on] + rect[0]) == ground.stair(x[on] + rect[1]))  # heel and toe on one tread
        assert np.allclose(ground.height(x[on]), z[on], atol=1e-12)
        gap, _ = nose_clearance(ground, x, z, rect, ~on)
        assert gap >= 0.0
        over = ~on & (ground.stair(x + rect[0]) != ground.stair(x + rect[1]))  # the sole spans an edge
        assert np.min(z[over] - ground.highest(x[over] + rect[0], x[over] + rect[1])) > 0.005


def test_climb_is_known_to_the_model(stairs, biped130):
    """The desired ZMP is the point mass's own on the plane z = zmp_z (the CoM's height following the climb),
    and it follows the reference: on the stance sole's origin in single support, within a few mm."""
    _, _, pattern = stairs
    dt, offset = pattern.dt, body_to_com_at_rest(biped130)
    com = pattern.body_position - offset  # upright, heading +x: the body carries the CoM at a fixed offset
    lever = zmp_lever(com[:, 2], pattern.zmp[:, 2], dt)
    for axis in (0, 1):
        assert np.allclose(pattern.zmp[:, axis], point_mass_zmp(com[:, axis], lever, dt), atol=1e-12)
    single = pattern.foot("left").contact ^ pattern.foot("right").contact
    left = pattern.foot("left").contact[:, None]
    stance = np.where(left, pattern.foot("left").position, pattern.foot("right").position)
    assert np.array_equal(pattern.zmp[single, 2], stance[single, 2])
    assert np.max(np.abs(pattern.zmp[single, :2] - stance[single, :2])) < 0.003
    fz = pattern.columns["fz"] / biped130.mass  # g + z̈ of the climb
    assert np.allclose(fz - GRAVITY, second_difference(com[:, 2], dt), atol=1e-9) and np.ptp(fz) > 1.0
    assert leg_extension(biped130, pattern.columns) <= REACH_LIMIT


def test_point_mass_zmp_is_the_cart_table_zmp_at_constant_height():
    x = np.sin(np.linspace(0.0, 3.0, 200))
    lever = np.full(200, 0.7 / GRAVITY)
    assert np.allclose(point_mass_zmp(x, lever, 0.005), sampled_cart_zmp(x, 0.005, 0.7), atol=1e-12)


def test_slope_soles_tilted_with_it(biped130):
    angle = math.radians(10.0)
    pattern = generate_walk(biped130, SPEED, STEPS, step_time=STEP_TIME, slope=angle)
    for side in FOOT_PREFIX:
        foot = pattern.foot(side)
        assert np.all(foot.rpy[:, 1] == -angle) and np.all(foot.rpy[:, 0] == 0.0)
        on = foot.contact
        assert np.allclose(foot.position[on, 2], foot.position[on, 0] * math.tan(angle), atol=1e-12)
        for rows in phases(on):
            assert np.all(foot.position[rows] == foot.position[rows[0]])
    assert pattern.body_position[-1, 2] == pytest.approx(0.62 + pattern.foot("left").position[-1, 2], abs=1e-12)


@pytest.mark.parametrize("kwargs, words", [
    ({"stairs": (0.08, 0.1)}, "tread 0.1 m is shorter than biped130's foot"),
    ({"stairs": (0.0, None)}, "rise must be a finite non-zero"),
    ({"stairs": (float("nan"), None)}, "rise must be a finite non-zero"),
    ({"stairs": (0.7, None)}, "beyond what biped130's legs reach"),
    ({"stairs": (-0.15, 0.3)}, "the rise is beyond what the legs reach"),
    ({"stairs": (0.08, None), "slope": 0.1}, "cannot be combined"),
    ({"stairs": (0.08, None), "turn": 0.1}, "walked straight"),
    ({"slope": math.radians(25.0)}, "steeper than 20°"),
])
def test_bad_ground_is_refused(biped130, kwargs, words):
    with pytest.raises(InputError, match=words):
        generate_walk(biped130, SPEED, STEPS, step_time=STEP_TIME, **kwargs)


def test_flat_walk_is_unchanged_by_the_ground_options(biped130):
    flat = generate_walk(biped130, 2.0, 6)
    same = generate_walk(biped130, 2.0, 6, stairs=None, slope=0.0)
    assert list(flat.columns) == list(same.columns) and "zmp_z" not in flat.columns
    for name in flat.columns:
        assert np.array_equal(flat.columns[name], same.columns[name]), name


@pytest.mark.slow
@pytest.mark.parametrize("name, rise", [("biped130_stairs_up", 0.08), ("biped130_stairs_down", -0.08)])
def test_stairs_samples_are_the_generator_s(biped130, name, rise, tmp_path):
    """The shipped samples are `gaitfix generate walk --stairs` of the Makefile, to rounding; the command
    records the rise in the metadata."""
    import json

    from click.testing import CliRunner
    from robots import BIPED130, PATTERNS
    from tolerances import assert_patterns_close

    from gaitfix.cli import cli
    from gaitfix.io import read_pattern
    from gaitfix.io.mcap_reader import read_metadata

    sample = read_pattern(PATTERNS / f"{name}.csv")
    assert_patterns_close(generate_walk(biped130, SPEED, STEPS, step_time=STEP_TIME, stairs=(rise, None)), sample)
    out = tmp_path / f"{name}.mcap"
    args = ["generate", "walk", "--robot", str(BIPED130), "--speed", str(SPEED), "--steps", str(STEPS),
            "--step-time", str(STEP_TIME), "--stairs", f"{rise:g}", "-o", str(out)]
    result = CliRunner().invoke(cli, args, catch_exceptions=False)
    assert result.exit_code == 0, result.output
    assert_patterns_close(read_pattern(out), sample)
    assert json.loads(read_metadata(out)["options"])["stairs_rise"] == rise


@pytest.mark.slow
@pytest.mark.parametrize("option, words", [
    ("--stairs=0.08:0.1", "tread 0.1 m is shorter"), ("--stairs=a", "'a' is not a number"),
    ("--stairs=0.1:0.3:1", "is not RISE[:TREAD]"), ("--slope=30", "steeper than 20°"),
    ("--stairs=nan", "not a finite number"),
])
def test_cli_bad_ground_exits_2_with_one_line(tmp_path, option, words):
    from click.testing import CliRunner
    from robots import BIPED130

    from gaitfix.cli import cli

    args = ["generate", "walk", "--robot", str(BIPED130), "--speed", "1.5", "--steps", "6", option,
            "-o", str(tmp_path / "out.csv")]
    result = CliRunner().invoke(cli, args)
    assert result.exit_code == 2
    assert words in result.output and len(result.output.strip().splitlines()) == 1
    assert not (tmp_path / "out.csv").exists()
