"""CoM input (gaitfix/kinematics/com_input.py): com_x, com_y, com_z in place of the root position."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner
from conftest import rows_of
from robots import BIPED130
from tolerances import REPLAY_UNITS, REPORT_UNITS, assert_summaries_close

from gaitfix.cli import cli
from gaitfix.errors import PatternError
from gaitfix.io import read_pattern, write_pattern
from gaitfix.kinematics.com_input import body_to_com_at_rest, load_pattern
from gaitfix.kinematics.standard_posture import standard_posture
from gaitfix.pattern.columns import FOOT_PREFIX

ROBOT = ["--robot", str(BIPED130)]
FAST = ["--knee", "off", "--fb", "off"]


def as_com(columns: dict, offset: np.ndarray) -> dict:
    """Body columns to CoM columns by the generators' rule ``body = cart + Rz(yaw) d`` (walk.py), same places."""
    yaw = columns["body_yaw"]
    cos, sin = np.cos(yaw), np.sin(yaw)
    shift = {"x": cos * offset[0] - sin * offset[1], "y": sin * offset[0] + cos * offset[1], "z": offset[2]}
    return {(f"com_{name[-1]}" if name in ("body_x", "body_y", "body_z") else name):
            (values - shift[name[-1]] if name in ("body_x", "body_y", "body_z") else values)
            for name, values in columns.items()}


@pytest.fixture(scope="module")
def turning_walk(biped130, tmp_path_factory):
    """A short turning walk as generated (body columns) and the same as CoM columns, both CSV and MCAP."""
    from gaitfix.generate.walk import generate_walk

    folder = tmp_path_factory.mktemp("com")
    pattern = generate_walk(biped130, speed_kmh=2.0, steps=3, turn=np.radians(15.0))
    assert np.ptp(pattern.body_rpy[:, 2]) > 0.2  # the offset really turns
    write_pattern(pattern, folder / "body.csv")
    return folder, pattern, as_com(dict(pattern.columns), body_to_com_at_rest(biped130))


def invoke(*args):
    return CliRunner().invoke(cli, [str(a) for a in args], catch_exceptions=False)


def test_com_csv_and_mcap_read_as_the_body_pattern(biped130, turning_walk, write_raw_csv, write_raw_mcap):
    folder, body, com = turning_walk
    for path in (write_raw_csv(folder / "com.csv", com), write_raw_mcap(folder / "com.mcap", rows_of(com))):
        got = load_pattern(path, biped130)
        assert list(got.columns) == list(body.columns)  # body_* where com_* were
        for name in body.columns:
            np.testing.assert_allclose(got.columns[name], body.columns[name], rtol=0, atol=1e-12, err_msg=name)


@pytest.mark.slow
@pytest.mark.parametrize("command, timings, units", [("report", (), REPORT_UNITS),
                                                     ("replay", ("wall_s", "realtime_factor"), REPLAY_UNITS)])
def test_json_of_com_file_equals_json_of_body_file(turning_walk, write_raw_csv, tmp_path, command, timings, units):
    """The body read from CoM columns is the body to rounding (above): the same summary, to one unit of its rounding."""
    folder, _, com = turning_walk
    write_raw_csv(folder / "com.csv", com)
    for name in ("body", "com"):
        result = invoke(command, folder / f"{name}.csv", *ROBOT, "--json", tmp_path / f"{name}.json")
        assert result.exit_code == 0, result.output
    a, b = (json.loads((tmp_path / f"{name}.json").read_text()) for name in ("body", "com"))
    assert a.pop("pattern") == "body.csv" and b.pop("pattern") == "com.csv"
    for key in timings:
        a.pop(key), b.pop(key)
    assert_summaries_close(b, a, units)


@pytest.mark.slow
def test_compensating_com_file_equals_compensating_body_file(turning_walk, write_raw_csv, tmp_path):
    folder, _, com = turning_walk
    write_raw_csv(folder / "com.csv", com)
    for name in ("body", "com"):
        result = invoke("compensate", folder / f"{name}.csv", *ROBOT, *FAST, "-o", tmp_path / f"{name}.csv")
        assert result.exit_code == 0, result.output
    a, b = (read_pattern(tmp_path / f"{name}.csv") for name in ("body", "com"))
    assert list(a.columns) == list(b.columns) and "com_x" not in b.columns
    for name in a.columns:
        np.testing.assert_allclose(b.columns[name], a.columns[name], rtol=0, atol=1e-9, err_msg=name)


def test_detailed_model_com_is_the_given_com_standing_turned(biped130, write_raw_csv, tmp_path):
    """Exact at the standard posture standing still, whatever the heading (the offset turns with the yaw)."""
    from gaitfix.dynamics.centroidal import evaluate

    standard, offset, yaw, n = standard_posture(biped130), body_to_com_at_rest(biped130), 0.7, 20
    turn = np.array([[np.cos(yaw), -np.sin(yaw), 0.0], [np.sin(yaw), np.cos(yaw), 0.0], [0.0, 0.0, 1.0]])
    given = np.array([0.3, -0.2, standard.body_position[2] - offset[2]])
    centre = 0.5 * (standard.feet["left"] + standard.feet["right"])
    cols = {"t": np.arange(n) * 0.005, "zmp_x": np.full(n, given[0]), "zmp_y": np.full(n, given[1]),
            "com_x": np.full(n, given[0]), "com_y": np.full(n, given[1]), "com_z": np.full(n, given[2]),
            "body_roll": np.zeros(n), "body_pitch": np.zeros(n), "body_yaw": np.full(n, yaw)}
    for side, prefix in FOOT_PREFIX.items():  # the standard feet turned about their midpoint, under the CoM
        foot = given[:2] + (turn @ (standard.feet[side] - centre))[:2]
        cols.update({f"{prefix}_x": np.full(n, foot[0]), f"{prefix}_y": np.full(n, foot[1]),
                     f"{prefix}_z": np.zeros(n), f"{prefix}_roll": np.zeros(n), f"{prefix}_pitch": np.zeros(n),
                     f"{prefix}_yaw": np.full(n, yaw), f"{prefix}_contact": np.ones(n)})
    pattern = load_pattern(write_raw_csv(tmp_path / "standing.csv", cols), biped130)
    dynamics = evaluate(biped130, pattern)
    np.testing.assert_allclose(dynamics.com, np.tile(given, (n, 1)), rtol=0, atol=1e-6)
    assert np.nanmax(np.abs(dynamics.zmp_error)) < 1e-6


@pytest.fixture
def standing_com():
    """Standing columns (conftest) with the root position replaced by a CoM."""
    from conftest import standing_columns

    cols = standing_columns()
    return {("com_" + k[-1] if k in ("body_x", "body_y", "body_z") else k): v for k, v in cols.items()}


@pytest.mark.parametrize("change, column, words", [
    (lambda c: c.__setitem__("body_z", np.full(len(c["t"]), 0.8)), "com_x", "both com_x, com_y, com_z"),
    (lambda c: c.pop("com_z"), "com_z", "com_x, com_y without com_z"),
    (lambda c: [c.pop("com_x"), c.pop("com_z")], "com_x", "com_y without com_x, com_z"),
])
def test_mixed_or_partial_com_columns_are_rejected(biped130, standing_com, write_raw_csv, tmp_path,
                                                   change, column, words):
    change(standing_com)
    path = write_raw_csv(tmp_path / "bad.csv", standing_com)
    for robot in (biped130, None):
        with pytest.raises(PatternError, match=words) as error:
            load_pattern(path, robot)
        assert error.value.column == column and str(error.value).startswith(str(path))
    result = invoke("report", path, *ROBOT)
    assert result.exit_code == 2 and words in result.stderr


def test_com_file_without_a_robot_is_rejected(standing_com, write_raw_csv, tmp_path):
    path = write_raw_csv(tmp_path / "com.csv", standing_com)
    with pytest.raises(PatternError, match="needs the robot"):
        read_pattern(path)


def test_errors_name_the_com_column(biped130, standing_com, write_raw_csv, tmp_path):
    standing_com["com_y"] = standing_com["com_y"].copy()
    standing_com["com_y"][4] = np.nan
    with pytest.raises(PatternError, match="not a finite number") as error:
        load_pattern(write_raw_csv(tmp_path / "nan.csv", standing_com), biped130)
    assert (error.value.row, error.value.column) == (5, "com_y")
