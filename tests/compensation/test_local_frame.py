"""The local frame: a pattern far from its world frame's origin gives the results of the same pattern near it."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from robots import BIPED130, WALK_4KMH, moved_pattern

from gaitfix.compensation.local_frame import GRID, POINTS, frame_offset, shifted_pattern
from gaitfix.compensation.pipeline import compensate
from gaitfix.compensation.windows import compensate_windows
from gaitfix.io import read_pattern, write_pattern

GAITFIX = str(Path(sys.executable).with_name("gaitfix"))
POSITION_TOLERANCE = 1e-6
"""[m] Output points of a shifted pattern minus the shift, against the unshifted output (the issue's bound)."""
TOLERANCES = {"mdfd_": 1e-4, "wheel_": 1e-9, "_roll": 1e-9, "_pitch": 1e-9, "_yaw": 1e-9, "_contact": 0.0}
"""Other output columns (by name prefix or suffix) [N, N·m, rad]: at 10 km they differ by ~3e-7 N and
~1e-12 rad (the input's own rounding); time and contact flags not at all."""


def tolerance(name: str) -> float:
    if name == "t":
        return 0.0
    return next((tol for key, tol in TOLERANCES.items() if name.startswith(key) or name.endswith(key)),
                POSITION_TOLERANCE)
REPORT_TOLERANCE_MM = 0.01
"""[mm] The report's max and RMS ZMP error, shifted against unshifted (the issue's bound)."""


def is_point(name: str) -> bool:
    return any(name == f"{prefix}_{axis}" for prefix in POINTS for axis in "xy")


def assert_shifted_by(shifted, original, offset: float) -> None:
    """``shifted`` (columns) is ``original`` moved by ``offset`` in x and y, within the stated tolerances."""
    assert list(shifted) == list(original)
    for name, values in original.items():
        moved = np.asarray(shifted[name]) - (offset if is_point(name) else 0.0)
        assert np.max(np.abs(moved - values)) <= tolerance(name), name


def test_offset_is_zero_near_the_origin_and_a_grid_point_elsewhere(walk_pattern):
    assert not np.any(frame_offset(walk_pattern))
    assert shifted_pattern(walk_pattern, frame_offset(walk_pattern)) is walk_pattern  # unchanged: same bits
    far = moved_pattern(walk_pattern, 0.0, (1e4 + 0.3, -2e5))
    offset = frame_offset(far)
    assert np.all(offset % GRID == 0.0) and np.all(np.abs(offset - [1e4, -2e5]) <= GRID)
    local = shifted_pattern(far, -offset)
    for name in far.columns:  # the subtraction is exact: adding the offset back gives the input's bits
        if is_point(name):
            back = local.columns[name] + offset["xy".index(name[-1])]
            assert back.tobytes() == far.columns[name].tobytes(), name
            assert np.max(np.abs(local.columns[name])) < GRID


@pytest.mark.slow
@pytest.mark.parametrize("offset", [1e3, 1e4])
def test_cli_results_are_invariant_under_translation(tmp_path, walk_pattern, offset):
    """``gaitfix report`` and ``gaitfix compensate`` (window by window, its default) of the sample walk moved by
    ``offset`` in x and y: the same ZMP errors within 0.01 mm, the output moved by the same offset within 1e-6 m."""
    moved = tmp_path / "moved.csv"
    write_pattern(moved_pattern(walk_pattern, 0.0, (offset, offset)), moved)
    outputs, reports = [], []
    for index, path in enumerate([WALK_4KMH, moved]):
        out, report = tmp_path / f"out{index}.csv", tmp_path / f"report{index}.json"
        for command in (["compensate", str(path), "-o", str(out)], ["report", str(path), "--json", str(report)]):
            done = subprocess.run([GAITFIX, *command, "--robot", str(BIPED130)], capture_output=True, text=True)
            assert done.returncode == 0, done.stderr
        outputs.append(read_pattern(out).columns)
        reports.append(json.loads(report.read_text())["zmp_error"])
    for key in ("max_mm", "rms_mm"):
        assert abs(reports[1][key] - reports[0][key]) < REPORT_TOLERANCE_MM, key
    assert_shifted_by(outputs[1], outputs[0], offset)


@pytest.mark.slow
@pytest.mark.parametrize("options", [{"refine": True}, {"ff": "ff1", "knee": False}, {"ff": "ff2", "fb": False}])
def test_every_stage_is_invariant_under_translation(biped130, walk_pattern, options):
    """The whole-pattern pipeline with the other variants, 10 km away: every stage's pattern and report."""
    offset = 1e4
    near = compensate(walk_pattern, biped130, **options)
    far = compensate(moved_pattern(walk_pattern, 0.0, (offset, offset)), biped130, **options)
    assert list(far.stages) == list(near.stages)
    for name, stage in near.stages.items():
        assert_shifted_by(far.stages[name].pattern.columns, stage.pattern.columns, offset)
        assert np.max(np.abs(far.stages[name].dynamics.com[:, :2] - offset - stage.dynamics.com[:, :2])) < 1e-9
        for key in ("max_mm", "rms_mm"):
            got, expected = (s.report.summary["zmp_error"][key] for s in (far.stages[name], stage))
            assert abs(got - expected) < REPORT_TOLERANCE_MM, (name, key)
    assert far.summary()["stages"]["input"]["support"] == near.summary()["stages"]["input"]["support"]


@pytest.mark.slow
def test_windows_in_different_local_frames_join(biped130, walk_pattern):
    """A walk crossing a grid line between two frames' cells (x from 1054.3 m to 1057.6 m, the cells meeting
    at 1056 m), in windows of 300 rows: the windows' frames differ, the output is the whole run's (within 1e-9,
    the declared forces and moments within 1e-6 N, N·m)."""
    pattern = moved_pattern(walk_pattern, 0.0, (1054.3, 0.0))
    offsets = {float(frame_offset(pattern.rows(a, a + 300))[0]) for a in range(0, len(pattern), 300)}
    assert offsets == {1024.0, 1088.0}
    whole = compensate(pattern, biped130)
    blocks = []
    compensate_windows(pattern, biped130, lambda rows, dynamics: blocks.append(rows), window=300)
    columns = {name: np.concatenate([b.columns[name] for b in blocks]) for name in blocks[0].columns}
    for name, values in columns.items():
        assert np.max(np.abs(values - whole.pattern.columns[name])) < (1e-6 if name.startswith("mdfd_") else 1e-9), name
