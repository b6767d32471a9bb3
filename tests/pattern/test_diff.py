"""Pattern comparison (gaitfix.pattern.diff) and the ``gaitfix diff`` command: tolerances,
first/worst reporting, column restriction, exit codes 0/1/2."""

from __future__ import annotations

import numpy as np
import pytest
from click.testing import CliRunner
from conftest import N_SAMPLES, standing_columns
from hypothesis import given, settings
from hypothesis import strategies as st
from robots import WALK_4KMH

from gaitfix.cli import cli
from gaitfix.errors import InputError
from gaitfix.io import write_pattern
from gaitfix.pattern.diff import compare_patterns
from gaitfix.pattern.gait_pattern import GaitPattern


@pytest.fixture
def walk(columns) -> GaitPattern:
    """The standing pattern with a swaying ZMP and body, so that values are not all 0."""
    rng = np.random.default_rng(3)
    columns["zmp_y"] = 0.05 * np.sin(np.arange(N_SAMPLES) / 5.0)
    columns["body_y"] = rng.normal(scale=0.01, size=N_SAMPLES)
    return GaitPattern.from_columns(columns, "walk.csv")


def changed(pattern: GaitPattern, source: str = "changed.csv", **edits) -> GaitPattern:
    """``pattern`` with ``column=[(row, delta), ...]`` added (0-based rows)."""
    updates = {}
    for name, deltas in edits.items():
        values = pattern.columns[name].copy()
        for row, delta in deltas:
            values[row] += delta
        updates[name] = values
    return GaitPattern.from_columns({**pattern.columns, **updates}, source)


# -- the comparison ---------------------------------------------------------
def test_identical_patterns_are_equal(walk):
    diff = compare_patterns(walk, walk, atol=0.0)
    assert diff.equal and diff.count == 0 and diff.differing == ()
    assert diff.first is None and diff.worst is None
    assert diff.largest.abs == 0.0
    assert diff.columns == tuple(walk.columns) and diff.samples == N_SAMPLES


def test_first_and_worst_difference(walk):
    other = changed(walk, zmp_x=[(10, 1e-6), (30, 3e-3)], body_y=[(3, -2e-8)])
    diff = compare_patterns(other, walk, atol=1e-9)
    assert not diff.equal and diff.count == 3
    assert diff.differing == ("zmp_x", "body_y")  # in column order
    first, worst = diff.first, diff.worst
    assert (first.column, first.row, first.t) == ("body_y", 4, walk.t[3])
    assert (first.a, first.b) == (other.columns["body_y"][3], walk.columns["body_y"][3])
    assert (worst.column, worst.row, worst.t) == ("zmp_x", 31, walk.t[30])
    assert worst.abs == pytest.approx(3e-3) and worst == diff.largest
    # a larger atol hides the small ones, the first is then the 1e-6 one
    diff = compare_patterns(other, walk, atol=1e-7)
    assert diff.count == 2 and (diff.first.column, diff.first.row) == ("zmp_x", 11)


def test_first_of_one_sample_is_the_earlier_column(walk):
    other = changed(walk, body_y=[(7, 1e-3)], zmp_x=[(7, 1e-4)])
    diff = compare_patterns(other, walk, atol=0.0)
    assert diff.first.column == "zmp_x" and diff.worst.column == "body_y"


def test_a_difference_equal_to_atol_is_within_tolerance(walk):
    other = changed(walk, zmp_x=[(5, 0.25)])  # 0.0 -> 0.25, exact in binary
    assert compare_patterns(other, walk, atol=0.25).equal
    assert not compare_patterns(other, walk, atol=np.nextafter(0.25, 0)).equal


def test_rtol_is_relative_to_the_second_pattern(walk):
    half, one = changed(walk, body_z=[(0, -0.4)]), walk  # body_z 0.4 against 0.8
    assert compare_patterns(half, one, atol=0.0, rtol=0.5).equal  # 0.4 <= 0.5 * 0.8
    swapped = compare_patterns(one, half, atol=0.0, rtol=0.5)  # 0.4 > 0.5 * 0.4
    assert swapped.count == 1 and swapped.first.column == "body_z"


@settings(max_examples=50, deadline=None)
@given(st.floats(0, 1e-2), st.floats(0, 0.5), st.integers(0, 2**32 - 1))
def test_agrees_with_numpy_isclose(atol, rtol, seed):
    rng = np.random.default_rng(seed)
    base = GaitPattern.from_columns(
        {**standing_columns(), "x_a": rng.normal(size=N_SAMPLES), "x_b": rng.normal(size=N_SAMPLES) * 100})
    noisy = base.with_columns(x_a=base.columns["x_a"] + rng.normal(scale=1e-2, size=N_SAMPLES),
                              x_b=base.columns["x_b"] * (1 + rng.normal(scale=0.3, size=N_SAMPLES)))
    diff = compare_patterns(noisy, base, atol=atol, rtol=rtol, columns=["x_a", "x_b"])
    a, b = noisy.stack("x_a", "x_b"), base.stack("x_a", "x_b")
    assert diff.count == int((~np.isclose(a, b, rtol=rtol, atol=atol)).sum())


def test_time_is_compared(walk):
    later = walk.with_columns(t=walk.t + 1e-6)
    diff = compare_patterns(later, walk, atol=1e-9)
    assert diff.differing == ("t",) and diff.count == N_SAMPLES
    assert diff.first.row == 1 and diff.first.t == pytest.approx(1e-6)


def test_columns_restrict_the_comparison(walk):
    other = changed(walk, zmp_x=[(2, 1e-3)])
    assert compare_patterns(other, walk, atol=1e-9, columns=["body_y", "t"]).equal
    diff = compare_patterns(other, walk, atol=1e-9, columns=["body_y", "zmp_x", "zmp_x"])
    assert diff.columns == ("zmp_x", "body_y") and diff.differing == ("zmp_x",)


def test_unknown_or_one_sided_columns_list_the_valid_ones(walk):
    extra = walk.with_columns(fz=np.full(N_SAMPLES, 490.0))
    with pytest.raises(InputError, match=r"unknown column 'bogus'; valid columns .*: t, zmp_x, zmp_y, body_x"):
        compare_patterns(extra, walk, atol=0.0, columns=["bogus"])
    with pytest.raises(InputError, match=r"unknown column 'fz' \(only in walk.csv\)"):
        compare_patterns(walk, extra, atol=0.0, columns=["fz"])
    with pytest.raises(InputError, match="no column to compare"):
        compare_patterns(walk, walk, atol=0.0, columns=[])


def test_different_columns_are_named_per_side(walk):
    mine = GaitPattern.from_columns({**walk.columns, "x_mine": np.zeros(N_SAMPLES)}, "mine.csv")
    yours = GaitPattern.from_columns({**walk.columns, "fz": np.zeros(N_SAMPLES)}, "yours.mcap")
    with pytest.raises(InputError) as error:
        compare_patterns(mine, yours, atol=0.0)
    assert "missing in yours.mcap: x_mine" in str(error.value)
    assert "missing in mine.csv: fz" in str(error.value)


def test_different_lengths_cannot_be_compared(walk):
    with pytest.raises(InputError, match=f"has {N_SAMPLES} samples, .* has 20"):
        compare_patterns(walk, walk.head(20), atol=0.0)


@pytest.mark.parametrize("atol, rtol", [(-1e-9, 0.0), (0.0, -0.1), (float("nan"), 0.0)])
def test_negative_tolerances_are_rejected(walk, atol, rtol):
    with pytest.raises(InputError, match="tolerances must be >= 0"):
        compare_patterns(walk, walk, atol=atol, rtol=rtol)


# -- the command --------------------------------------------------------------
@pytest.fixture
def run():
    runner = CliRunner()
    return lambda *args: runner.invoke(cli, ["diff", *map(str, args)], catch_exceptions=False)


def test_csv_and_mcap_of_the_same_pattern_are_equal(run):
    result = run(WALK_4KMH, WALK_4KMH.with_suffix(".mcap"), "--atol", 0)
    assert result.exit_code == 0, result.output
    assert "equal within tolerance" in result.stdout and "|a - b| = 0" in result.stdout


@pytest.mark.slow
def test_different_files_exit_1_with_first_and_worst(run, tmp_path, walk):
    other = changed(walk, zmp_x=[(10, 1e-6), (30, 3e-3)], body_y=[(3, -2e-8)])
    write_pattern(walk, tmp_path / "walk.csv")
    write_pattern(other, tmp_path / "other.mcap")
    result = run(tmp_path / "other.mcap", tmp_path / "walk.csv")
    assert result.exit_code == 1
    lines = result.stdout.splitlines()
    first = next(line for line in lines if line.startswith("first:"))
    worst = next(line for line in lines if line.startswith("worst:"))
    assert f"column body_y at t={float(walk.t[3])!r} s (row 4)" in first
    assert f"a={float(other.columns['body_y'][3])!r}, b={float(walk.columns['body_y'][3])!r}" in first
    assert f"column zmp_x at t={float(walk.t[30])!r} s (row 31)" in worst and "|a - b| = 0.003" in worst
    assert result.stderr.strip().splitlines() == [
        f"gaitfix: {tmp_path / 'other.mcap'} and {tmp_path / 'walk.csv'} differ: "
        "3 values beyond tolerance in 2 column(s): zmp_x, body_y"]
    assert run(tmp_path / "other.mcap", tmp_path / "walk.csv", "--atol", 3.1e-3).exit_code == 0
    # body_y: |a - b| = 2e-8 at |b| = 5.7e-3, a relative 3.5e-6
    for rtol, code in ((1e-6, 1), (1e-5, 0)):
        assert run(tmp_path / "other.mcap", tmp_path / "walk.csv", "--atol", 0, "--rtol", rtol,
                   "--columns", "body_y").exit_code == code


def test_default_tolerance_is_1e_9(run, tmp_path, walk):
    write_pattern(walk, tmp_path / "walk.csv")
    write_pattern(changed(walk, zmp_x=[(0, 0.9e-9)]), tmp_path / "near.csv")
    write_pattern(changed(walk, zmp_x=[(0, 1.1e-9)]), tmp_path / "far.csv")
    assert run(tmp_path / "near.csv", tmp_path / "walk.csv").exit_code == 0
    assert run(tmp_path / "far.csv", tmp_path / "walk.csv").exit_code == 1


def test_columns_comma_separated_or_repeated(run, tmp_path, walk):
    write_pattern(walk, tmp_path / "walk.csv")
    write_pattern(changed(walk, zmp_x=[(2, 1e-3)], body_y=[(4, 1e-3)]), tmp_path / "other.csv")
    args = (tmp_path / "other.csv", tmp_path / "walk.csv")
    assert run(*args, "--columns", "t,body_x", "--columns", "zmp_y").exit_code == 0
    result = run(*args, "--columns", "t, body_x", "--columns", "zmp_x")
    assert result.exit_code == 1 and "3 column(s) x 50 samples" in result.stdout
    assert "1 column(s): zmp_x" in result.stderr


@pytest.mark.parametrize("case, words", [
    ("missing", "cannot read"),
    ("not mcap", "not an MCAP file"),
    ("extension", "valid extensions: .csv, .mcap"),
    ("columns", "missing in"),
    ("length", "samples"),
    ("unknown column", "unknown column 'zmp_q'; valid columns (in both patterns): t, zmp_x"),
])
def test_unreadable_or_incompatible_exit_2_one_line(run, tmp_path, walk, case, words):
    write_pattern(walk, tmp_path / "walk.csv")
    other, extra = tmp_path / "other.mcap", []
    if case == "not mcap":
        other.write_text("hello")
    elif case == "extension":
        other = tmp_path / "walk.txt"
        other.write_text((tmp_path / "walk.csv").read_text())
    elif case == "columns":
        write_pattern(walk.with_columns(fz=np.ones(N_SAMPLES)), other)
    elif case == "length":
        write_pattern(walk.head(N_SAMPLES // 2), other)
    elif case == "unknown column":
        write_pattern(walk, other)
        extra = ["--columns", "zmp_x,zmp_q"]
    result = run(tmp_path / "walk.csv", other, *extra)
    assert result.exit_code == 2
    assert len(result.stderr.strip().splitlines()) == 1 and words in result.stderr
    assert "Traceback" not in result.stderr


def test_help_states_the_defaults_and_the_convention(run):
    text = " ".join(run("--help").stdout.split())
    assert "[default: 1e-09]" in text and "[default: 0.0]" in text
    assert "|a - b| > atol + rtol * |b|" in text and "numpy.isclose" in text
