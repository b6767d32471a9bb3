"""MCAP chunks opened within bounds: a file cannot make gaitfix inflate more than its bytes can hold.

A chunk record says how many bytes its records take once decompressed
(``uncompressed_size``), and zstd can encode 128 KiB in 4 bytes: a 64 kB file
can claim, and inflate to, 2 GiB of 9-byte records, whose parsing alone takes
minutes. mcap's own reader allocates what the chunk claims (zstd), or
whatever the data inflates to (lz4), and lists all the chunk's records at
once. Here:

- the claims of all chunks together are bounded by :func:`record_budget` of
  the file's size (:data:`MAX_COMPRESSION_RATIO` times it, plus
  :data:`BUDGET_FLOOR`), checked before a chunk is decompressed;
- a chunk is decompressed in pieces and no further than its claim, and must
  inflate to exactly its claim;
- its records are yielded one at a time.

So memory is one chunk (at most its claim) and time is proportional to the
budget, whatever the file says.
"""

from __future__ import annotations

import io
import zlib
from collections.abc import Iterator

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, McapRecord, Message, Schema

from gaitfix.errors import PatternError

MAX_COMPRESSION_RATIO = 200
"""Decompressed bytes per byte of file that a file's chunks may hold together. gaitfix's own files hold
10–16 (a walk) and 47 (a pattern at rest, every sample the same but its time); a file holding more than
4 times the most compressible is taken for a decompression bomb."""
BUDGET_FLOOR = 4 << 20
"""[bytes] Decompressed bytes any file may hold, whatever its size (4 chunks of gaitfix's 1 MiB)."""
PIECE = 1 << 20
"""[bytes] Decompressed at a time: a chunk is never inflated past its claim by more than this."""
RECORD_HEADER_BYTES = 9
"""Opcode (1 byte) and length (8 bytes) before every record's fields."""


def record_budget(file_size: int) -> int:
    """The most decompressed record bytes [bytes] a file of ``file_size`` bytes is taken to hold.

    ``MAX_COMPRESSION_RATIO * file_size + BUDGET_FLOOR``: the records outside
    chunks are within the file, those inside within the ratio.
    """
    return MAX_COMPRESSION_RATIO * file_size + BUDGET_FLOOR


class ChunkOpener:
    """Opens a file's chunks one after the other, within the file's :func:`record_budget`.

    Args:
        source: File name for errors.
        file_size: The file's size [bytes].
        validate_crc: Check each chunk's ``uncompressed_crc`` (when not 0).
    """

    def __init__(self, source: str, file_size: int, validate_crc: bool = True):
        self.source = source
        self.file_size = file_size
        self.validate_crc = validate_crc
        self.left = record_budget(file_size)
        self.count = 0

    def records(self, chunk: Chunk, end: int) -> Iterator[McapRecord]:
        """The channels, schemas and messages of ``chunk`` in their order (other records skipped).

        Args:
            chunk: The chunk record, its data still compressed.
            end: The file offset [bytes] just past the chunk record (for errors).

        Raises:
            PatternError: The chunk claims more than the budget left, inflates to
                more or fewer bytes than it claims, fails its CRC, uses an
                unknown compression or holds a record that runs past its end;
                names the file, the chunk (1-based) and where it ends.
        """
        self.count += 1
        claim = chunk.uncompressed_size
        if claim > self.left:
            self._fail(chunk, f"claims {claim} decompressed bytes from {len(chunk.data)}: more than the "
                              f"{record_budget(self.file_size)} bytes a {self.file_size}-byte file is taken to "
                              f"hold ({MAX_COMPRESSION_RATIO}:1 plus {BUDGET_FLOOR >> 20} MiB); a decompression "
                              "bomb or a damaged file", end)
        self.left -= claim
        data = self._inflate(chunk, end)
        if self.validate_crc and chunk.uncompressed_crc != 0 and zlib.crc32(data) != chunk.uncompressed_crc:
            self._fail(chunk, "decompressed records fail their CRC (damaged file)", end)
        return self._parse(chunk, data, end)

    def _fail(self, chunk: Chunk, message: str, end: int):
        raise PatternError(f"chunk {self.count} (ending at byte {end}, {chunk.compression or 'uncompressed'}): "
                           f"{message}", self.source)

    def _inflate(self, chunk: Chunk, end: int) -> bytes:
        """The chunk's records as bytes, exactly ``uncompressed_size`` of them."""
        claim = chunk.uncompressed_size
        if chunk.compression == "":
            data = chunk.data
        elif chunk.compression == "zstd":
            import zstandard

            try:
                reader = zstandard.ZstdDecompressor().stream_reader(chunk.data)
                data = _pieces(lambda: reader.read(PIECE), claim)
            except zstandard.ZstdError as error:
                self._fail(chunk, f"not valid zstd data ({error})", end)
        elif chunk.compression == "lz4":
            import lz4.frame

            decompressor = lz4.frame.LZ4FrameDecompressor()
            pending = [chunk.data]

            def piece() -> bytes:
                if decompressor.eof:
                    return b""
                out = decompressor.decompress(pending.pop() if pending else b"", max_length=PIECE)
                if not out and decompressor.needs_input:
                    return b""  # the data ended before the frame did: fewer bytes than claimed, below
                return out

            try:
                data = _pieces(piece, claim)
            except RuntimeError as error:  # lz4's error on damaged frames
                self._fail(chunk, f"not valid lz4 data ({error})", end)
        else:
            self._fail(chunk, f"unknown compression {chunk.compression!r}; valid: zstd, lz4, none", end)
        if len(data) != claim:
            relation = "more" if len(data) > claim else f"only {len(data)}"
            self._fail(chunk, f"decompresses to {relation} bytes than the {claim} it claims (damaged file)", end)
        return data

    def _parse(self, chunk: Chunk, data: bytes, end: int) -> Iterator[McapRecord]:
        stream = ReadDataStream(io.BytesIO(data))
        while stream.count < len(data):
            start = stream.count
            if len(data) - start < RECORD_HEADER_BYTES:
                self._fail(chunk, f"{len(data) - start} bytes after its last record (damaged file)", end)
            opcode, length = stream.read1(), stream.read8()
            if length > len(data) - stream.count:
                self._fail(chunk, f"a record at byte {start} of its records is {length} bytes long, past the "
                                  "chunk's end (damaged file)", end)
            fields = stream.count
            if opcode == Opcode.MESSAGE:
                yield Message.read(stream, length)
            elif opcode == Opcode.CHANNEL:
                yield Channel.read(stream)
            elif opcode == Opcode.SCHEMA:
                yield Schema.read(stream)
            left = fields + length - stream.count
            if left < 0:
                self._fail(chunk, f"a record at byte {start} of its records has fields past its length "
                                  f"{length} (damaged file)", end)
            stream.read(left)


def _pieces(piece, claim: int) -> bytes:
    """Concatenate ``piece()`` until it returns ``b""`` or the bytes pass ``claim`` (then cut at one past)."""
    out = bytearray()
    while len(out) <= claim:
        block = piece()
        if not block:
            break
        out += block
    return bytes(out[: claim + 1])
