"""Block-wise pattern writing (open_pattern_writer): same bytes as one block, atomic, errors, memory."""

from __future__ import annotations

import csv
import io
import itertools
import json
import os
import tempfile
import tracemalloc
from pathlib import Path
from unittest import mock

import numpy as np
import pytest
from conftest import assert_names, standing_columns
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader
from mcap.writer import LIBRARY_IDENTIFIER, CompressionType, Writer

import gaitfix
import gaitfix.io.writer as block_writer
from gaitfix.errors import InputError, PatternError
from gaitfix.io import open_pattern_writer, read_pattern, write_pattern
from gaitfix.io.mcapfile import FRAME_TRANSFORMS_SCHEMA, rpy_to_quaternion
from gaitfix.io.schema import schema_text
from gaitfix.pattern.columns import CONTACT_COLUMNS
from gaitfix.pattern.gait_pattern import GaitPattern

METADATA = {"robot": "biped130", "options": {"ff": "ff3", "gain": 2.5}}
WALK = Path(__file__).parents[2] / "samples" / "patterns" / "biped130_walk_4kmh.csv"


# -- the oracle: the whole-pattern writers as they were before blocks, json.dumps per message ----------
def reference_csv(pattern: GaitPattern) -> bytes:
    """CSV bytes written cell by cell with ``repr`` (contact flags ``0``/``1``)."""
    out = io.StringIO(newline="")
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(pattern.columns)
    cells = [[str(int(v)) for v in values] if name in CONTACT_COLUMNS else [repr(float(v)) for v in values]
             for name, values in pattern.columns.items()]
    writer.writerows(zip(*cells))
    return out.getvalue().encode()


def reference_mcap(pattern: GaitPattern, metadata: dict | None) -> bytes:
    """MCAP bytes with every message built by ``json.dumps`` and the whole pattern written at once."""
    names = list(pattern.columns)
    log_times = [round(v * 1e9) for v in pattern.t.tolist()]
    samples = [json.dumps({name: (int(pattern.columns[name][i]) if name in CONTACT_COLUMNS
                                  else float(pattern.columns[name][i])) for name in names},
                          separators=(",", ":"), allow_nan=False).encode() for i in range(len(pattern))]
    tfs = []
    for i, ns in enumerate(log_times):
        transforms = []
        for frame in ("body", "lfoot", "rfoot"):
            rpy = pattern.stack(*(f"{frame}_{a}" for a in ("roll", "pitch", "yaw")))
            quat = rpy_to_quaternion(rpy[i:i + 1])[0].tolist()
            transforms.append({
                "timestamp": {"sec": ns // 10**9, "nsec": ns % 10**9},
                "parent_frame_id": "world", "child_frame_id": frame,
                "translation": {a: float(pattern.columns[f"{frame}_{a}"][i]) for a in "xyz"},
                "rotation": dict(zip("xyzw", quat))})
        tfs.append(json.dumps({"transforms": transforms}, separators=(",", ":")).encode())
    record = {"version": gaitfix.__version__}
    record.update({k: v if isinstance(v, str) else json.dumps(v, sort_keys=True)
                   for k, v in (metadata or {}).items() if k != "version"})
    out = io.BytesIO()
    writer = Writer(out, compression=CompressionType.ZSTD)
    writer.start(profile="", library=f"gaitfix/{gaitfix.__version__} {LIBRARY_IDENTIFIER}")
    sample_schema = writer.register_schema("gaitfix.GaitSample", "jsonschema",
                                           schema_text("gait_sample").encode())
    tf_schema = writer.register_schema("foxglove.FrameTransforms", "jsonschema",
                                       json.dumps(FRAME_TRANSFORMS_SCHEMA).encode())
    sample_channel = writer.register_channel("/gait/pattern", "json", sample_schema)
    tf_channel = writer.register_channel("/tf", "json", tf_schema)
    for seq, (ns, sample, tf) in enumerate(zip(log_times, samples, tfs)):
        writer.add_message(sample_channel, ns, sample, ns, seq)
        writer.add_message(tf_channel, ns, tf, ns, seq)
    writer.add_metadata("gaitfix", record)  # last: the writer's metadata can be completed until it closes
    writer.finish()
    return out.getvalue()


# -- helpers ---------------------------------------------------------------------------------------
def blocks_of(pattern: GaitPattern, cuts: list[int], as_patterns: list[bool]) -> list:
    """The pattern cut before each row index in ``cuts``; each block ``pattern.rows(start, stop)`` (a
    GaitPattern, any size >= 1) or a plain dict of the columns, as ``as_patterns`` says in turn."""
    edges = [0, *sorted({c for c in cuts if 0 < c < len(pattern)}), len(pattern)]
    return [pattern.rows(start, stop) if as_patterns[k % len(as_patterns)]
            else {name: values[start:stop] for name, values in pattern.columns.items()}
            for k, (start, stop) in enumerate(itertools.pairwise(edges))]


def test_metadata_completed_before_closing(tmp_path):
    """Entries added to ``writer.metadata`` before the writer closes are in the file (a windowed
    compensation knows the rest it kept only at its end)."""
    from gaitfix.io import read_metadata

    pattern = GaitPattern.from_columns(standing_columns(), "standing")
    with open_pattern_writer(tmp_path / "a.mcap", {"robot": "r"}) as writer:
        writer.write(pattern)
        writer.metadata["padded_s"] = 1.5
    assert read_metadata(tmp_path / "a.mcap") == {"version": gaitfix.__version__, "robot": "r", "padded_s": "1.5"}


def stream(path: Path, blocks: list, metadata: dict | None = None) -> bytes:
    with open_pattern_writer(path, metadata) as writer:
        for block in blocks:
            writer.write(block)
    return path.read_bytes()


def walk_with_joints() -> GaitPattern:
    """The sample walk (1787 rows) with 12 joint columns: 2-3 MCAP chunks."""
    walk = read_pattern(WALK)
    rng = np.random.default_rng(3)
    return walk.with_columns(**{f"q_j{k}": rng.normal(size=len(walk)) for k in range(12)})


SPLITS = st.lists(st.integers(0, 40), max_size=8)
KINDS = st.lists(st.booleans(), min_size=1, max_size=4)


# -- same bytes whatever the blocks --------------------------------------------------------------
@pytest.mark.slow
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data(), cuts=SPLITS, kinds=KINDS, rows=st.sampled_from([1, 2, 3, 4096]))
def test_csv_blocks_give_the_bytes_of_one_write(patterns, data, cuts, kinds, rows):
    pattern = data.draw(patterns())
    expected = reference_csv(pattern)
    with tempfile.TemporaryDirectory() as folder, mock.patch.object(block_writer, "ROWS", rows):
        whole = Path(folder) / "whole.csv"
        write_pattern(pattern, whole)
        assert whole.read_bytes() == expected
        assert stream(Path(folder) / "blocks.csv", blocks_of(pattern, cuts, kinds)) == expected


@pytest.mark.slow
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data(), cuts=SPLITS, kinds=KINDS, rows=st.sampled_from([1, 2, 3, 4096]))
def test_mcap_blocks_give_the_bytes_of_one_write(patterns, data, cuts, kinds, rows):
    pattern = data.draw(patterns(min_t=0.0))
    expected = reference_mcap(pattern, METADATA)
    with tempfile.TemporaryDirectory() as folder, mock.patch.object(block_writer, "ROWS", rows):
        whole = Path(folder) / "whole.mcap"
        write_pattern(pattern, whole, METADATA)
        assert whole.read_bytes() == expected
        assert stream(Path(folder) / "blocks.mcap", blocks_of(pattern, cuts, kinds), METADATA) == expected


@pytest.mark.slow
@pytest.mark.parametrize("suffix", [".csv", ".mcap"])
def test_long_pattern_over_several_chunks(tmp_path, suffix):
    """Blocks of odd sizes that cut across MCAP chunks (and across ROWS) give the reference bytes."""
    walk = walk_with_joints()
    expected = reference_csv(walk) if suffix == ".csv" else reference_mcap(walk, METADATA)
    rng = np.random.default_rng(11)
    cuts = list(np.cumsum(rng.integers(1, 700, size=10)))
    with mock.patch.object(block_writer, "ROWS", 500):
        data = stream(tmp_path / f"walk{suffix}", blocks_of(walk, cuts, [True, False]), METADATA)
    assert data == expected
    assert stream(tmp_path / f"one{suffix}", [walk], METADATA) == expected
    if suffix == ".mcap":
        with open(tmp_path / "walk.mcap", "rb") as file:
            assert make_reader(file).get_summary().statistics.chunk_count >= 2


# -- atomic ----------------------------------------------------------------------------------------
@pytest.mark.parametrize("suffix", [".csv", ".mcap"])
@pytest.mark.parametrize("old", [None, b"previous"])
def test_exception_inside_leaves_no_file(tmp_path, pattern, suffix, old):
    path = tmp_path / f"walk{suffix}"
    if old is not None:
        path.write_bytes(old)
    with pytest.raises(RuntimeError, match="pipeline failed"), open_pattern_writer(path, METADATA) as writer:
        writer.write(pattern)
        writer.write(pattern.head(3))
        raise RuntimeError("pipeline failed")
    assert sorted(tmp_path.iterdir()) == ([] if old is None else [path])
    if old is not None:
        assert path.read_bytes() == old


@pytest.mark.parametrize("suffix", [".csv", ".mcap"])
def test_os_error_inside_is_not_translated(tmp_path, pattern, suffix):
    """An OSError of the caller's own code passes unchanged; only the writer's become InputError."""
    path = tmp_path / f"walk{suffix}"
    with pytest.raises(FileNotFoundError), open_pattern_writer(path) as writer:
        writer.write(pattern)
        (tmp_path / "no" / "input").read_bytes()
    assert list(tmp_path.iterdir()) == []


# -- errors ----------------------------------------------------------------------------------------
def test_negative_time_in_a_later_block_names_the_global_row(tmp_path):
    first = standing_columns(n=10)
    second = standing_columns(n=10, t0=0.05)
    second["t"][4] = -0.25  # row 15 of the pattern
    path = tmp_path / "walk.mcap"
    with pytest.raises(PatternError) as info, open_pattern_writer(path) as writer:
        writer.write(GaitPattern.from_columns(first))
        writer.write(second)
    assert_names(info.value, str(path), 15, "t", "MCAP times are unsigned")
    assert info.value.t == -0.25
    assert list(tmp_path.iterdir()) == []


def test_negative_time_counts_rows_across_sub_blocks(tmp_path):
    """A block longer than ROWS is formatted in parts; the row named still counts from the pattern's start."""
    columns = standing_columns(n=30)
    columns["t"][10] = -1.0  # row 11: in the third part of 4 rows
    with (mock.patch.object(block_writer, "ROWS", 4), pytest.raises(PatternError) as info,
          open_pattern_writer(tmp_path / "walk.mcap") as writer):
        writer.write(columns)
    assert info.value.row == 11


@pytest.mark.parametrize("suffix", [".csv", ".mcap"])
@pytest.mark.parametrize("change", ["reorder", "drop", "add"])
def test_mismatched_columns_are_a_value_error(tmp_path, suffix, change):
    """Blocks are made by the program, so columns differing from the first block's is a ValueError."""
    first = standing_columns(n=5)
    second = dict(standing_columns(n=5, t0=0.025))
    if change == "reorder":
        second = {"zmp_x": second.pop("zmp_x"), **second}
    elif change == "drop":
        del second["body_yaw"]
    else:
        second["q_knee"] = np.zeros(5)
    path = tmp_path / f"walk{suffix}"
    with (pytest.raises(ValueError, match="differ from the first block's"),
          open_pattern_writer(path) as writer):
        writer.write(first)
        writer.write(second)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("suffix", [".csv", ".mcap"])
def test_no_rows_is_a_value_error(tmp_path, suffix):
    with pytest.raises(ValueError, match="without any rows"), open_pattern_writer(tmp_path / f"walk{suffix}"):
        pass
    with (pytest.raises(ValueError, match="one length >= 1"),
          open_pattern_writer(tmp_path / f"walk{suffix}") as writer):
        writer.write({name: values[:0] for name, values in standing_columns().items()})
    assert list(tmp_path.iterdir()) == []


def test_unequal_column_lengths_are_a_value_error(tmp_path):
    columns = standing_columns(n=5)
    columns["zmp_x"] = np.zeros(4)
    with (pytest.raises(ValueError, match=r"lengths \[4, 5\]"),
          open_pattern_writer(tmp_path / "walk.csv") as writer):
        writer.write(columns)


def test_write_after_the_with_is_a_value_error(tmp_path, pattern):
    with open_pattern_writer(tmp_path / "walk.csv") as writer:
        writer.write(pattern)
    with pytest.raises(ValueError, match="closed"):
        writer.write(pattern)


def test_non_finite_value_for_mcap_is_a_value_error(tmp_path):
    columns = standing_columns(n=6)
    columns["zmp_y"][3] = np.nan
    with (pytest.raises(ValueError, match="row 4, column zmp_y"),
          open_pattern_writer(tmp_path / "walk.mcap") as writer):
        writer.write(columns)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("name", ["walk.txt", "walk"])
def test_unknown_extension_at_the_call(tmp_path, name):
    with pytest.raises(InputError, match=r"\.csv, \.mcap"):
        open_pattern_writer(tmp_path / name)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("suffix", [".csv", ".mcap"])
def test_os_errors_are_input_errors_like_write_pattern(tmp_path, pattern, suffix):
    (tmp_path / "file").write_text("a file, not a folder")
    missing = tmp_path / "file" / "such" / f"walk{suffix}"
    with pytest.raises(InputError) as streamed, open_pattern_writer(missing) as writer:
        writer.write(pattern)
    with pytest.raises(InputError) as whole:
        write_pattern(pattern, missing)
    assert str(streamed.value) == str(whole.value) == f"{missing}: cannot write: {tmp_path / 'file'} is not a folder"

    path = tmp_path / f"full{suffix}"
    full = OSError(28, "No space left on device")
    with (mock.patch.object(os, "fsync", side_effect=full), pytest.raises(InputError) as info,
          open_pattern_writer(path) as writer):
        writer.write(pattern)
    assert str(info.value) == f"{path}: cannot write: No space left on device"
    assert not isinstance(info.value, PatternError)
    assert list(tmp_path.iterdir()) == [tmp_path / "file"]


def test_os_error_while_writing_a_block_is_an_input_error(tmp_path, pattern):
    path = tmp_path / "walk.csv"
    with (pytest.raises(InputError, match="cannot write: Input/output error"),
          open_pattern_writer(path) as writer):
        writer.write(pattern.head(3))
        with mock.patch.object(writer, "_rows", side_effect=OSError(5, "Input/output error")):
            writer.write(pattern)
    assert list(tmp_path.iterdir()) == []


# -- memory ----------------------------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("suffix", [".csv", ".mcap"])
def test_memory_is_per_block_not_per_file(tmp_path, suffix):
    """10 000 rows written in blocks of 500: Python's peak allocation stays a few MB while the file
    (~15 MB of MCAP messages, ~4.5 MB of CSV text; the rows as Python floats ~11 MB) is far larger."""
    walk = walk_with_joints()
    n, size = 10_000, 500
    reps = -(-n // len(walk))
    tiled = {name: np.tile(values, reps)[:n] for name, values in walk.columns.items()}
    tiled["t"] = np.arange(n) * 0.005
    long = GaitPattern.from_columns(tiled)
    path = tmp_path / f"long{suffix}"
    tracemalloc.start()
    try:
        with open_pattern_writer(path) as writer:
            for start in range(0, n, size):
                writer.write(long.rows(start, start + size))
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 6e6, peak  # MCAP: ~3.5 MB, mostly the open 1 MiB chunk (its buffer, its copy, compressed)
    if suffix == ".mcap":
        with open(path, "rb") as file:
            summary = make_reader(file).get_summary()
        raw = sum(index.uncompressed_size for index in summary.chunk_indexes)
        assert summary.statistics.message_count == 2 * n and raw > 14e6
    else:
        assert path.stat().st_size > 4.4e6
    pattern = read_pattern(path)
    assert len(pattern) == n and pattern.columns["q_j3"].tobytes() == tiled["q_j3"].tobytes()
