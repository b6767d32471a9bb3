"""Reading gait patterns from MCAP (the layout of :mod:`gaitfix.io.mcapfile`).

Reading streams the records (one chunk held at a time), drops the other
channels' messages as they come and decodes the samples a block at a time
into float64 columns allocated once: the memory is the columns (8 bytes a
value) plus one chunk and one block of samples, not the file's messages.
"""

from __future__ import annotations

import array
import io
import json
import math
import os
import sys
from collections.abc import Iterator
from typing import IO, Any

import numpy as np
from mcap.reader import SeekingReader
from mcap.records import Channel, Chunk, McapRecord, Message, Metadata
from mcap.stream_reader import StreamReader
from mcap.writer import MCAP0_MAGIC

from gaitfix.errors import InputError, PatternError
from gaitfix.io.csvfile import BLOCK, to_pattern
from gaitfix.io.inputs import open_regular
from gaitfix.io.mcap_chunks import ChunkOpener, record_budget
from gaitfix.io.mcapfile import METADATA_NAME, PATTERN_TOPIC
from gaitfix.pattern.gait_pattern import GaitPattern


def _cannot_read(source: str, error: OSError) -> InputError:
    return InputError(f"{source}: cannot read: {error.strerror or error}")


class _FileBytes:
    """An open file of ``size`` bytes read like :class:`io.BytesIO` of them, without holding them.

    ``read(n)`` returns at most the bytes left: a damaged length field
    inside a record (up to 2**64) gets the short read that ends in mcap's
    ``EndOfFile``, not a buffer of ``n`` bytes (a file's ``read(n)``
    allocates ``n`` first), ``n >= 2**63`` the ``OverflowError`` of
    ``BytesIO`` and ``n < 0`` (a length field too short for the record's
    fields) the rest of the file, so the damage is reported as when the
    file was read whole. Reads of 0 to :data:`_FileBytes.SMALL` bytes (the
    fields, read one by one) go straight to the file.
    """

    SMALL = 1 << 16

    def __init__(self, stream: IO[bytes], size: int):
        self._stream = stream
        self._size = size

    def read(self, n: int = -1) -> bytes:
        if n < 0:
            return self._stream.read()
        if n > self.SMALL:
            if n > sys.maxsize:
                raise OverflowError("cannot fit 'int' into an index-sized integer")
            n = min(n, max(0, self._size - self._stream.tell()))
        return self._stream.read(n)

    def seek(self, offset: int, whence: int = io.SEEK_SET) -> int:
        return self._stream.seek(offset, whence)


def _records(path: str | os.PathLike) -> Iterator[McapRecord]:
    """The file's records front to back, each chunk's records in its place.

    mcap's :class:`~mcap.stream_reader.StreamReader` on the open file (CRCs
    checked; a record cannot be longer than the file, so a damaged length
    field fails fast), its chunks opened by
    :class:`~gaitfix.io.mcap_chunks.ChunkOpener` (within the file's record
    budget, records one at a time): it holds one chunk at a time (~1 MiB
    uncompressed, :class:`~gaitfix.io.mcapfile.McapWriter`), whatever the
    file's size or claims.

    Raises:
        InputError: The file cannot be read.
        PatternError: Not an MCAP file or truncated (before the first
            record); damaged or a chunk beyond bounds (when it is reached:
            the caller has seen the records before it).
    """
    source = str(path)
    try:
        with open_regular(path) as stream:
            size = os.fstat(stream.fileno()).st_size
            head, tail = stream.read(len(MCAP0_MAGIC)), b""
            if size >= 2 * len(MCAP0_MAGIC):
                stream.seek(-len(MCAP0_MAGIC), io.SEEK_END)
                tail = stream.read(len(MCAP0_MAGIC))
            if head != MCAP0_MAGIC:
                raise PatternError("not an MCAP file (it does not start with the MCAP magic bytes)", source)
            if tail != MCAP0_MAGIC:
                raise PatternError("truncated MCAP file (no end magic; was the writer interrupted?)", source)
            stream.seek(0)
            reader = StreamReader(_FileBytes(stream, size), emit_chunks=True, validate_crcs=True,
                                  record_size_limit=size)
            chunks = ChunkOpener(source, size)
            try:
                for record in reader.records:
                    if isinstance(record, Chunk):
                        yield from chunks.records(record, stream.tell())
                    else:
                        yield record
            except (OSError, PatternError):
                raise  # cannot read, below; a chunk beyond bounds (ChunkOpener)
            except Exception as error:  # mcap, zstd, lz4, struct and unicode errors on damaged input
                raise PatternError(f"truncated or damaged MCAP file ({type(error).__name__}: {error})",
                                   source) from None
    except OSError as error:
        raise _cannot_read(source, error) from None


def _pattern_records(path: str | os.PathLike, ids: set[int]) -> Iterator[Message]:
    """The messages of channels ``ids`` in file order (as :func:`_records`)."""
    return (record for record in _records(path) if isinstance(record, Message) and record.channel_id in ids)


MESSAGE_RECORD_BYTES = 31
"""Least bytes of a Message record: opcode 1, length 8, channel id 2, sequence 4, two times 8 + 8."""
FIELD_BYTES = 6
"""Least bytes of a JSON object's member: ``"k":0`` and a comma (an object of F fields is at least 6 F bytes)."""


def _summary_count(path: str | os.PathLike) -> int | None:
    """The ``/gait/pattern`` message count of the file's summary statistics, if it can be true.

    Read with mcap's :class:`~mcap.reader.SeekingReader` (footer and
    summary section only, on :class:`_FileBytes`: a damaged field length
    allocates no more than the file). Trusted if the statistics add up
    (``message_count`` is the sum of ``channel_message_counts``) and the
    count fits the file: ``count * 31 <= min(file size + sum of the chunks'
    uncompressed sizes, record budget)`` [bytes] (:data:`MESSAGE_RECORD_BYTES`,
    :func:`~gaitfix.io.mcap_chunks.record_budget`: what the chunks claim is
    not believed beyond what the file's bytes can hold). It only
    sizes the columns (they grow when it is short, are cut when it is
    long), so a wrong count costs memory or time, never a different result.

    Returns:
        The count, or None: no summary, no statistics, not credible, or a
        file that cannot be read (:func:`_records` then says why).
    """
    try:
        with open_regular(path) as stream:
            size = os.fstat(stream.fileno()).st_size
            summary = SeekingReader(_FileBytes(stream, size), record_size_limit=size).get_summary()
    except Exception:  # OSError, and anything mcap raises on a damaged footer or summary
        return None
    if summary is None or summary.statistics is None:
        return None
    counts = summary.statistics.channel_message_counts
    count = sum(counts.get(cid, 0) for cid, ch in summary.channels.items() if ch.topic == PATTERN_TOPIC)
    room = min(size + sum(index.uncompressed_size for index in summary.chunk_indexes), record_budget(size))
    if summary.statistics.message_count != sum(counts.values()) or count * MESSAGE_RECORD_BYTES > room:
        return None
    return count


def _room(path: str | os.PathLike) -> int:
    """The most bytes of records the file can hold (:func:`~gaitfix.io.mcap_chunks.record_budget` of its size;
    of an empty file if it cannot be read: :func:`_records` then says why)."""
    try:
        return record_budget(os.stat(path).st_size)
    except OSError:
        return record_budget(0)


def _pattern_channels(channels: dict[int, Channel], source: str) -> set[int]:
    """Ids of the ``/gait/pattern`` channels; there must be one, JSON-encoded."""
    ids = {cid for cid, ch in channels.items() if ch.topic == PATTERN_TOPIC}
    if not ids:
        found = ", ".join(sorted({ch.topic for ch in channels.values()})) or "none"
        raise PatternError(
            f"not a gaitfix MCAP: no {PATTERN_TOPIC} channel; channels found: {found}", source)
    for cid in ids:
        if channels[cid].message_encoding != "json":
            raise PatternError(f"{PATTERN_TOPIC} has message encoding "
                               f"{channels[cid].message_encoding!r}, expected 'json'", source)
    return ids


def _no_messages(source: str) -> PatternError:
    return PatternError(f"the {PATTERN_TOPIC} channel has no messages", source)


def _decode_sample(data: bytes, source: str, row: int) -> dict[str, Any]:
    try:
        sample = json.loads(data)
    except (ValueError, RecursionError) as error:
        raise PatternError(f"message is not valid JSON ({error})", source, row) from None
    if not isinstance(sample, dict):
        kind = type(sample).__name__
        raise PatternError(f"message is a JSON {kind}, expected an object", source, row)
    return sample


def _number(value: Any, source: str, row: int, column: str) -> float:
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        try:
            return float(value)
        except OverflowError:
            pass
    raise PatternError(f"{json.dumps(value)[:40]} is not a number", source, row, column)


_FLOAT = frozenset({float})
_NUMBERS = frozenset({float, int})  # not bool: type(True) is bool


class _SampleColumns:
    """``/gait/pattern`` payloads decoded a block at a time into float64 columns, each at its row.

    Payloads are held until :data:`~gaitfix.io.csvfile.BLOCK` of them, then
    decoded (a JSON object with the first sample's fields, numbers) and
    moved into the columns: the Python objects held are one block's. The
    columns are allocated once for ``capacity`` rows, doubled if a row lies
    beyond, never for more samples than the file can hold: a sample of F
    fields is a message of at least ``31 + 6 F`` bytes
    (:data:`MESSAGE_RECORD_BYTES`, :data:`FIELD_BYTES`), and the file holds
    at most ``room`` bytes of records. A bad sample does not raise at once (the file may yet turn out
    damaged, an error that comes first; rows out of file order may bring a
    lower bad row later): the error of the lowest bad row is kept, higher
    rows are no longer decoded, and :meth:`columns` raises it.

    Args:
        source: File name for errors.
        capacity: Rows to allocate.
        room: The most bytes of records the file holds
            (:func:`~gaitfix.io.mcap_chunks.record_budget` of its size).
        names: The fields in column order; None: those of the first sample
            added, which must be row 0.
    """

    def __init__(self, source: str, capacity: int, room: int, names: list[str] | None = None):
        self.source = source
        self._capacity = capacity
        self._room = room
        self._most = capacity
        self._names: list[str] = []
        self._fields: set[str] = set()
        self._arrays: list[np.ndarray] | None = None
        self._pending: list[tuple[int, bytes]] = []
        self._error: PatternError | None = None
        self._error_row: float = math.inf
        if names is not None:
            self._start(names)

    def _start(self, names: list[str]) -> None:
        self._names, self._fields = names, set(names)
        self._most = max(1, self._room // (MESSAGE_RECORD_BYTES + FIELD_BYTES * len(names)))
        self._capacity = min(self._capacity, self._most)
        self._arrays = [np.empty(self._capacity) for _ in names]

    def add(self, row: int, data: bytes) -> None:
        """Queue the payload of 0-based ``row``; decoded with the block it completes."""
        if row < self._error_row:
            self._pending.append((row, data))
            if len(self._pending) >= BLOCK:
                self._flush()

    def _fail(self, row: int, error: PatternError) -> None:
        if row < self._error_row:
            self._error, self._error_row = error, row

    def _flush(self) -> None:
        pending, self._pending = self._pending, []
        if self._arrays is None and pending:
            row, data = pending[0]
            try:
                self._start(list(_decode_sample(data, self.source, row + 1)))
            except PatternError as error:
                self._fail(row, error)
                return
        rows, values = [], []
        for row, data in pending:
            if row < self._error_row:
                try:
                    values.append(self._values(data, row + 1))
                except PatternError as error:
                    self._fail(row, error)
                    continue
                rows.append(row)
        if rows:
            self._store(rows, values)

    def _values(self, data: bytes, row: int) -> list:
        """One sample's values in column order, as floats (``row`` 1-based, for errors)."""
        sample = _decode_sample(data, self.source, row)
        if sample.keys() != self._fields:
            odd = sorted(set(sample) ^ self._fields)
            raise PatternError(f"fields differ from the first message's (extra or missing: "
                               f"{', '.join(odd)})", self.source, row, odd[0])
        values = list(map(sample.__getitem__, self._names))
        kinds = set(map(type, values))
        if kinds <= _FLOAT:  # JSON floats, as they are
            return values
        if kinds <= _NUMBERS:  # and integers (contact flags): float(), as _number does
            try:
                return list(map(float, values))
            except OverflowError:
                pass  # an integer beyond float64: _number names it
        return [_number(value, self.source, row, name) for value, name in zip(values, self._names)]

    def _store(self, rows: list[int], values: list[list]) -> None:
        """Python floats ``values[k]`` (one list per sample) into the columns at ``rows[k]``."""
        top = max(rows)
        if top >= self._capacity:
            self._grow(top + 1)
        block = np.array(values, dtype=np.float64).reshape(len(values), len(self._names))
        at = np.array(rows, dtype=np.intp)
        for j, column in enumerate(self._arrays):
            column[at] = block[:, j]

    def _grow(self, need: int) -> None:
        """At least double the capacity, one column at a time, up to the samples the file can hold.

        Raises:
            PatternError: ``need`` samples of the first one's fields cannot fit in the file.
        """
        if need > self._most:
            size = MESSAGE_RECORD_BYTES + FIELD_BYTES * len(self._names)
            raise PatternError(f"{need} samples of {len(self._names)} fields would take at least {need * size} "
                               f"bytes of records, more than the {self._room} bytes the file can hold "
                               "(a decompression bomb or a damaged file)", self.source, need)
        capacity = min(max(need, 2 * self._capacity), self._most)
        for j in range(len(self._arrays)):
            grown = np.empty(capacity)
            grown[: self._capacity] = self._arrays[j]
            self._arrays[j] = grown
        self._capacity = capacity

    def columns(self, count: int) -> dict[str, np.ndarray]:
        """The columns of rows 0..count-1 (``count >= 1`` rows added), each of shape (count,).

        Raises:
            PatternError: The lowest bad row's error (bad JSON, differing fields, not a number).
        """
        self._flush()
        if self._error is not None:
            raise self._error
        arrays, self._arrays = self._arrays, None
        columns = {}
        for j, name in enumerate(self._names):
            column, arrays[j] = arrays[j], None  # a cut column is copied; the long one is freed at once
            columns[name] = column if len(column) == count else column[:count].copy()
        return columns


def _sorted_columns(path: str | os.PathLike, ids: set[int], source: str) -> dict[str, np.ndarray]:
    """The samples of channels ``ids`` in log-time order (stable), in two passes over the file.

    The first collects the log times [ns] (8 bytes a message) and the
    payload of the first message in that order (the least log time, first
    in the file among equal ones: it fixes the column order); the second
    puts each message at its row, its position in the stable sort of the
    log times.
    """
    times = array.array("Q")
    first, least = b"", 2**64
    for message in _pattern_records(path, ids):
        if message.log_time < least:
            first, least = message.data, message.log_time
        times.append(message.log_time)
    if not times:
        raise _no_messages(source)
    order = np.argsort(np.frombuffer(times, dtype=np.uint64), kind="stable")
    rank = np.empty(len(order), dtype=np.intp)
    rank[order] = np.arange(len(order))
    del order, times
    samples = _SampleColumns(source, len(rank), _room(path), list(_decode_sample(first, source, 1)))
    for row, message in zip(rank.tolist(), _pattern_records(path, ids)):
        samples.add(row, message.data)
    return samples.columns(len(rank))


def read_mcap(path: str | os.PathLike) -> GaitPattern:
    """Read the ``/gait/pattern`` channel of an MCAP file.

    Args:
        path: The ``.mcap`` file.

    Raises:
        PatternError: Not an MCAP file, truncated, no ``/gait/pattern``
            channel, messages with differing fields or non-numeric values,
            or any contract violation; names the file and, where it applies,
            the 1-based sample (row) and the field (column).
    """
    return to_pattern(read_mcap_columns(path), str(path))


def read_mcap_columns(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """The ``/gait/pattern`` fields as columns, before the contract checks (errors as :func:`read_mcap`).

    Rows are the messages in log-time order (stable: file order among equal
    times), columns the first one's fields in its order. One pass over the
    records (:func:`_records`) in file order: ``/tf`` and other channels'
    messages are dropped as they come, the samples are decoded a block at a
    time into columns allocated for the summary statistics' count (or grown
    from :data:`~gaitfix.io.csvfile.BLOCK` rows by doubling). Memory:
    the columns (8 bytes a value) plus one chunk and one block of samples.
    A file whose log times decrease somewhere, or whose channel records
    would assign messages differently once all are read (a channel defined
    after its messages, or redefined), is read again in log-time order
    (:func:`_sorted_columns`).
    """
    source = str(path)
    capacity = _summary_count(path)
    samples: _SampleColumns | None = _SampleColumns(source, BLOCK if capacity is None else capacity, _room(path))
    channels: dict[int, Channel] = {}
    current: set[int] = set()  # /gait/pattern channel ids so far
    taken: set[int] = set()  # channel ids of the messages taken as samples ...
    skipped: set[int] = set()  # ... and of the others
    count = last = 0
    for record in _records(path):
        if isinstance(record, Message):
            if record.channel_id in current:
                taken.add(record.channel_id)
                if record.log_time < last:
                    samples = None  # out of log-time order: read again sorted
                elif samples is not None:
                    samples.add(count, record.data)
                last = record.log_time
                count += 1
            else:
                skipped.add(record.channel_id)
        elif isinstance(record, Channel):
            channels[record.id] = record
            (current.add if record.topic == PATTERN_TOPIC else current.discard)(record.id)
    ids = _pattern_channels(channels, source)
    if samples is not None and taken <= ids and not skipped & ids:
        if count == 0:
            raise _no_messages(source)
        return samples.columns(count)
    samples = None  # its columns freed before they are made again
    return _sorted_columns(path, ids, source)


def read_metadata(path: str | os.PathLike) -> dict[str, str]:
    """The ``gaitfix`` metadata record of an MCAP file (empty if it has none).

    Reads the whole file (:func:`_records`), so damage anywhere is reported.

    Args:
        path: The ``.mcap`` file.

    Returns:
        Key to string value, as written (non-string values are JSON text).

    Raises:
        InputError: The file cannot be read.
        PatternError: Not an MCAP file, truncated, or damaged.
    """
    merged: dict[str, str] = {}
    for record in _records(path):
        if isinstance(record, Metadata) and record.name == METADATA_NAME:
            merged.update(record.metadata)
    return merged
