"""GaitPattern: contract checks on in-memory columns and the structured views."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from conftest import N_SAMPLES, RATE_HZ, assert_names, standing_columns

from gaitfix.errors import InputError, PatternError
from gaitfix.pattern.columns import OPTIONAL_COLUMNS, POINT_COLUMNS, REQUIRED_COLUMNS, TILT_COLUMNS, YAW_COLUMNS
from gaitfix.pattern.contract import MAX_TIME_STEP, MIN_TIME_STEP
from gaitfix.pattern.gait_pattern import GaitPattern

SCHEMA = Path(__file__).parents[2] / "schemas" / "gait_sample.schema.json"


def test_bad_columns_name_row_and_column(bad_case):
    cols, row, column, words = bad_case
    with pytest.raises(PatternError) as info:
        GaitPattern.from_columns(cols, source="walk.csv")
    assert isinstance(info.value, InputError) and info.value.exit_code == 2
    assert_names(info.value, "walk.csv", row, column, words)


def test_error_message_shows_plain_numbers():
    cols = standing_columns()
    cols["body_x"][12] = 1500.0
    with pytest.raises(PatternError, match=r"position 1500\.0 m") as info:
        GaitPattern.from_columns(cols)
    assert "np.float64" not in str(info.value)
    assert info.value.t == pytest.approx(12 / RATE_HZ)


def _moved(cols: dict, offset: float) -> dict:
    """``cols`` with ``offset`` [m] added to every point's x and y."""
    return {name: v + offset if name in POINT_COLUMNS and name.endswith(("_x", "_y")) else v
            for name, v in cols.items()}


@pytest.mark.parametrize("offset", [10.5, 4e3, -1e4, 1e7])
def test_no_bound_on_absolute_positions(offset):
    """A pattern anywhere in its world frame (10 000 km away) is valid: only spans are checked."""
    pattern = GaitPattern.from_columns(_moved(standing_columns(), offset))
    assert pattern.columns["body_x"][0] == offset


@pytest.mark.parametrize("offset", [0.0, 2e4])
def test_a_file_in_millimetres_is_rejected_wherever_it_lies(offset):
    """Every position x 1000: the soles 160 "m" apart at the first row, named, exit 2."""
    cols = {name: v * 1000.0 if name in POINT_COLUMNS else v for name, v in standing_columns().items()}
    with pytest.raises(PatternError) as info:
        GaitPattern.from_columns(_moved(cols, offset), "walk_mm.csv")
    assert info.value.exit_code == 2
    assert_names(info.value, "walk_mm.csv", 1, "rfoot_y", "160 m from the left sole along y, beyond 10 m; "
                 "positions are in metres (is this file in millimetres?)")


def test_a_body_800_millimetres_above_the_soles_is_rejected():
    cols = standing_columns()
    cols["body_z"] = cols["body_z"] * 1000.0
    with pytest.raises(PatternError) as info:
        GaitPattern.from_columns(_moved(cols, 1e4))
    assert_names(info.value, "<pattern>", 1, "body_z", "800 m from the soles' middle along z")


@pytest.mark.parametrize("name", TILT_COLUMNS)
def test_tilts_in_degrees_are_rejected(name):
    """A roll or pitch of 2 degrees written as 2.0 reads 115 degrees; 90 degrees itself is valid (for a sole:
    out of contact, a sole in contact lies on a slope of at most contract.MAX_SLOPE)."""
    cols = standing_columns()
    cols[name][:] = 0.5 * np.pi
    if not name.startswith("body"):
        cols[name[:5] + "_contact"][:] = 0.0
    GaitPattern.from_columns(cols)
    cols[name][3:] = 2.0
    with pytest.raises(PatternError) as info:
        GaitPattern.from_columns(cols)
    assert_names(info.value, "<pattern>", 4, name, "tilt 2.0 rad is beyond 90 degrees")


def test_dropped_sample_is_blamed_on_its_own_row():
    cols = standing_columns(n=2001)
    cols["t"][1000:] += 1 / RATE_HZ
    with pytest.raises(PatternError) as info:
        GaitPattern.from_columns(cols, "walk.csv")
    assert info.value.row == 1001 and info.value.column == "t"


def test_too_few_samples():
    with pytest.raises(PatternError, match="at least 2 samples"):
        GaitPattern.from_columns(standing_columns(n=1))


def test_unequal_lengths_name_the_column():
    cols = standing_columns()
    cols["x_extra"] = np.zeros(N_SAMPLES - 1)
    with pytest.raises(PatternError) as info:
        GaitPattern.from_columns(cols)
    assert info.value.column == "x_extra"


def test_time_jitter_within_tolerance_is_uniform():
    cols = standing_columns()
    cols["t"] = cols["t"] * (1 + 1e-12 * np.cos(np.arange(N_SAMPLES)))
    GaitPattern.from_columns(cols)


def test_views(pattern):
    assert len(pattern) == N_SAMPLES
    assert pattern.dt == pytest.approx(1 / RATE_HZ)
    assert pattern.duration == pytest.approx((N_SAMPLES - 1) / RATE_HZ)
    assert pattern.zmp.shape == (N_SAMPLES, 3) and not pattern.zmp.any()
    assert pattern.body_position[0].tolist() == [0.0, 0.0, 0.8]
    left, right = pattern.foot("left"), pattern.foot("right")
    assert left.position[0, 1] == 0.08 and right.position[0, 1] == -0.08
    assert left.contact.all() and right.contact.all() and not pattern.in_flight.any()
    assert pattern.joint_columns == {}


def test_columns_are_read_only_and_ordered(columns):
    cols = {"x_first": np.ones(N_SAMPLES), **columns, "q_elbow": np.zeros(N_SAMPLES)}
    pattern = GaitPattern.from_columns(cols)
    assert list(pattern.columns)[0] == "x_first" and list(pattern.columns)[-1] == "q_elbow"
    assert list(pattern.joint_columns) == ["elbow"]
    with pytest.raises(ValueError):
        pattern.columns["t"][0] = 1.0
    with pytest.raises(TypeError):
        pattern.columns["t"] = np.zeros(N_SAMPLES)
    columns["t"][0] = -5.0  # the pattern holds its own copy
    assert GaitPattern.from_columns(standing_columns()).t[0] == 0.0


def test_with_columns_validates(pattern):
    updated = pattern.with_columns(zmp_z=np.zeros(N_SAMPLES), x_note=np.ones(N_SAMPLES))
    assert list(updated.columns)[-2:] == ["zmp_z", "x_note"]
    with pytest.raises(PatternError, match="lfoot_z"):
        pattern.with_columns(lfoot_z=np.linspace(0.0, 0.01, N_SAMPLES))  # rising while in contact


def test_schema_lists_the_contract_columns():
    schema = json.loads(SCHEMA.read_text())
    assert schema["required"] == list(REQUIRED_COLUMNS)
    assert set(schema["properties"]) == set(REQUIRED_COLUMNS) | set(OPTIONAL_COLUMNS)
    assert all("description" in p for p in schema["properties"].values())


def test_rows_and_take_keep_the_file_rows(pattern):
    rows = pattern.rows(10, 20)
    assert len(rows) == 10 and rows.row(0) == 11 and rows.row(9) == 20
    picked = rows.take(np.array([1, 4]))
    assert [picked.row(0), picked.row(1)] == [12, 15]
    assert np.array_equal(picked.t, pattern.t[[11, 14]])
    assert pattern.row(3) == 4  # a pattern as read: rows 1 … N


def test_distinct_finds_the_samples_repeating_the_one_before(pattern):
    """``first`` holds a row per run of equal samples (t aside); ``inverse`` maps every sample to its run."""
    body_x = np.concatenate([np.zeros(10), np.linspace(0.0, 0.01, 30), np.full(10, 0.01)])
    moving = pattern.with_columns(body_x=body_x)
    first, inverse = moving.distinct()
    assert list(first) == [0] + list(range(11, 40))  # 10 equal at the start, 10 at the end (row 39 starts them)
    for name in moving.columns:
        if name != "t":
            assert np.array_equal(moving.columns[name][first][inverse], moving.columns[name])
    extra = np.zeros((len(moving), 2))
    extra[45] = 1.0  # another array can tell samples apart
    first, _ = moving.distinct(extra)
    assert 45 in first and 46 in first
    one = moving.take(np.array([0]))  # one sample (a standing pattern's distinct rows, taken again)
    first, inverse = one.distinct(extra[:1])
    assert list(first) == [0] and list(inverse) == [0]


@pytest.mark.parametrize("n", [1, 2, 3, 4, 7, 10, 1001])
def test_time_step_median_is_numpys(n):
    from gaitfix.pattern.contract import _median

    values = np.random.default_rng(n).random(n)
    assert _median(values) == float(np.median(values))


def test_then_joins_the_samples_and_their_rows(pattern):
    """A pattern cut in two and joined again is the pattern, its file rows kept (a window's from row 21)."""
    joined = pattern.rows(0, 20).then(pattern.rows(20))
    assert list(joined.columns) == list(pattern.columns)
    for name, values in pattern.columns.items():
        assert np.array_equal(joined.columns[name], values)
    assert list(joined.row_numbers()) == list(range(1, len(pattern) + 1))
    window = pattern.rows(20)
    assert list(window.rows(0, 5).then(window.rows(25)).row_numbers()) == [21, 22, 23, 24, 25, *range(46, 51)]


# -- time steps, degrees and magnitudes beyond any gait (issue 15) ---------------------------------
def _timed(dt: float, n: int = N_SAMPLES, t0: float = 0.0) -> dict:
    cols = standing_columns(n)
    cols["t"] = t0 + dt * np.arange(n)
    return cols


@pytest.mark.parametrize("dt, unit", [(5e-12, "another unit than seconds"), (5e-303, "another unit than seconds"),
                                      (5e-5, "another unit than seconds"), (5.0, "milliseconds"),
                                      (0.2, "milliseconds")])
def test_a_time_step_outside_the_range_is_rejected_with_the_reason(dt, unit):
    """dt = 5e-12 s (main: 'Unable to allocate 4.37 TiB' in report) or 5e-303 s (main: report exit 0 with NaN
    in its JSON): one PatternError naming the first row whose step is out of range."""
    with pytest.raises(PatternError) as info:
        GaitPattern.from_columns(_timed(dt), source="walk.csv")
    assert_names(info.value, "walk.csv", 2, "t", f"time step {float(dt * 1)!r} s is outside [0.0001, 0.1] s")
    assert str(info.value).endswith(f"t is in seconds (is it in {unit}?)")


@pytest.mark.parametrize("dt", [MIN_TIME_STEP, MAX_TIME_STEP, 0.005, 1 / 3000])
@pytest.mark.parametrize("t0", [0.0, -3.2, 1234.5])
def test_time_steps_within_the_range_are_taken(dt, t0):
    GaitPattern.from_columns(_timed(dt, t0=t0))


def test_a_time_step_out_of_range_in_a_uniform_time_is_blamed_on_its_row():
    """One doubled step in a 10 Hz pattern: non-uniform, named at its row (not the range)."""
    cols = _timed(MAX_TIME_STEP)
    cols["t"][20:] += MAX_TIME_STEP
    with pytest.raises(PatternError, match="non-uniform time step") as info:
        GaitPattern.from_columns(cols)
    assert info.value.row == 21


def _turning(deg_per_step: float, steps: int, in_degrees: bool, step_time: float = 0.5) -> dict:
    """A pattern whose body and soles turn ``deg_per_step`` degrees a step, smoothly, for ``steps`` steps,
    its yaws written in degrees or radians."""
    n = int(round(steps * step_time * RATE_HZ))
    cols = standing_columns(n)
    heading = np.radians(deg_per_step) * np.arange(n) / (step_time * RATE_HZ)
    for prefix in ("body", "lfoot", "rfoot"):
        cols[f"{prefix}_yaw"] = np.degrees(heading) if in_degrees else heading
    return cols


@pytest.mark.parametrize("name", YAW_COLUMNS)
@pytest.mark.parametrize("deg_per_step", [10.0, -30.0])
def test_yaws_in_degrees_are_rejected(name, deg_per_step):
    """A walk turning 10° a step in degrees (main: accepted, then a misleading exit 3): its yaw turns
    faster than any body or sole between two samples."""
    cols = _turning(deg_per_step, 8, in_degrees=False)
    cols[name] = np.degrees(cols[name])
    with pytest.raises(PatternError, match=r"rad/s \(three turns a second\); angles are in radians \(is this "
                                           r"file in degrees\?\)$") as info:
        GaitPattern.from_columns(cols, source="walk.csv")
    assert info.value.column == name and info.value.row == 2


@pytest.mark.slow
@pytest.mark.parametrize("deg_per_step", [10.0, 2.0, -5.0])
def test_yaws_in_degrees_from_a_generated_turning_walk_are_rejected(tmp_path, deg_per_step):
    """``generate walk --turn 10`` with its yaws written in degrees: rejected at once, not exit 3."""
    from gaitfix.generate.walk import generate_walk
    from gaitfix.io import read_pattern, write_pattern
    from gaitfix.model import load_robot

    robot = load_robot(Path(__file__).parents[2] / "samples" / "robots" / "biped130" / "biped130.toml")
    walk = generate_walk(robot, speed_kmh=2.0, steps=8, turn=np.radians(deg_per_step))
    columns = {name: np.degrees(v) if name in YAW_COLUMNS else v for name, v in walk.columns.items()}
    path = tmp_path / "degrees.csv"
    write_pattern(GaitPattern(columns, "degrees"), path)
    with pytest.raises(PatternError, match=r"yaw .* rad/s .*is this file in degrees") as info:
        read_pattern(path)
    assert info.value.column in YAW_COLUMNS


@pytest.mark.parametrize("deg_per_step, steps", [(10.0, 400), (-45.0, 100), (90.0, 40)])
def test_headings_accumulating_past_two_pi_are_taken(deg_per_step, steps):
    """A long turning walk in radians: its heading may grow to any number of turns."""
    cols = _turning(deg_per_step, steps, in_degrees=False)
    assert np.abs(cols["body_yaw"]).max() > 4 * np.pi
    GaitPattern.from_columns(cols)


def test_headings_wrapped_into_minus_pi_pi_are_taken():
    """A planner that wraps its heading: a 2π step between samples is no turn."""
    cols = _turning(30.0, 60, in_degrees=False)
    for name in YAW_COLUMNS:
        cols[name] = np.remainder(cols[name] + np.pi, 2 * np.pi) - np.pi
    assert np.abs(np.diff(cols["body_yaw"])).max() > 6
    GaitPattern.from_columns(cols)


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(Path(__file__).parents[1].joinpath("data", "placo").glob("*.csv")),
                         ids=lambda p: p.stem)
def test_placo_patterns_are_taken(name):
    """PlaCo's walks (straight and turning, three robots): none taken for degrees."""
    from gaitfix.io.csvfile import read_csv_columns

    columns = read_csv_columns(name)
    if "com_x" in columns:  # the CoM in place of the root: its checks are those of a pattern with the body
        columns = {n.replace("com_", "body_"): v for n, v in columns.items()}
    GaitPattern.from_columns(columns)


@pytest.mark.parametrize("value", [1e308, -1e308, 1e9, 100.0, 4 * np.pi + 1e-9])
def test_joint_angles_beyond_two_turns_are_rejected(value):
    """A q_ column of 1e308 (main: exit 4 or 3 downstream) or in degrees."""
    cols = standing_columns()
    cols["q_l_elbow"] = np.full(N_SAMPLES, -0.3)
    cols["q_l_elbow"][7] = value
    with pytest.raises(PatternError) as info:
        GaitPattern.from_columns(cols, source="walk.csv")
    assert_names(info.value, "walk.csv", 8, "q_l_elbow", f"joint angle {value!r} rad is beyond 4π rad (two turns)")


@pytest.mark.parametrize("name", ["lfoot_x", "rfoot_y", "body_x", "zmp_x"])
@pytest.mark.parametrize("value", [1e308, -1e300, 2e8])
def test_positions_beyond_any_world_are_rejected(name, value):
    """The whole pattern moved to 1e308 m (main: every relative check passes, then inf downstream)."""
    cols = _moved(standing_columns(), value) if name == "lfoot_x" else standing_columns()
    cols[name] = cols[name] + (0.0 if name == "lfoot_x" else value)
    with pytest.raises(PatternError, match=r"m from the world origin \(2\.5 times around the Earth\)") as info:
        GaitPattern.from_columns(cols)
    assert info.value.column in POINT_COLUMNS


def test_soles_and_body_facing_apart_are_taken_for_degrees():
    """Soles (or the body and the soles) more than 90° apart, however slowly they turn."""
    cols = standing_columns()
    cols["rfoot_yaw"] = cols["rfoot_yaw"] + 2.0
    with pytest.raises(PatternError, match=r"rad from the left sole's heading, beyond 90 degrees; angles are in "
                                           r"radians \(is this file in degrees\?\)$"):
        GaitPattern.from_columns(cols)
    cols = standing_columns()
    cols["body_yaw"] = cols["body_yaw"] - 2.0
    with pytest.raises(PatternError, match=r"rad from the soles' mean heading, beyond 90 degrees"):
        GaitPattern.from_columns(cols)
    for name in YAW_COLUMNS:  # all three facing the same way, 2π apart: one heading
        cols[name] = np.full(N_SAMPLES, {"body_yaw": 0.5, "lfoot_yaw": 0.5 + 2 * np.pi, "rfoot_yaw": 0.5 - 4 * np.pi}[name])
    GaitPattern.from_columns(cols)


@pytest.mark.parametrize("value", [1e308, -1e7])
def test_yaws_beyond_any_heading_are_rejected(value):
    cols = standing_columns()
    for name in YAW_COLUMNS:
        cols[name] = cols[name] + value
    with pytest.raises(PatternError, match=r"rad is beyond 1e\+06 rad \(159155 turns\): no heading") as info:
        GaitPattern.from_columns(cols)
    assert info.value.column == "lfoot_yaw"
