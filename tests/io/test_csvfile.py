"""Hostile CSV files: any line ending, lines and headers too long, random bytes.

Whatever the bytes, reading ends in a pattern or one PatternError/InputError
naming the file, in memory bounded by the file's size.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import pytest
from conftest import assert_identical, standing_columns, traced_peak
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gaitfix.errors import InputError, PatternError
from gaitfix.io import read_pattern, write_pattern
from gaitfix.io.csvfile import MAX_LINE_CHARS, read_csv_columns
from gaitfix.pattern.gait_pattern import GaitPattern

ROOT = Path(__file__).parents[2]
WALK = ROOT / "samples" / "patterns" / "biped130_walk_4kmh.csv"


def test_cr_line_endings_read_as_the_file_with_newlines(tmp_path):
    """CR-only (classic Mac; main: 'could not broadcast', exit 4): the same pattern as the file with "\\n",
    as :mod:`csv` reads it."""
    expected = read_pattern(WALK)
    path = tmp_path / "walk.csv"
    path.write_bytes(WALK.read_bytes().replace(b"\n", b"\r"))
    assert_identical(read_pattern(path), expected)


def test_mixed_line_endings(tmp_path):
    expected = read_pattern(WALK)
    lines = WALK.read_bytes().split(b"\n")
    endings = [b"\r", b"\n", b"\r\n"]
    path = tmp_path / "mixed.csv"
    path.write_bytes(b"".join(line + endings[k % 3] for k, line in enumerate(lines) if line))
    assert_identical(read_pattern(path), expected)


@pytest.mark.slow
def test_cr_only_lines_across_the_counting_blocks(tmp_path):
    """More than 1 MiB of CR-only lines: every block of the line count counts its CRs."""
    pattern = GaitPattern.from_columns(standing_columns(n=12_000))
    path = tmp_path / "long.csv"
    write_pattern(pattern, path)
    path.write_bytes(path.read_bytes().replace(b"\n", b"\r"))
    assert path.stat().st_size > 1 << 20
    assert_identical(read_pattern(path), pattern)


def _peak(read) -> tuple[BaseException | None, float]:
    """The error ``read()`` raises (None if it returns) and the memory peak [bytes] while it ran."""
    def error_of():
        try:
            read()
        except (PatternError, InputError) as caught:
            return caught
        return None
    return traced_peak(error_of)


def test_a_huge_line_is_not_held(tmp_path):
    """An 8 MB line of short cells (main: held whole and split, ~250 MB): one PatternError naming the line."""
    path = tmp_path / "long.csv"
    path.write_bytes(WALK.read_bytes().split(b"\n")[0] + b"\n" + b"1," * (4 << 20) + b"1\n")
    error, peak = _peak(lambda: read_csv_columns(path))
    assert isinstance(error, PatternError)
    assert str(error) == (f"{path}: line 2 of the file is longer than {MAX_LINE_CHARS} characters: "
                          "not a gait pattern CSV")
    assert peak < 32e6, f"{peak / 1e6:.0f} MB"


@pytest.mark.slow
def test_a_wide_header_allocates_no_more_than_the_file_holds(tmp_path):
    """50 000 columns and 200 000 blank lines (1.5 MB; main: 80 GB of columns): columns sized by the bytes."""
    path = tmp_path / "wide.csv"
    path.write_text(",".join(f"x_{i}" for i in range(50_000)) + "\n" * 200_000)
    error, peak = _peak(lambda: read_pattern(path))
    assert isinstance(error, PatternError) and "missing column(s) t, " in str(error)
    assert peak < 64e6, f"{peak / 1e6:.0f} MB"


_CELLS = st.sampled_from(["0", "1", "0.005", "-1e308", "1e309", "nan", "", " ", "\"", "t", "zmp_x", "q_a",
                          "\ufeff", "\x00", "é", ",", "\r", "\n"])
_HEADER = WALK.read_bytes().split(b"\n")[0].decode().split(",")
_ENDINGS = st.sampled_from(["\n", "\r", "\r\n", "\n\r"])


@st.composite
def _rows(draw, ending: str) -> str:
    """Rows of the header's cell count (mostly): numbers (mostly) or hostile cells, each line ended by
    ``ending`` or (one in four) another."""
    rows = []
    numbers = st.sampled_from(["0", "1", "0.0", "1e-3"])
    for _ in range(draw(st.integers(0, 6))):
        count = draw(st.sampled_from([len(_HEADER)] * 4 + [len(_HEADER) - 1, len(_HEADER) + 1]))
        hostile = draw(st.integers(0, 3)) == 0
        cells = draw(st.lists(_CELLS if hostile else numbers, min_size=count, max_size=count))
        rows.append(",".join(cells) + (draw(_ENDINGS) if draw(st.integers(0, 3)) == 0 else ending))
    return "".join(rows)


@pytest.mark.slow
@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(header=st.sampled_from([None, _HEADER, _HEADER[:3] + _HEADER[:3]]), ending=_ENDINGS, data=st.data(),
       raw=st.binary(max_size=40), bom=st.booleans())
def test_hostile_bytes_raise_only_pattern_or_input_errors(header, ending, data, raw, bom):
    """Headers (none, duplicated columns), rows with any line end, NUL, BOM, non-UTF-8 bytes, at random:
    a pattern, or one PatternError/InputError naming the file; never another exception."""
    rows = data.draw(_rows(ending))
    head = ("\ufeff" if bom else "") + (",".join(header) + ending if header else "")
    body = (head + rows).encode("utf-8") + raw
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "hostile.csv"
        path.write_bytes(body)
        try:
            read_pattern(path)
        except (PatternError, InputError) as error:
            assert str(error).startswith(str(path)) and "\n" not in str(error)
