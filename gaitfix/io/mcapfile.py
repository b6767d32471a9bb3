"""Gait patterns as MCAP, viewable in Foxglove.

Layout (``docs/gait-pattern.md``):

- ``/gait/pattern``: one JSON message per sample, fields = the CSV columns in
  the pattern's order (SI units, contact flags as integers 0/1), schema
  ``schemas/gait_sample.schema.json``; ``log_time = publish_time =
  round(t * 1e9)`` ns, so ``t`` must not be negative.
- ``/tf``: one ``foxglove.FrameTransforms`` message per sample with
  world -> body, world -> lfoot, world -> rfoot (translation [m],
  quaternion x, y, z, w). Written, not needed on input; left to the caller
  with ``frames=False`` (the visual channels' ``/tf`` holds these frames and
  every link's: :mod:`gaitfix.visuals.channels`).
- Metadata record ``gaitfix``: ``version`` plus the caller's entries.
- Other channels and attachments a caller adds (:meth:`McapWriter.add_channel`,
  :meth:`McapWriter.add_messages`, :meth:`McapWriter.attach`): the 3D scene of
  :mod:`gaitfix.visuals`; readers of the pattern skip them.

Chunks are zstd-compressed (``zstandard`` is a dependency of ``mcap``). The
output holds no dates or paths, so writing the same pattern twice gives the
same bytes.

Reading: :mod:`gaitfix.io.mcap_reader`.
"""

from __future__ import annotations

import json
import os
from contextlib import AbstractContextManager
from typing import IO

import numpy as np
from mcap.writer import LIBRARY_IDENTIFIER, CompressionType, Writer

import gaitfix
from gaitfix.errors import PatternError
from gaitfix.io.schema import schema_text
from gaitfix.io.writer import BlockWriter, format_cells, open_block_writer

PATTERN_TOPIC = "/gait/pattern"
TF_TOPIC = "/tf"
METADATA_NAME = "gaitfix"
COMPRESSION = CompressionType.ZSTD
WORLD_FRAME = "world"
TF_FRAMES = ("body", "lfoot", "rfoot")
"""Child frames on /tf; each is also the prefix of its pose columns."""

_NUMBER = {"type": "number"}
FRAME_TRANSFORMS_SCHEMA = {
    "title": "foxglove.FrameTransforms",
    "description": "An array of FrameTransform messages",
    "type": "object",
    "properties": {"transforms": {"type": "array", "items": {
        "title": "foxglove.FrameTransform",
        "description": "A transform between two reference frames in 3D space",
        "type": "object",
        "properties": {
            "timestamp": {"type": "object", "title": "time", "properties": {
                "sec": {"type": "integer", "minimum": 0},
                "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999}}},
            "parent_frame_id": {"type": "string"},
            "child_frame_id": {"type": "string"},
            "translation": {"type": "object", "title": "foxglove.Vector3",
                            "properties": {k: _NUMBER for k in "xyz"}},
            "rotation": {"type": "object", "title": "foxglove.Quaternion",
                         "properties": {k: _NUMBER for k in "xyzw"}},
        },
    }}},
}
"""Foxglove's ``foxglove.FrameTransforms`` JSON schema (translation [m])."""


def rpy_to_quaternion(rpy: np.ndarray) -> np.ndarray:
    """Unit quaternions of ``R = Rz(yaw) Ry(pitch) Rx(roll)``.

    With ``c* = cos(angle / 2)`` and ``s* = sin(angle / 2)`` for roll (r),
    pitch (p) and yaw (y), ``q = q_z(yaw) q_y(pitch) q_x(roll)`` is::

        x = sr cp cy - cr sp sy
        y = cr sp cy + sr cp sy
        z = cr cp sy - sr sp cy
        w = cr cp cy + sr sp sy

    Args:
        rpy: Roll, pitch, yaw [rad], shape (N, 3).

    Returns:
        Quaternions x, y, z, w, shape (N, 4).
    """
    half = 0.5 * np.asarray(rpy, dtype=np.float64)
    (cr, cp, cy), (sr, sp, sy) = np.cos(half).T, np.sin(half).T
    return np.stack(
        [sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
         cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy], axis=1)


def _log_times(t: np.ndarray, source: str, first: int) -> list[int]:
    """``round(t * 1e9)`` [ns] per sample; MCAP times are unsigned 64-bit.

    Args:
        t: Times [s] of consecutive rows, shape (n,).
        source: File name for the error.
        first: 0-based index of ``t[0]`` in the whole pattern (for the row named).

    Raises:
        PatternError: ``t < 0`` or ``t >= 2**64 ns``, naming the 1-based row of the pattern.
    """
    bad = np.flatnonzero((t < 0) | (t * 1e9 >= 2.0**64))
    if bad.size:
        row, value = first + int(bad[0]), float(t[bad[0]])
        raise PatternError(
            f"time {value!r} s cannot be an MCAP log time (MCAP times are unsigned: "
            "0 <= t < 1.8e10 s); shift the pattern's time", source, row + 1, "t", value)
    return [round(v * 1e9) for v in t.tolist()]


def sample_template(names: tuple[str, ...]) -> str:
    """One ``/gait/pattern`` message as a ``%`` template: ``{"t":%s,"zmp_x":%s,...}``.

    Exactly ``json.dumps(dict(zip(names, values)), separators=(",", ":"))``
    with the values left out: keys are JSON strings (``json.dumps``, ASCII
    escapes), and a float is written as ``float.__repr__`` by JSON and by
    ``%s`` alike, an int (contact flag) as its digits.
    """
    return "{" + ",".join(json.dumps(name).replace("%", "%%") + ":%s" for name in names) + "}"


def tf_template() -> str:
    """One ``/tf`` message as a ``%`` template, 9 values per frame of :data:`TF_FRAMES`.

    Per frame: sec, nsec, translation x, y, z [m], rotation x, y, z, w; the
    layout of ``json.dumps({"transforms": [...]}, separators=(",", ":"))``.
    """
    frames = [
        '{"timestamp":{"sec":%s,"nsec":%s},"parent_frame_id":' + json.dumps(WORLD_FRAME)
        + ',"child_frame_id":' + json.dumps(frame)
        + ',"translation":{"x":%s,"y":%s,"z":%s},"rotation":{"x":%s,"y":%s,"z":%s,"w":%s}}'
        for frame in TF_FRAMES
    ]
    return '{"transforms":[' + ",".join(frames) + "]}"


def _tf_fields(columns: dict[str, np.ndarray], cells: dict[str, list[str]], log_times: list[int]) -> list[list]:
    """The :func:`tf_template` values, one list of n per template slot.

    Args:
        columns: n rows of the pattern's columns.
        cells: Their text (:func:`~gaitfix.io.writer.format_cells`): the translations [m] as they are.
        log_times: The rows' log times [ns].
    """
    secs = [ns // 10**9 for ns in log_times]
    nsecs = [ns % 10**9 for ns in log_times]
    fields = []
    for frame in TF_FRAMES:
        rpy = np.stack([columns[f"{frame}_{a}"] for a in ("roll", "pitch", "yaw")], axis=1)
        quat = [list(map(repr, q)) for q in rpy_to_quaternion(rpy).T.tolist()]
        fields += [secs, nsecs, *(cells[f"{frame}_{a}"] for a in "xyz"), *quat]
    return fields


def _metadata_record(metadata: dict | None) -> dict[str, str]:
    """The ``gaitfix`` record: version first, then the caller's entries as strings (JSON; a NaN or an
    infinity in one is a ValueError: not JSON, a bug of whoever let it through)."""
    record = {"version": gaitfix.__version__}
    for key, value in (metadata or {}).items():
        if key != "version":
            record[str(key)] = value if isinstance(value, str) else json.dumps(value, sort_keys=True, allow_nan=False)
    return record


class McapWriter(BlockWriter):
    """Rows appended to an MCAP binary stream: two messages per row, zstd chunks.

    The file starts (header, schemas, channels) when the writer is made; the
    metadata record is written last, so that :attr:`metadata` can still be
    completed by then (a windowed compensation knows the rest it kept only at
    its end); each row adds a ``/gait/pattern`` and a ``/tf`` message with
    ``sequence`` = its 0-based index in the pattern. mcap's
    :class:`~mcap.writer.Writer` closes a chunk as soon as its records pass
    ``chunk_size`` bytes (1 MiB), so the chunks depend on the message
    sequence alone, not on the blocks, and only the open chunk is held (plus
    one small chunk index per chunk for the summary).
    """

    def __init__(self, stream: IO[bytes], source: str, metadata: dict | None = None, frames: bool = True):
        super().__init__(source)
        writer = Writer(stream, compression=COMPRESSION)
        writer.start(profile="", library=f"gaitfix/{gaitfix.__version__} {LIBRARY_IDENTIFIER}")
        sample_schema = writer.register_schema(
            "gaitfix.GaitSample", "jsonschema", schema_text("gait_sample").encode())
        tf_schema = writer.register_schema(
            "foxglove.FrameTransforms", "jsonschema", json.dumps(FRAME_TRANSFORMS_SCHEMA).encode())
        self._sample_channel = writer.register_channel(PATTERN_TOPIC, "json", sample_schema)
        self._tf_channel = writer.register_channel(TF_TOPIC, "json", tf_schema) if frames else None
        self.metadata = dict(metadata or {})
        self._writer = writer
        self._sample = ""
        self._tf = tf_template()

    def add_channel(self, topic: str, schema_name: str, schema_encoding: str, schema_data: bytes,
                    message_encoding: str) -> int:
        """Register another channel (and its schema) before its first message; returns its id.

        Args:
            topic: The channel's topic, e.g. ``/robot/tf``.
            schema_name: The schema's name, e.g. ``foxglove.FrameTransforms``.
            schema_encoding: ``protobuf`` (a FileDescriptorSet) or ``jsonschema``.
            schema_data: The schema's bytes.
            message_encoding: ``protobuf`` or ``json``.
        """
        schema = self._writer.register_schema(schema_name, schema_encoding, schema_data)
        return self._writer.register_channel(topic, message_encoding, schema)

    def add_messages(self, channel: int, log_times: list[int], payloads: list[bytes], first: int) -> None:
        """Messages of ``channel`` at ``log_times`` [ns] (publish time the same), ``sequence`` from ``first`` up."""
        add = self._writer.add_message
        for seq, ns, payload in zip(range(first, first + len(log_times)), log_times, payloads):
            add(channel, ns, payload, ns, seq)

    def attach(self, name: str, media_type: str, data: bytes, log_time: int = 0) -> None:
        """An attachment (a file travelling with the pattern: the robot's URDF) at ``log_time`` [ns]."""
        self._writer.add_attachment(log_time, log_time, name, media_type, data)

    def _begin(self, names: tuple[str, ...]) -> None:
        self._sample = sample_template(names)

    def _rows(self, columns: dict[str, np.ndarray], first: int) -> None:
        log_times = _log_times(columns["t"], self.source, first)
        for name, values in columns.items():
            bad = np.flatnonzero(~np.isfinite(values))
            if bad.size:  # JSON has no NaN/Inf; a validated pattern has none either
                raise ValueError(f"{self.source}: row {first + int(bad[0]) + 1}, column {name}: "
                                 f"{float(values[bad[0]])!r} cannot be written as JSON")
        sample, tf = self._sample, self._tf
        cells = {name: format_cells(name, values) for name, values in columns.items()}
        samples = zip(*cells.values())
        add, sample_channel, tf_channel = self._writer.add_message, self._sample_channel, self._tf_channel
        if tf_channel is None:
            for seq, ns, fields in zip(range(first, first + len(log_times)), log_times, samples):
                add(sample_channel, ns, (sample % fields).encode(), ns, seq)
            return
        tfs = zip(*_tf_fields(columns, cells, log_times))
        for seq, ns, fields, tf_fields in zip(range(first, first + len(log_times)), log_times, samples, tfs):
            add(sample_channel, ns, (sample % fields).encode(), ns, seq)
            add(tf_channel, ns, (tf % tf_fields).encode(), ns, seq)

    def _end(self) -> None:
        self._writer.add_metadata(METADATA_NAME, _metadata_record(self.metadata))  # complete only now
        self._writer.finish()


def open_mcap_writer(path: str | os.PathLike, metadata: dict | None = None,
                     frames: bool = True) -> AbstractContextManager[McapWriter]:
    """An :class:`McapWriter` on ``path``, atomic (:func:`~gaitfix.io.writer.open_block_writer`).

    Args:
        path: The ``.mcap`` file to create or replace.
        metadata: Extra entries of the ``gaitfix`` metadata record (robot name, options, ...);
            values that are not strings are stored as JSON, ``version`` is always gaitfix's own.
        frames: Write the ``/tf`` channel of the pattern's frames (False: the caller writes ``/tf``).

    Raises:
        InputError: The file cannot be written.
    """
    return open_block_writer(path, "wb", lambda stream: McapWriter(stream, str(path), metadata, frames))
