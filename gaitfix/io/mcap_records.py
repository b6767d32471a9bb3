"""An MCAP file's records, read in bounded memory, and what its summary claims.

The records are streamed front to back with one chunk held at a time
(:func:`records`); the summary's message count is trusted only when it fits
what the file's bytes can hold (:func:`summary_count`). Used by
:mod:`gaitfix.io.mcap_reader`.
"""

from __future__ import annotations

import io
import os
import sys
from collections.abc import Iterator
from typing import IO

from mcap.reader import SeekingReader
from mcap.records import Chunk, McapRecord, Message
from mcap.stream_reader import StreamReader
from mcap.writer import MCAP0_MAGIC

from gaitfix.errors import InputError, PatternError
from gaitfix.io.inputs import open_regular
from gaitfix.io.mcap_chunks import ChunkOpener, record_budget
from gaitfix.io.mcapfile import PATTERN_TOPIC


def cannot_read(source: str, error: OSError) -> InputError:
    return InputError(f"{source}: cannot read: {error.strerror or error}")


class FileBytes:
    """An open file of ``size`` bytes read like :class:`io.BytesIO` of them, without holding them.

    ``read(n)`` returns at most the bytes left: a damaged length field
    inside a record (up to 2**64) gets the short read that ends in mcap's
    ``EndOfFile``, not a buffer of ``n`` bytes (a file's ``read(n)``
    allocates ``n`` first), ``n >= 2**63`` the ``OverflowError`` of
    ``BytesIO`` and ``n < 0`` (a length field too short for the record's
    fields) the rest of the file, so the damage is reported as when the
    file was read whole. Reads of 0 to :data:`FileBytes.SMALL` bytes (the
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


def records(path: str | os.PathLike) -> Iterator[McapRecord]:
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
            reader = StreamReader(FileBytes(stream, size), emit_chunks=True, validate_crcs=True,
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
        raise cannot_read(source, error) from None


def pattern_records(path: str | os.PathLike, ids: set[int]) -> Iterator[Message]:
    """The messages of channels ``ids`` in file order (as :func:`records`)."""
    return (record for record in records(path) if isinstance(record, Message) and record.channel_id in ids)


MESSAGE_RECORD_BYTES = 31
"""Least bytes of a Message record: opcode 1, length 8, channel id 2, sequence 4, two times 8 + 8."""
FIELD_BYTES = 6
"""Least bytes of a JSON object's member: ``"k":0`` and a comma (an object of F fields is at least 6 F bytes)."""


def summary_count(path: str | os.PathLike) -> int | None:
    """The ``/gait/pattern`` message count of the file's summary statistics, if it can be true.

    Read with mcap's :class:`~mcap.reader.SeekingReader` (footer and
    summary section only, on :class:`FileBytes`: a damaged field length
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
        file that cannot be read (:func:`records` then says why).
    """
    try:
        with open_regular(path) as stream:
            size = os.fstat(stream.fileno()).st_size
            summary = SeekingReader(FileBytes(stream, size), record_size_limit=size).get_summary()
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


def record_room(path: str | os.PathLike) -> int:
    """The most bytes of records the file can hold (:func:`~gaitfix.io.mcap_chunks.record_budget` of its size;
    of an empty file if it cannot be read: :func:`records` then says why)."""
    try:
        return record_budget(os.stat(path).st_size)
    except OSError:
        return record_budget(0)
