"""``foxglove.FrameTransforms`` messages of many samples at once, in protobuf's wire format, by numpy.

One sample's message holds L transforms (the robot's links, the scene's points). With the
protobuf classes (:mod:`foxglove_schemas_protobuf`) a message is built field by field
(docs/performance.md, "Foxglove channels"); here every sample's message is a row of one byte
matrix filled column by column. The layout is protobuf's wire format (field number and wire type
in one tag byte, lengths as varints, doubles as 8 little-endian bytes), every field present::

    FrameTransforms  = { 0x0a len FrameTransform } per transform           (field 1, repeated)
    FrameTransform   = 0x12 len parent  0x1a len child                     (fields 2, 3: frame ids)
                       0x22 0x1b  0x09 x  0x11 y  0x19 z                   (field 4: Vector3 [m], 27 bytes)
                       0x2a 0x24  0x09 x  0x11 y  0x19 z  0x21 w           (field 5: Quaternion, 36 bytes)
                       0x0a len Timestamp                                  (field 1, last: parsers take any order)
    Timestamp        = 0x08 seconds  0x10 nanos                            (varints; a zero one left out)

So within samples of one timestamp length the rows have one width and the same offsets; the
samples are grouped by it (a few groups). ``tests/visuals/test_wire.py`` decodes the bytes with
the protobuf classes.
"""

from __future__ import annotations

import numpy as np

VECTOR = b"\x22\x1b"
"""Tag and length of the translation field (3 doubles with their tags)."""
QUATERNION = b"\x2a\x24"
"""Tag and length of the rotation field (4 doubles with their tags)."""
DOUBLE_TAGS = (b"\x09", b"\x11", b"\x19", b"\x21")
"""Tags of fields 1–4 of wire type 1 (64-bit): x, y, z, w."""


def varint(value: int) -> bytes:
    """``value >= 0`` as a protobuf varint (7 bits a byte, low first, high bit: more follow)."""
    out = bytearray()
    while value >= 0x80:
        out.append((value & 0x7F) | 0x80)
        value >>= 7
    out.append(value)
    return bytes(out)


def text_field(tag: int, text: str) -> bytes:
    """A string field: tag, length, UTF-8 bytes."""
    data = text.encode()
    return bytes([tag]) + varint(len(data)) + data


def timestamp_field(ns: int) -> bytes:
    """A FrameTransform's ``timestamp`` (field 1) of ``ns`` [ns]: seconds and nanoseconds, zero ones left out."""
    sec, nsec = divmod(ns, 10**9)
    body = (b"\x08" + varint(sec) if sec else b"") + (b"\x10" + varint(nsec) if nsec else b"")
    return b"\x0a" + varint(len(body)) + body


class TransformsEncoder:
    """Encodes ``foxglove.FrameTransforms`` messages of fixed frames (parent, child pairs), many samples at once.

    Args:
        frames: The (parent frame id, child frame id) of each transform, in message order.
    """

    def __init__(self, frames: list[tuple[str, str]]):
        self.frames = list(frames)
        self._names = [text_field(0x12, parent) + text_field(0x1a, child) for parent, child in self.frames]

    def encode(self, log_times: list[int], translations: np.ndarray, quaternions: np.ndarray) -> list[bytes]:
        """One message per sample.

        Args:
            log_times: Each sample's time [ns] (the transforms' timestamps), length N.
            translations: Child origins in the parent frames [m], shape (N, L, 3).
            quaternions: Child orientations in the parent frames ``(x, y, z, w)``, shape (N, L, 4).

        Returns:
            N messages, as bytes.
        """
        stamps = [timestamp_field(ns) for ns in log_times]
        widths = np.fromiter(map(len, stamps), dtype=np.intp, count=len(stamps))
        doubles = np.concatenate([translations, quaternions], axis=2).astype("<f8")  # (N, L, 7)
        out: list[bytes] = [b""] * len(stamps)
        for width in np.unique(widths).tolist():
            rows = np.flatnonzero(widths == width)
            for row, message in zip(rows.tolist(), self._rows(doubles[rows], [stamps[k] for k in rows], width)):
                out[row] = message
        return out

    def _rows(self, doubles: np.ndarray, stamps: list[bytes], width: int) -> list[bytes]:
        """The messages of samples whose timestamp fields are all ``width`` bytes long: a byte matrix (n, row)
        filled by three gathers (the constant bytes, the doubles' bytes, the timestamp's)."""
        n = len(stamps)
        constants, constant_columns, double_columns, stamp_columns = bytearray(), [], [], []
        columns = 0
        for names in self._names:
            head = b"\x0a" + varint(len(names) + 2 + 27 + 2 + 36 + width) + names
            for k in range(7):
                tag = (head + VECTOR if k == 0 else QUATERNION if k == 3 else b"") + DOUBLE_TAGS[k if k < 3 else k - 3]
                constants += tag
                constant_columns.extend(range(columns, columns + len(tag)))
                double_columns.extend(range(columns + len(tag), columns + len(tag) + 8))
                columns += len(tag) + 8
            stamp_columns.extend(range(columns, columns + width))
            columns += width
        matrix = np.empty((n, columns), dtype=np.uint8)
        matrix[:, constant_columns] = np.frombuffer(bytes(constants), dtype=np.uint8)
        matrix[:, double_columns] = np.ascontiguousarray(doubles).view(np.uint8).reshape(n, -1)
        stamp_bytes = np.frombuffer(b"".join(stamps), dtype=np.uint8).reshape(n, 1, width)
        matrix[:, stamp_columns] = np.broadcast_to(stamp_bytes, (n, len(self._names), width)).reshape(n, -1)
        data = matrix.tobytes()
        return [data[i * columns:(i + 1) * columns] for i in range(n)]
