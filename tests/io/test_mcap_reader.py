"""Hostile MCAP files: claims the file's bytes cannot hold, decompression bombs, random damage.

Whatever a file says, reading it costs memory and time bounded by its size
(:mod:`gaitfix.io.mcap_chunks`), and ends in a pattern or one PatternError
naming the file (and the chunk).
"""

from __future__ import annotations

import functools
import struct
import subprocess
import sys
import tempfile
import time
import zlib
from pathlib import Path

import mcap.writer
import pytest
from conftest import standing_columns, traced_peak
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mcap.data_stream import RecordBuilder
from mcap.records import Channel, Chunk, DataEnd, Footer, Header, Message, Schema
from mcap.writer import MCAP0_MAGIC, CompressionType

from gaitfix.errors import PatternError
from gaitfix.io import mcap_reader, mcap_records, mcap_samples, read_metadata, read_pattern, write_pattern
from gaitfix.io.mcap_chunks import BUDGET_FLOOR, MAX_COMPRESSION_RATIO, record_budget
from gaitfix.io.mcap_reader import read_mcap_columns
from gaitfix.io.mcapfile import open_mcap_writer
from gaitfix.pattern.gait_pattern import GaitPattern

ROOT = Path(__file__).parents[2]


def _rle_zstd(total: int) -> bytes:
    """A zstd frame inflating to ``total`` zero bytes in RLE blocks (4 bytes per 128 KiB), no content size."""
    out = bytearray(struct.pack("<I", 0xFD2FB528)) + bytes([0x00, 0x38])  # no content size; window 128 KiB
    left = total
    while left:
        n = min(128 << 10, left)
        left -= n
        out += struct.pack("<I", (not left) | (1 << 1) | (n << 3))[:3] + b"\0"  # last?, RLE, size; the byte
    return bytes(out)


def _records_file(path: Path, records: list) -> Path:
    """An MCAP file of ``records`` between a header and a data end, footer and magic (no summary)."""
    builder = RecordBuilder()
    Header(profile="", library="hostile").write(builder)
    for record in records:
        record.write(builder)
    DataEnd(0).write(builder)
    Footer(summary_start=0, summary_offset_start=0, summary_crc=0).write(builder)
    path.write_bytes(MCAP0_MAGIC + builder.end() + MCAP0_MAGIC)
    return path


def _chunk(data: bytes, compression: str, claim: int, crc: int = 0) -> Chunk:
    return Chunk(compression=compression, data=data, message_start_time=0, message_end_time=0,
                 uncompressed_crc=crc, uncompressed_size=claim)


def _bomb(path: Path, total: int = 2 << 30) -> Path:
    """A 64 kB file whose one zstd chunk claims, and inflates to, ``total`` bytes of empty records."""
    return _records_file(path, [_chunk(_rle_zstd(total), "zstd", total)])


def _pattern(n: int = 40) -> GaitPattern:
    return GaitPattern.from_columns(standing_columns(n=n))


def _claiming(path: Path, pattern: GaitPattern, count: int, compression=CompressionType.ZSTD,
              crcs: bool = True) -> Path:
    """A valid gaitfix MCAP of ``pattern`` whose summary claims ``count`` /gait/pattern messages, with chunk
    indexes claiming room for them (so the claim adds up against the chunks' sizes)."""
    real = mcap.writer.ChunkIndex
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(mcap.writer, "ChunkIndex", lambda **kw: real(**{**kw, "uncompressed_size": min(64 * count, 2**64 - 1)}))
        patch.setattr(mcap.writer.Writer, "__init__", _with_options(compression=compression, enable_crcs=crcs,
                                                                    enable_data_crcs=crcs))
        with open_mcap_writer(path) as writer:
            writer.write(pattern)
            statistics = writer._writer._Writer__statistics
            statistics.channel_message_counts[writer._sample_channel] = count
            statistics.message_count = sum(statistics.channel_message_counts.values())
    return path


def _with_options(**ours):
    init = mcap.writer.Writer.__init__

    def __init__(self, stream, **options):
        init(self, stream, **{**options, **ours})
    return __init__


# -- a count the file cannot hold ------------------------------------------------------------------
@pytest.mark.parametrize("count", [2**34, 2**40])
def test_a_summary_claiming_more_samples_than_the_file_holds_is_not_believed(tmp_path, count):
    """2**34 samples claimed (main: 'Unable to allocate 128 GiB', exit 4): read as the file is, in its size."""
    pattern = _pattern()
    path = _claiming(tmp_path / "claims.mcap", pattern, count)
    got, peak = traced_peak(lambda: read_pattern(path))
    assert list(got.columns) == list(pattern.columns)
    for name, values in pattern.columns.items():
        assert got.columns[name].tobytes() == values.tobytes(), name
    assert peak < 64e6, f"{peak / 1e6:.1f} MB for a {path.stat().st_size}-byte file"


def test_the_count_is_bounded_by_the_record_budget(tmp_path):
    path = _claiming(tmp_path / "claims.mcap", _pattern(), 2**34)
    assert mcap_records.summary_count(path) is None
    honest = tmp_path / "honest.mcap"
    write_pattern(_pattern(), honest)
    assert mcap_records.summary_count(honest) == 40


def test_samples_beyond_what_the_file_holds_are_a_pattern_error(tmp_path, monkeypatch):
    """The columns never grow past the samples the file's bytes can hold (31 + 6 F bytes each)."""
    path = tmp_path / "walk.mcap"
    write_pattern(_pattern(), path)
    monkeypatch.setattr(mcap_records, "record_budget", lambda size: 10 * (31 + 6 * 23))  # 10 samples of 23 fields
    monkeypatch.setattr(mcap_reader, "summary_count", lambda path: None)
    monkeypatch.setattr(mcap_reader, "BLOCK", 4)
    monkeypatch.setattr(mcap_samples, "BLOCK", 4)
    with pytest.raises(PatternError, match=r"row 12: 12 samples of 23 fields would take at least 2028 bytes of records, more than the 1690 "):
        read_mcap_columns(path)


# -- decompression bombs ---------------------------------------------------------------------------
_MEASURED = ("import atexit, re, runpy, sys; atexit.register(lambda: print('peak', re.search(r'VmHWM:\\s*(\\d+)', "
             "open('/proc/self/status').read()).group(1))); sys.argv[0] = 'gaitfix'; "
             "runpy.run_module('gaitfix.cli', run_name='__main__')")
"""``python -m gaitfix.cli`` printing its own peak resident memory [kB] on stdout as it exits (VmHWM: of
this program alone; ``ru_maxrss`` keeps the forking parent's across exec)."""


def _run_reader(path: Path, timeout: float) -> tuple[subprocess.CompletedProcess, float, float]:
    """``gaitfix convert path out.csv`` in a child: its result, seconds and peak resident memory [MB]."""
    start = time.monotonic()
    done = subprocess.run([sys.executable, "-c", _MEASURED, "convert", str(path), str(path.with_suffix(".csv"))],
                          capture_output=True, text=True, timeout=timeout, cwd=ROOT)
    seconds = time.monotonic() - start
    peak = float(done.stdout.split("peak")[-1]) / 1024
    return done, seconds, peak


@pytest.mark.slow
def test_a_64_kB_zip_bomb_is_rejected_at_once(tmp_path):
    """A 64 kB chunk inflating to 2 GiB (main: 2.1 GB of memory, no answer in 90 s): exit 2, one line naming
    the file and the chunk, in seconds and without inflating it."""
    path = _bomb(tmp_path / "bomb.mcap")
    assert path.stat().st_size < 70_000
    done, seconds, peak = _run_reader(path, timeout=60)
    assert done.returncode == 2, done.stderr
    lines = done.stderr.splitlines()
    assert len(lines) == 1, done.stderr
    assert lines[0].startswith(f"gaitfix: {path}: chunk 1 (ending at byte ")
    assert "claims 2147483648 decompressed bytes" in lines[0] and "decompression bomb" in lines[0]
    assert seconds < 20
    assert peak < 200, f"{peak:.0f} MB"


@pytest.mark.slow
def test_bombs_within_the_budget_cost_bounded_time_and_memory(tmp_path):
    """As many 4 MiB bomb chunks as the budget takes, then one more: the reader inflates one chunk at a time
    and stops at the budget, whatever the number of chunks."""
    size = 9 * (466_033)  # 4 MiB of empty 9-byte records
    chunks = [_chunk(_rle_zstd(size), "zstd", size) for _ in range(60)]
    path = _records_file(tmp_path / "bombs.mcap", chunks)
    assert record_budget(path.stat().st_size) < 60 * size
    done, seconds, peak = _run_reader(path, timeout=120)
    assert done.returncode == 2, done.stderr
    assert len(done.stderr.splitlines()) == 1 and "decompression bomb" in done.stderr, done.stderr
    assert seconds < 60
    assert peak < 200, f"{peak:.0f} MB"


def test_the_budget():
    assert record_budget(0) == BUDGET_FLOOR
    assert record_budget(10**6) == MAX_COMPRESSION_RATIO * 10**6 + BUDGET_FLOOR
    for name in ("biped130_walk_4kmh.mcap", "biped130_run_6kmh.mcap"):  # real files: far within it
        path = ROOT / "samples" / "patterns" / name
        assert mcap_records.summary_count(path) is not None
        read_pattern(path)


def _messages(count: int, data: bytes = b"{}") -> bytes:
    builder = RecordBuilder()
    Schema(id=1, name="raw", encoding="jsonschema", data=b"{}").write(builder)
    Channel(id=1, schema_id=1, topic="/x", message_encoding="json", metadata={}).write(builder)
    for i in range(count):
        Message(channel_id=1, sequence=i, log_time=i, publish_time=i, data=data).write(builder)
    return builder.end()


@pytest.mark.parametrize("compression", ["zstd", "lz4", ""])
@pytest.mark.parametrize("claim_delta, words", [(-1, "decompresses to more bytes than the"),
                                                (+1, "decompresses to only")])
def test_a_chunk_inflating_to_other_than_its_claim(tmp_path, compression, claim_delta, words):
    """Decompression stops one byte past the claim; fewer bytes than claimed is damage too."""
    import lz4.frame
    import zstandard

    records = _messages(50)
    data = {"zstd": zstandard.compress, "lz4": lz4.frame.compress, "": bytes}[compression](records)
    path = _records_file(tmp_path / "odd.mcap", [_chunk(data, compression, len(records) + claim_delta)])
    with pytest.raises(PatternError, match=rf"^{path}: chunk 1 \(ending at byte \d+, "
                                           rf"{compression or 'uncompressed'}\): {words}"):
        read_pattern(path)


def test_a_chunk_failing_its_crc(tmp_path):
    records = _messages(3)
    path = _records_file(tmp_path / "crc.mcap", [_chunk(records, "", len(records), zlib.crc32(records) ^ 1)])
    with pytest.raises(PatternError, match="chunk 1 .*fail their CRC"):
        read_pattern(path)


def test_a_chunk_of_unknown_compression(tmp_path):
    path = _records_file(tmp_path / "bz.mcap", [_chunk(b"x" * 10, "bz2", 10)])
    with pytest.raises(PatternError, match="unknown compression 'bz2'; valid: zstd, lz4, none"):
        read_pattern(path)


@pytest.mark.slow
@pytest.mark.parametrize("compression", [CompressionType.LZ4, CompressionType.NONE, CompressionType.ZSTD])
def test_every_compression_reads_as_written(tmp_path, compression):
    pattern = _pattern(3000)  # several chunks
    path = _claiming(tmp_path / "walk.mcap", pattern, 3000, compression)
    got = read_pattern(path)
    for name, values in pattern.columns.items():
        assert got.columns[name].tobytes() == values.tobytes(), name


# -- random damage ---------------------------------------------------------------------------------
@functools.cache
def _small_file(compression: CompressionType, crcs: bool, count: int) -> bytes:
    """6 samples in a file claiming ``count``; without CRCs, damage reaches the parsers."""
    with tempfile.TemporaryDirectory() as folder:
        path = _claiming(Path(folder) / "walk.mcap", _pattern(6), count, compression, crcs)
        return path.read_bytes()


@pytest.mark.slow
@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(compression=st.sampled_from([CompressionType.ZSTD, CompressionType.LZ4, CompressionType.NONE]),
       crcs=st.booleans(), count=st.sampled_from([6, 2**20, 2**34, 2**40]), cut=st.integers(0, 60),
       edits=st.lists(st.tuples(st.integers(8, 10**6), st.binary(min_size=1, max_size=9)), max_size=4),
       claims=st.lists(st.sampled_from([0, 1, 2**31, 2**34, 2**63, 2**64 - 1]), max_size=2))
def test_hostile_edits_raise_only_pattern_errors(compression, crcs, count, cut, edits, claims):
    """A summary claiming up to 2**40 samples, bytes overwritten anywhere after the magic (lengths, counts,
    sizes set to huge values), the end cut: a pattern or one PatternError naming the file; never another
    exception, in bounded memory."""
    data = bytearray(_small_file(compression, crcs, count))
    for where, new in edits:
        at = where % (len(data) - 8)
        data[at:at + len(new)] = new
    for k, claim in enumerate(claims):  # a length or size field: 8 bytes little-endian
        at = 9 + (k * 97) % (len(data) - 24)
        data[at:at + 8] = claim.to_bytes(8, "little")
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "walk.mcap"
        path.write_bytes(bytes(data[: len(data) - cut]))
        for read in (read_pattern, read_metadata):
            error, peak = traced_peak(lambda: _error_of(read, path))
            if error is not None:
                assert str(error).startswith(str(path)) and "\n" not in str(error)
            assert peak < 64e6


def _error_of(read, path: Path) -> PatternError | None:
    try:
        read(path)
    except PatternError as error:
        return error
    return None


def test_a_chunk_record_running_past_its_end(tmp_path):
    records = bytearray(_messages(2))
    records[-40:-32] = (10**6).to_bytes(8, "little")  # somewhere in the last message: its length field or not
    path = _records_file(tmp_path / "long.mcap", [_chunk(bytes(records), "", len(records))])
    with pytest.raises(PatternError, match=rf"^{path}: "):
        read_pattern(path)
