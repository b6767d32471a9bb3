"""CSV pattern files, format dispatch and atomic writes."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np
import pytest
from conftest import N_SAMPLES, assert_identical, assert_names
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gaitfix.errors import InputError, PatternError
from gaitfix.io import read_pattern, write_pattern
from gaitfix.io.atomic import atomic_write
from gaitfix.pattern.columns import REQUIRED_COLUMNS
from gaitfix.pattern.gait_pattern import GaitPattern


def test_round_trip_is_exact(tmp_path, pattern):
    path = tmp_path / "stand.csv"
    write_pattern(pattern, path)
    again = read_pattern(path)
    assert_identical(pattern, again)
    assert again.source == str(path)


def test_file_layout(tmp_path, columns):
    columns["zmp_x"] = columns["zmp_x"] + 0.1
    columns["x_note"] = np.full(N_SAMPLES, 1e-300)
    path = tmp_path / "stand.csv"
    write_pattern(GaitPattern.from_columns(columns), path)
    data = path.read_bytes()
    assert b"\r" not in data and data.endswith(b"\n")
    lines = data.decode().splitlines()
    assert lines[0] == ",".join([*REQUIRED_COLUMNS, "x_note"])
    assert len(lines) == N_SAMPLES + 1
    first = dict(zip(lines[0].split(","), lines[1].split(",")))
    assert first["lfoot_contact"] == "1" and first["rfoot_contact"] == "1"
    assert first["zmp_x"] == "0.1" and first["body_z"] == "0.8" and first["x_note"] == "1e-300"
    assert dict(zip(lines[0].split(","), lines[2].split(",")))["t"] == "0.005"


def test_writing_twice_gives_the_same_bytes(tmp_path, pattern):
    write_pattern(pattern, tmp_path / "a.csv")
    write_pattern(pattern, tmp_path / "b.csv")
    assert (tmp_path / "a.csv").read_bytes() == (tmp_path / "b.csv").read_bytes()


@pytest.mark.slow
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_any_valid_pattern_round_trips_bit_for_bit(patterns, data):
    pattern = data.draw(patterns())
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "p.csv"
        write_pattern(pattern, path)
        assert_identical(pattern, read_pattern(path))


def test_contract_violations_name_file_row_column(tmp_path, bad_case, write_raw_csv):
    cols, row, column, words = bad_case
    path = write_raw_csv(tmp_path / "walk.csv", cols)
    with pytest.raises(PatternError) as info:
        read_pattern(path)
    assert_names(info.value, str(path), row, column, words)


def test_header_whitespace_and_bom_are_tolerated(tmp_path, pattern):
    path = tmp_path / "hand.csv"
    write_pattern(pattern, path)
    text = path.read_text().replace(",", ", ", 3)
    path.write_text("\ufeff" + text + "\n", encoding="utf-8")
    assert_identical(pattern, read_pattern(path))


def _edit_cell(path: Path, row: int, column: str, value: str) -> None:
    lines = path.read_text().splitlines()
    header = lines[0].split(",")
    cells = lines[row].split(",")
    cells[header.index(column)] = value
    lines[row] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n")


@pytest.mark.parametrize("value", ["abc", "", "1.0.0", "0x10", "1,5"])
def test_non_numeric_cell(tmp_path, pattern, value):
    path = tmp_path / "walk.csv"
    write_pattern(pattern, path)
    if value == "1,5":  # a decimal comma makes an extra cell: reported as a ragged row
        _edit_cell(path, 7, "zmp_y", value)
        with pytest.raises(PatternError) as info:
            read_pattern(path)
        assert_names(info.value, str(path), 7, None, "row has 24 cells, the header has 23")
        return
    _edit_cell(path, 7, "zmp_y", value)
    with pytest.raises(PatternError) as info:
        read_pattern(path)
    assert_names(info.value, str(path), 7, "zmp_y", f"{value!r} is not a number")


def test_ragged_row(tmp_path, pattern):
    path = tmp_path / "walk.csv"
    write_pattern(pattern, path)
    lines = path.read_text().splitlines()
    lines[12] = lines[12].rsplit(",", 1)[0]
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(PatternError) as info:
        read_pattern(path)
    assert_names(info.value, str(path), 12, None, "row has 22 cells, the header has 23")


def test_the_first_bad_row_is_named_whatever_comes_after_it(tmp_path, pattern):
    """Cells are converted a block of rows at a time: the error is still the first in file order."""
    path = tmp_path / "walk.csv"
    write_pattern(pattern, path)
    _edit_cell(path, 9, "t", "bad")
    _edit_cell(path, 5, "zmp_x", "worse")  # an earlier row, a column further right
    lines = path.read_text().splitlines()
    lines[12] = lines[12].rsplit(",", 1)[0]  # and a ragged row after both
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(PatternError) as info:
        read_pattern(path)
    assert_names(info.value, str(path), 5, "zmp_x", "'worse' is not a number")


@pytest.mark.parametrize("text", ["", "\n\n"])
def test_empty_file(tmp_path, text):
    path = tmp_path / "empty.csv"
    path.write_text(text)
    with pytest.raises(PatternError, match="empty file") as info:
        read_pattern(path)
    assert str(info.value).startswith(str(path))


def test_header_only(tmp_path):
    path = tmp_path / "header.csv"
    path.write_text(",".join(REQUIRED_COLUMNS) + "\n")
    with pytest.raises(PatternError, match="at least 2 samples") as info:
        read_pattern(path)
    assert str(info.value).startswith(str(path))


def test_duplicated_column(tmp_path, pattern):
    path = tmp_path / "walk.csv"
    write_pattern(pattern, path)
    text = path.read_text().replace("body_yaw", "body_roll", 1)
    path.write_text(text)
    with pytest.raises(PatternError) as info:
        read_pattern(path)
    assert_names(info.value, str(path), None, "body_roll", "appears twice")


def test_not_utf8(tmp_path):
    path = tmp_path / "latin1.csv"
    path.write_bytes(b"t,zmp_\xe9\n")
    with pytest.raises(InputError, match="not a UTF-8 text file") as info:
        read_pattern(path)
    assert str(info.value).startswith(str(path))


def test_missing_file(tmp_path):
    path = tmp_path / "nowhere.csv"
    with pytest.raises(InputError, match="cannot read") as info:
        read_pattern(path)
    assert str(info.value).startswith(str(path))


@pytest.mark.parametrize("name", ["walk.txt", "walk", "walk.csv.gz", "walk.json"])
def test_unknown_extension(tmp_path, pattern, name):
    path = tmp_path / name
    for call in (lambda: read_pattern(path), lambda: write_pattern(pattern, path)):
        with pytest.raises(InputError) as info:
            call()
        assert not isinstance(info.value, PatternError)
        assert str(info.value).startswith(str(path)) and ".csv, .mcap" in str(info.value)
    assert not path.exists()


def test_extension_is_case_insensitive(tmp_path, pattern):
    write_pattern(pattern, tmp_path / "WALK.CSV")
    assert_identical(pattern, read_pattern(tmp_path / "WALK.CSV"))


def test_write_to_missing_folder_creates_it(tmp_path, pattern):
    path = tmp_path / "no" / "such" / "walk.csv"
    write_pattern(pattern, path)
    assert read_pattern(path).columns.keys() == pattern.columns.keys()


# -- atomic_write -------------------------------------------------------------
def test_atomic_write_exception_leaves_nothing(tmp_path):
    target = tmp_path / "out.csv"
    with pytest.raises(RuntimeError):
        with atomic_write(target) as stream:
            stream.write("half a file")
            raise RuntimeError("boom")
    assert list(tmp_path.iterdir()) == []


def test_atomic_write_exception_keeps_old_content(tmp_path):
    target = tmp_path / "out.bin"
    target.write_bytes(b"old")
    with pytest.raises(KeyboardInterrupt):
        with atomic_write(target, "wb") as stream:
            stream.write(b"new")
            raise KeyboardInterrupt
    assert target.read_bytes() == b"old"
    assert list(tmp_path.iterdir()) == [target]


def test_atomic_write_replaces_and_keeps_newlines(tmp_path):
    target = tmp_path / "out.txt"
    target.write_text("old")
    with atomic_write(target) as stream:
        stream.write("a\nb\n")
    assert target.read_bytes() == b"a\nb\n"
    assert list(tmp_path.iterdir()) == [target]
    umask = os.umask(0)
    os.umask(umask)
    assert target.stat().st_mode & 0o777 == 0o666 & ~umask


def test_atomic_write_rejects_other_modes(tmp_path):
    with pytest.raises(ValueError):
        with atomic_write(tmp_path / "x", "a"):
            pass


def test_failed_pattern_write_leaves_old_file(tmp_path, pattern, monkeypatch):
    path = tmp_path / "walk.csv"
    path.write_text("previous")
    import gaitfix.io.csvfile as csvfile

    def explode(name, values):  # fails half-way through writing the rows
        yield from ("1",) * 10
        raise MemoryError
    monkeypatch.setattr(csvfile, "format_cells", explode)
    with pytest.raises(MemoryError):
        write_pattern(pattern, path)
    assert path.read_text() == "previous" and list(tmp_path.iterdir()) == [path]
