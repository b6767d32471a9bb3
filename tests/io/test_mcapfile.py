"""MCAP pattern files: layout, Foxglove /tf, metadata, reproducibility, bad input."""

from __future__ import annotations

import json
import tempfile
import tracemalloc
from pathlib import Path

import jsonschema
import numpy as np
import pytest
from conftest import N_SAMPLES, RATE_HZ, assert_identical, assert_names, rows_of, standing_columns
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader
from mcap.writer import Writer
from scipy.spatial.transform import Rotation

import gaitfix
from gaitfix.errors import InputError, PatternError
from gaitfix.io import mcap_reader, mcap_records, mcap_samples, read_metadata, read_pattern, write_pattern
from gaitfix.io.mcap_reader import read_mcap_columns
from gaitfix.io.mcapfile import FRAME_TRANSFORMS_SCHEMA, rpy_to_quaternion
from gaitfix.io.schema import load_schema, validate
from gaitfix.pattern.contract import MAX_YAW_RATE
from gaitfix.pattern.gait_pattern import GaitPattern

SCHEMA_FILE = Path(__file__).parents[2] / "schemas" / "gait_sample.schema.json"
FAST = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _messages(path: Path, topic: str) -> list:
    """(schema, channel, message) of one topic, read with mcap's own indexed reader."""
    with open(path, "rb") as stream:
        return list(make_reader(stream).iter_messages(topics=[topic]))


@pytest.fixture
def moving(columns) -> GaitPattern:
    """The standing pattern with random orientations, a nonzero start time and extras."""
    rng = np.random.default_rng(7)
    # one heading from anywhere, turning within contract.MAX_YAW_RATE; each frame's within 0.7 rad of it
    heading = rng.uniform(-np.pi, np.pi) + np.cumsum(rng.uniform(-0.9, 0.9, N_SAMPLES) * MAX_YAW_RATE / RATE_HZ)
    for frame in ("body", "lfoot", "rfoot"):
        for angle in ("roll", "pitch"):  # tilts within 90°, a sole's within 0.35 rad (sloping at most contract.MAX_SLOPE)
            most = 0.5 * np.pi if frame == "body" else 0.35
            columns[f"{frame}_{angle}"] = rng.uniform(-most, most, N_SAMPLES)
        yaw = heading + rng.uniform(-0.7, 0.7)
        columns[f"{frame}_yaw"] = np.remainder(yaw + np.pi, 2 * np.pi) - np.pi  # wrapped into [-π, π)
    columns["t"] = columns["t"] + 3.25
    columns["lfoot_contact"][20:30] = 0.0
    columns["lfoot_z"][20:30] = 0.05
    columns["q_left_elbow"] = rng.normal(size=N_SAMPLES)
    columns["x_user"] = rng.normal(size=N_SAMPLES) * 1e200
    return GaitPattern.from_columns(columns)


def test_round_trip_is_exact(tmp_path, moving):
    path = tmp_path / "walk.mcap"
    write_pattern(moving, path)
    again = read_pattern(path)
    assert_identical(moving, again)
    assert again.source == str(path)


def test_csv_to_mcap_to_csv_is_byte_exact(tmp_path, moving):
    write_pattern(moving, tmp_path / "a.csv")
    write_pattern(read_pattern(tmp_path / "a.csv"), tmp_path / "b.mcap")
    write_pattern(read_pattern(tmp_path / "b.mcap"), tmp_path / "c.csv")
    assert (tmp_path / "a.csv").read_bytes() == (tmp_path / "c.csv").read_bytes()


@pytest.mark.slow
def test_pattern_channel_layout(tmp_path, moving):
    path = tmp_path / "walk.mcap"
    write_pattern(moving, path)
    messages = _messages(path, "/gait/pattern")
    assert len(messages) == N_SAMPLES
    file_schema = json.loads(SCHEMA_FILE.read_text())
    for i, (schema, channel, message) in enumerate(messages):
        assert channel.message_encoding == "json" and schema.encoding == "jsonschema"
        assert json.loads(schema.data) == file_schema
        sample = json.loads(message.data)
        jsonschema.validate(sample, file_schema, cls=jsonschema.Draft202012Validator)
        validate(sample, "gait_sample", str(path))
        assert list(sample) == list(moving.columns)
        assert type(sample["lfoot_contact"]) is int and type(sample["rfoot_contact"]) is int
        assert message.log_time == message.publish_time == round(moving.t[i] * 1e9)
    assert messages[0][2].log_time == 3_250_000_000


@pytest.mark.slow
def test_tf_channel(tmp_path, moving):
    path = tmp_path / "walk.mcap"
    write_pattern(moving, path)
    messages = _messages(path, "/tf")
    assert len(messages) == N_SAMPLES
    for i, (schema, channel, message) in enumerate(messages):
        assert schema.name == "foxglove.FrameTransforms" and schema.encoding == "jsonschema"
        assert channel.message_encoding == "json"
        tf = json.loads(message.data)
        jsonschema.validate(tf, json.loads(schema.data))
        assert [t["child_frame_id"] for t in tf["transforms"]] == ["body", "lfoot", "rfoot"]
        for transform in tf["transforms"]:
            frame = transform["child_frame_id"]
            assert transform["parent_frame_id"] == "world"
            stamp = transform["timestamp"]
            assert stamp["sec"] * 10**9 + stamp["nsec"] == message.log_time
            assert [transform["translation"][a] for a in "xyz"] == [
                moving.columns[f"{frame}_{a}"][i] for a in "xyz"]
            q = np.array([transform["rotation"][a] for a in "xyzw"])
            rpy = [moving.columns[f"{frame}_{a}"][i] for a in ("roll", "pitch", "yaw")]
            expected = Rotation.from_euler("xyz", rpy).as_quat()
            assert np.linalg.norm(q) == pytest.approx(1.0, abs=1e-12)
            assert min(np.abs(q - expected).max(), np.abs(q + expected).max()) < 1e-12


def test_rpy_to_quaternion_matches_scipy():
    rpy = np.random.default_rng(1).uniform(-4, 4, (1000, 3))
    q = rpy_to_quaternion(rpy)
    assert q.shape == (1000, 4)
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-14)
    np.testing.assert_allclose(Rotation.from_quat(q).as_matrix(),
                               Rotation.from_euler("xyz", rpy).as_matrix(), atol=1e-13)


def test_frame_transforms_schema_is_valid():
    jsonschema.Draft202012Validator.check_schema(FRAME_TRANSFORMS_SCHEMA)
    jsonschema.Draft202012Validator.check_schema(load_schema("gait_sample"))


def test_metadata(tmp_path, pattern):
    path = tmp_path / "walk.mcap"
    write_pattern(pattern, path, metadata={"robot": "biped130", "gains": {"k": 2.5}, "steps": 12,
                                           "version": "spoofed"})
    assert read_metadata(path) == {"version": gaitfix.__version__, "robot": "biped130",
                                   "gains": '{"k": 2.5}', "steps": "12"}
    write_pattern(pattern, tmp_path / "plain.mcap")
    assert read_metadata(tmp_path / "plain.mcap") == {"version": gaitfix.__version__}


def test_writing_twice_gives_the_same_bytes(tmp_path, moving):
    for name in ("a.mcap", "b.mcap"):
        write_pattern(moving, tmp_path / name, metadata={"robot": "biped130"})
    assert (tmp_path / "a.mcap").read_bytes() == (tmp_path / "b.mcap").read_bytes()


def test_chunks_are_zstd(tmp_path, pattern):
    path = tmp_path / "walk.mcap"
    write_pattern(pattern, path)
    with open(path, "rb") as stream:
        summary = make_reader(stream).get_summary()
    assert {c.compression for c in summary.chunk_indexes} == {"zstd"}
    assert summary.statistics.message_count == 2 * N_SAMPLES


def test_negative_time_cannot_be_written(tmp_path):
    pattern = GaitPattern.from_columns(standing_columns(t0=-0.1))
    path = tmp_path / "early.mcap"
    with pytest.raises(PatternError) as info:
        write_pattern(pattern, path)
    assert_names(info.value, str(path), 1, "t", "MCAP times are unsigned")
    assert not path.exists() and list(tmp_path.iterdir()) == []


@pytest.mark.slow
@FAST
@given(data=st.data())
def test_any_valid_pattern_round_trips_bit_for_bit(patterns, data):
    pattern = data.draw(patterns(min_t=0.0))
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "p.mcap"
        write_pattern(pattern, path)
        assert_identical(pattern, read_pattern(path))


# -- bad input ----------------------------------------------------------------
def test_contract_violations_name_file_row_column(tmp_path, bad_case, write_raw_mcap):
    cols, row, column, words = bad_case
    path = write_raw_mcap(tmp_path / "walk.mcap", rows_of(cols))
    with pytest.raises(PatternError) as info:
        read_pattern(path)
    assert_names(info.value, str(path), row, column, words)


def test_messages_with_differing_keys(tmp_path, columns, write_raw_mcap):
    samples = rows_of(columns)
    del samples[4]["zmp_y"]
    path = write_raw_mcap(tmp_path / "walk.mcap", samples)
    with pytest.raises(PatternError) as info:
        read_pattern(path)
    assert_names(info.value, str(path), 5, "zmp_y", "fields differ")


@pytest.mark.parametrize("value", ["abc", None, True, [1.0], {"v": 1}, 10**400])
def test_non_numeric_value(tmp_path, columns, write_raw_mcap, value):
    samples = rows_of(columns)
    samples[2]["zmp_x"] = value
    path = write_raw_mcap(tmp_path / "walk.mcap", samples)
    with pytest.raises(PatternError) as info:
        read_pattern(path)
    assert_names(info.value, str(path), 3, "zmp_x", "is not a number")


@pytest.mark.parametrize("payload", [b"{not json", b"[1, 2]", b"\xff\xfe"])
def test_message_that_is_not_a_json_object(tmp_path, columns, write_raw_mcap, payload):
    samples = rows_of(columns)
    samples[6] = payload
    path = write_raw_mcap(tmp_path / "walk.mcap", samples)
    with pytest.raises(PatternError) as info:
        read_pattern(path)
    assert_names(info.value, str(path), 7, None, "message")


def test_truncated_file(tmp_path, pattern):
    path = tmp_path / "walk.mcap"
    write_pattern(pattern, path)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(PatternError, match="truncated") as info:
        read_pattern(path)
    assert str(info.value).startswith(str(path))
    with pytest.raises(PatternError, match="truncated"):
        read_metadata(path)


def test_foreign_mcap(tmp_path, columns, write_raw_mcap):
    path = write_raw_mcap(tmp_path / "camera.mcap", rows_of(columns), topic="/camera/image")
    with pytest.raises(PatternError) as info:
        read_pattern(path)
    assert_names(info.value, str(path), None, None,
                 "not a gaitfix MCAP: no /gait/pattern channel; channels found: /camera/image")
    assert read_metadata(path) == {}


@pytest.mark.parametrize("content", [b"", b"t,zmp_x\n0,0\n", b"\x89MCAP0\r\n", bytes(range(256))])
def test_not_an_mcap_file(tmp_path, content):
    path = tmp_path / "walk.mcap"
    path.write_bytes(content)
    with pytest.raises(PatternError, match="MCAP file") as info:
        read_pattern(path)
    assert str(info.value).startswith(str(path))


def test_missing_file(tmp_path):
    with pytest.raises(InputError, match="cannot read"):
        read_pattern(tmp_path / "nowhere.mcap")


@pytest.mark.slow
@settings(max_examples=150, deadline=None)
@given(cut=st.integers(0, 10**6), flips=st.lists(st.tuples(st.integers(0, 10**6), st.integers(1, 255)),
                                                 max_size=3))
def test_damaged_files_raise_only_pattern_errors(cut, flips):
    """Whatever the damage, the reader returns a valid pattern or raises PatternError."""
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "walk.mcap"
        write_pattern(GaitPattern.from_columns(standing_columns(n=8)), path)
        data = bytearray(path.read_bytes())
        for where, xor in flips:
            data[where % len(data)] ^= xor
        path.write_bytes(bytes(data[: len(data) - cut % 40]))
        for read in (read_pattern, read_metadata):
            try:
                read(path)
            except PatternError as error:
                assert str(error).startswith(str(path))


# -- reading in bounded memory, in log-time order ----------------------------------------------
def _write_samples(path: Path, samples: list[tuple[int, dict | bytes]], statistics: bool = True) -> Path:
    """One /gait/pattern message per (log time [ns], sample) in list order, a /tf message after each."""
    with open(path, "wb") as stream:
        writer = Writer(stream, use_statistics=statistics)
        writer.start()
        schema = writer.register_schema("raw", "jsonschema", b"{}")
        pattern = writer.register_channel("/gait/pattern", "json", schema)
        tf = writer.register_channel("/tf", "json", schema)
        for i, (ns, sample) in enumerate(samples):
            data = sample if isinstance(sample, bytes) else json.dumps(sample).encode()
            writer.add_message(pattern, ns, data, ns, i)
            writer.add_message(tf, ns, b'{"transforms":[]}', ns, i)
        writer.finish()
    return path


def _expected(samples: list[dict], order: list[int]) -> dict[str, np.ndarray]:
    """Columns of ``samples`` taken in ``order``, fields in the first taken one's order."""
    names = list(samples[order[0]])
    return {name: np.array([float(samples[i][name]) for i in order]) for name in names}


def _assert_same_columns(got: dict[str, np.ndarray], expected: dict[str, np.ndarray]) -> None:
    assert list(got) == list(expected)
    for name, values in expected.items():
        assert got[name].dtype == np.float64 and got[name].tobytes() == values.tobytes(), name


def test_messages_are_rows_in_log_time_order_stable(tmp_path, columns):
    """Log times out of file order: rows sorted by log time, equal times kept in file order."""
    samples = rows_of(columns)
    rng = np.random.default_rng(3)
    times = [int(v) for v in rng.integers(0, 12, len(samples)) * 1000]  # many equal times
    samples[int(np.argmin(times))] = dict(reversed(samples[int(np.argmin(times))].items()))
    path = _write_samples(tmp_path / "shuffled.mcap", list(zip(times, samples)))
    order = sorted(range(len(samples)), key=lambda i: (times[i], i))
    assert order != list(range(len(samples)))
    got = read_mcap_columns(path)
    _assert_same_columns(got, _expected(samples, order))
    assert next(iter(got)) == "rfoot_contact"  # the first row's field order, reversed


def test_a_bad_message_is_named_by_its_log_time_row(tmp_path, columns):
    """The error names the lowest bad row in log-time order, not the first bad message in the file."""
    samples = rows_of(columns)
    samples[10]["zmp_x"] = "late in time"
    samples[40]["zmp_y"] = "early in time"
    times = [1000 * i for i in range(len(samples))]
    times[40] = 1500  # between messages 1 and 2: row 3
    path = _write_samples(tmp_path / "shuffled.mcap", list(zip(times, samples)))
    with pytest.raises(PatternError) as info:
        read_mcap_columns(path)
    assert_names(info.value, str(path), 3, "zmp_y", "is not a number")


@pytest.mark.parametrize("count", [None, 0, 1, 7, 50, 51, 10**4])
def test_any_count_hint_gives_the_same_columns(tmp_path, columns, monkeypatch, count):
    """Columns grown by doubling (no or short count) or cut (long count) hold the same values."""
    samples = rows_of(columns)
    samples[5]["body_x"] = 7  # an integer
    path = _write_samples(tmp_path / "walk.mcap", [(1000 * i, s) for i, s in enumerate(samples)])
    monkeypatch.setattr(mcap_reader, "BLOCK", 4)  # columns first sized for 4 samples without a count
    monkeypatch.setattr(mcap_samples, "BLOCK", 4)  # decoded 4 samples at a time
    monkeypatch.setattr(mcap_reader, "summary_count", lambda path: count)
    got = read_mcap_columns(path)
    _assert_same_columns(got, _expected(samples, list(range(len(samples)))))
    assert all(column.base is None for column in got.values())  # no view of a longer buffer


def test_the_count_comes_from_the_summary_statistics(tmp_path, columns):
    samples = [(1000 * i, s) for i, s in enumerate(rows_of(columns))]
    assert mcap_records.summary_count(_write_samples(tmp_path / "a.mcap", samples)) == N_SAMPLES
    no_statistics = _write_samples(tmp_path / "b.mcap", samples, statistics=False)
    assert mcap_records.summary_count(no_statistics) is None
    _assert_same_columns(read_mcap_columns(no_statistics), read_mcap_columns(tmp_path / "a.mcap"))


def test_a_message_before_its_channel_record_is_read(tmp_path, columns):
    """Channels are those of the whole file, as mcap's own reader sees them, whatever their place."""
    samples = rows_of(columns)
    path = tmp_path / "early.mcap"
    with open(path, "wb") as stream:
        writer = Writer(stream)
        writer.start()
        schema = writer.register_schema("raw", "jsonschema", b"{}")
        writer.add_message(1, 0, json.dumps(samples[0]).encode(), 0)  # channel 1 is not defined yet
        assert writer.register_channel("/gait/pattern", "json", schema) == 1
        for i, sample in enumerate(samples[1:], start=1):
            writer.add_message(1, 1000 * i, json.dumps(sample).encode(), 1000 * i)
        writer.finish()
    assert len(_messages(path, "/gait/pattern")) == N_SAMPLES
    _assert_same_columns(read_mcap_columns(path), _expected(samples, list(range(N_SAMPLES))))


@pytest.mark.slow
def test_reading_holds_a_block_not_the_file(tmp_path):
    """20 000 rows: the columns (3.7 MB) plus one block of samples and one chunk, not every message.

    tracemalloc peaks measured: 17.7 MB streaming (the columns, 8192 payloads
    and their floats, a chunk), 46.8 MB holding every message and value
    (the reader before), growing with the rows.
    """
    pattern = GaitPattern.from_columns(standing_columns(n=20_000))
    path = tmp_path / "long.mcap"
    write_pattern(pattern, path)
    tracemalloc.start()
    try:
        got = read_mcap_columns(path)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    _assert_same_columns(got, {name: pattern.columns[name] for name in pattern.columns})
    assert peak < 28e6, f"{peak / 1e6:.1f} MB"


def test_mcap_metadata_refuses_nan_and_leaves_no_file(tmp_path, pattern):
    with pytest.raises(ValueError, match="not JSON compliant"):
        write_pattern(pattern, tmp_path / "w.mcap", metadata={"options": {"speed_kmh": np.nan}})
    assert list(tmp_path.iterdir()) == []
