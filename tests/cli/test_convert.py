"""``gaitfix convert``: lossless both ways, metadata where the format holds it, exit 2 on bad input."""

from __future__ import annotations

import tempfile
from pathlib import Path

import pytest
from click.testing import CliRunner
from conftest import assert_identical
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from robots import WALK_4KMH

import gaitfix
from gaitfix.cli import cli
from gaitfix.io import read_metadata, read_pattern, write_pattern

METADATA = {"robot": "biped130", "options": {"ff": "ff3", "knee": True}, "padded_s": 2.5}


@pytest.fixture
def run():
    runner = CliRunner()
    return lambda *args: runner.invoke(cli, ["convert", *map(str, args)], catch_exceptions=False)


@pytest.mark.slow
def test_csv_to_mcap_to_csv_and_mcap_to_csv_to_mcap_are_byte_exact(run, tmp_path):
    mcap, csv, mcap_again = tmp_path / "a.mcap", tmp_path / "b.csv", tmp_path / "c.mcap"
    for source, target in ((WALK_4KMH, mcap), (mcap, csv), (csv, mcap_again)):
        result = run(source, target)
        assert result.exit_code == 0 and result.output == "", result.output
    assert csv.read_bytes() == WALK_4KMH.read_bytes()
    assert mcap_again.read_bytes() == mcap.read_bytes()


@pytest.mark.slow
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_any_pattern_keeps_every_bit_both_ways(run, patterns, data):
    pattern = data.draw(patterns(min_t=0.0))  # MCAP log times are unsigned
    first = data.draw(st.sampled_from([".csv", ".mcap"]))
    second = ".mcap" if first == ".csv" else ".csv"
    with tempfile.TemporaryDirectory() as folder:
        paths = [Path(folder) / f"p{i}{suffix}" for i, suffix in enumerate((first, second, first))]
        write_pattern(pattern, paths[0])
        for source, target in zip(paths, paths[1:]):
            assert run(source, target).exit_code == 0
        for path in paths[1:]:
            assert_identical(pattern, read_pattern(path))
        assert paths[2].read_bytes() == paths[0].read_bytes()


def test_mcap_to_mcap_keeps_the_metadata(run, tmp_path, pattern):
    write_pattern(pattern, tmp_path / "a.mcap", metadata=METADATA)
    assert run(tmp_path / "a.mcap", tmp_path / "b.mcap").exit_code == 0
    assert read_metadata(tmp_path / "b.mcap") == read_metadata(tmp_path / "a.mcap")
    assert read_metadata(tmp_path / "b.mcap")["robot"] == "biped130"
    assert (tmp_path / "b.mcap").read_bytes() == (tmp_path / "a.mcap").read_bytes()


def test_mcap_to_csv_says_which_metadata_is_not_kept(run, tmp_path, pattern):
    write_pattern(pattern, tmp_path / "a.mcap", metadata=METADATA)
    result = run(tmp_path / "a.mcap", tmp_path / "b.csv")
    assert result.exit_code == 0
    assert result.stderr.strip().splitlines() == [
        f"note: {tmp_path / 'b.csv'}: CSV cannot hold the MCAP metadata (robot, options, padded_s); not kept"]
    assert_identical(pattern, read_pattern(tmp_path / "b.csv"))
    assert run(tmp_path / "b.csv", tmp_path / "c.mcap").exit_code == 0
    assert read_metadata(tmp_path / "c.mcap") == {"version": gaitfix.__version__}


@pytest.mark.parametrize("source, target, words", [
    ("walk.csv", "walk.txt", "walk.txt: unknown pattern file extension '.txt'; valid extensions: .csv, .mcap"),
    ("walk.json", "walk.mcap", "walk.json: unknown pattern file extension '.json'"),
    ("missing.csv", "walk.txt", "walk.txt: unknown pattern file extension"),  # checked before reading
    ("missing.csv", "out.mcap", "missing.csv: cannot read"),
    ("nota.mcap", "out.csv", "nota.mcap: not an MCAP file"),
    ("ragged.csv", "out.mcap", "ragged.csv, row 2: row has 2 cells, the header has 1"),
    ("walk.csv", "walk.json/out.mcap", "walk.json is not a folder"),  # a file as folder
])
def test_bad_extension_or_input_is_exit_2_one_line_nothing_written(run, tmp_path, pattern, source, target, words):
    write_pattern(pattern, tmp_path / "walk.csv")
    (tmp_path / "walk.json").write_text("{}")
    (tmp_path / "nota.mcap").write_text("hello")
    (tmp_path / "ragged.csv").write_text("t\n0.0\n0.1,2\n")
    before = sorted(tmp_path.iterdir())
    result = run(tmp_path / source, tmp_path / target)
    assert result.exit_code == 2
    assert len(result.stderr.strip().splitlines()) == 1 and words in result.stderr, result.stderr
    assert "Traceback" not in result.stderr
    assert sorted(tmp_path.iterdir()) == before
