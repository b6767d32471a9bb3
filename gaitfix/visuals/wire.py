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


def _varints(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`varint` of each value (N,) uint64, as bytes (N, 10) (the first ``length`` of a row) and lengths (N,)."""
    out = np.zeros((len(values), 10), dtype=np.uint8)
    lengths = np.ones(len(values), dtype=np.intp)
    rest = values.copy()
    for i in range(10):
        more = rest >= 0x80
        out[:, i] = (rest & 0x7F) | np.where(more, 0x80, 0).astype(np.uint64)
        lengths += more
        rest >>= np.uint64(7)
    return out, lengths


def timestamp_fields(log_times: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """:func:`timestamp_field` of every time (N,) [ns] uint64, grouped by the fields' layout: (rows, fields
    (k, width)) per group of rows whose seconds and nanoseconds take the same bytes."""
    sec, nsec = log_times // np.uint64(10**9), log_times % np.uint64(10**9)
    (sec_bytes, sec_length), (nsec_bytes, nsec_length) = _varints(sec), _varints(nsec)
    sec_length[sec == 0], nsec_length[nsec == 0] = 0, 0  # zero fields left out
    groups = []
    layouts = sec_length * 16 + nsec_length
    for layout in np.unique(layouts).tolist():
        rows = np.flatnonzero(layouts == layout)
        ls, ln = divmod(layout, 16)
        body = (1 + ls if ls else 0) + (1 + ln if ln else 0)
        fields = np.empty((len(rows), 2 + body), dtype=np.uint8)
        fields[:, 0], fields[:, 1] = 0x0A, body
        at = 2
        if ls:
            fields[:, at], fields[:, at + 1:at + 1 + ls] = 0x08, sec_bytes[rows, :ls]
            at += 1 + ls
        if ln:
            fields[:, at], fields[:, at + 1:at + 1 + ln] = 0x10, nsec_bytes[rows, :ln]
        groups.append((rows, fields))
    return groups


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
        doubles = np.concatenate([translations, quaternions], axis=2).astype("<f8")  # (N, L, 7)
        out: list[bytes] = [b""] * len(log_times)
        for rows, stamps in timestamp_fields(np.asarray(log_times, dtype=np.uint64)):
            for row, message in zip(rows.tolist(), self._rows(doubles[rows], stamps)):
                out[row] = message
        return out

    def _rows(self, doubles: np.ndarray, stamps: np.ndarray) -> list[bytes]:
        """The messages of samples whose timestamp fields are all ``width`` bytes long: one record per sample
        of a packed structured dtype (the constant bytes, each double, each copy of the timestamp a field),
        its constant bytes copied from one template row, the others field by field."""
        n, width = stamps.shape
        fields, template = [], bytearray()
        for link, names in enumerate(self._names):
            head = b"\x0a" + varint(len(names) + 2 + 27 + 2 + 36 + width) + names
            for k in range(7):
                tag = (head + VECTOR if k == 0 else QUATERNION if k == 3 else b"") + DOUBLE_TAGS[k if k < 3 else k - 3]
                fields += [(f"c{link}_{k}", f"V{len(tag)}"), (f"d{link}_{k}", "<f8")]
                template += tag + bytes(8)
            fields.append((f"s{link}", f"V{width}"))
            template += bytes(width)
        records = np.empty(n, dtype=np.dtype(fields))
        matrix = records.view(np.uint8).reshape(n, len(template))
        matrix[:] = np.frombuffer(bytes(template), dtype=np.uint8)
        stamp_values = np.ascontiguousarray(stamps).view(f"V{width}").reshape(n)
        for link in range(len(self._names)):
            for k in range(7):
                records[f"d{link}_{k}"] = doubles[:, link, k]
            records[f"s{link}"] = stamp_values
        data, size = records.tobytes(), len(template)
        return [data[i * size:(i + 1) * size] for i in range(n)]
