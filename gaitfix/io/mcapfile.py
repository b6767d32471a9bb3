"""Gait patterns as MCAP, viewable in Foxglove.

Layout (``docs/gait-pattern.md``):

- ``/gait/pattern``: one JSON message per sample, fields = the CSV columns in
  the pattern's order (SI units, contact flags as integers 0/1), schema
  ``schemas/gait_sample.schema.json``; ``log_time = publish_time =
  round(t * 1e9)`` ns, so ``t`` must not be negative.
- ``/tf``: one ``foxglove.FrameTransforms`` message per sample with
  world -> body, world -> lfoot, world -> rfoot (translation [m],
  quaternion x, y, z, w). Written, not needed on input.
- Metadata record ``gaitfix``: ``version`` plus the caller's entries.

Chunks are zstd-compressed (``zstandard`` is a dependency of ``mcap``). The
output holds no dates or paths, so writing the same pattern twice gives the
same bytes.
"""

from __future__ import annotations

import io
import json
import os
from pathlib import Path
from typing import Any

import numpy as np
from mcap.records import Channel, Message, Metadata
from mcap.stream_reader import StreamReader
from mcap.writer import LIBRARY_IDENTIFIER, MCAP0_MAGIC, CompressionType, Writer

import gaitfix
from gaitfix.errors import InputError, PatternError
from gaitfix.io.atomic import atomic_write
from gaitfix.io.csvfile import to_pattern
from gaitfix.io.schema import schema_text
from gaitfix.pattern import CONTACT_COLUMNS, GaitPattern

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


def _log_times(pattern: GaitPattern, source: str) -> list[int]:
    """``round(t * 1e9)`` [ns] per sample; MCAP times are unsigned 64-bit."""
    t = pattern.t
    bad = np.flatnonzero((t < 0) | (t * 1e9 >= 2.0**64))
    if bad.size:
        row, value = int(bad[0]), float(t[bad[0]])
        raise PatternError(
            f"time {value!r} s cannot be an MCAP log time (MCAP times are unsigned: "
            "0 <= t < 1.8e10 s); shift the pattern's time", source, row + 1, "t", value)
    return [round(v * 1e9) for v in t.tolist()]


def _sample_messages(pattern: GaitPattern) -> list[bytes]:
    """One compact JSON object per sample, fields in column order."""
    names = list(pattern.columns)
    columns = [
        [int(v) for v in values.tolist()] if name in CONTACT_COLUMNS else values.tolist()
        for name, values in pattern.columns.items()
    ]
    return [json.dumps(dict(zip(names, row)), separators=(",", ":"), allow_nan=False).encode()
            for row in zip(*columns)]


def _tf_messages(pattern: GaitPattern, log_times: list[int]) -> list[bytes]:
    """One foxglove.FrameTransforms per sample: world -> body, lfoot, rfoot."""
    poses = []
    for frame in TF_FRAMES:
        xyz = pattern.stack(*(f"{frame}_{a}" for a in "xyz")).tolist()
        quat = rpy_to_quaternion(pattern.stack(*(f"{frame}_{a}" for a in ("roll", "pitch", "yaw"))))
        poses.append((frame, xyz, quat.tolist()))
    messages = []
    for i, ns in enumerate(log_times):
        stamp = {"sec": ns // 10**9, "nsec": ns % 10**9}
        transforms = [
            {"timestamp": stamp, "parent_frame_id": WORLD_FRAME, "child_frame_id": frame,
             "translation": dict(zip("xyz", xyz[i])), "rotation": dict(zip("xyzw", quat[i]))}
            for frame, xyz, quat in poses
        ]
        messages.append(json.dumps({"transforms": transforms}, separators=(",", ":")).encode())
    return messages


def _metadata_record(metadata: dict | None) -> dict[str, str]:
    """The ``gaitfix`` record: version first, then the caller's entries as strings."""
    record = {"version": gaitfix.__version__}
    for key, value in (metadata or {}).items():
        if key != "version":
            record[str(key)] = value if isinstance(value, str) else json.dumps(value, sort_keys=True)
    return record


def write_mcap(pattern: GaitPattern, path: str | os.PathLike, metadata: dict | None = None) -> None:
    """Write ``pattern`` as MCAP, atomically and reproducibly.

    Args:
        pattern: The pattern to write; its ``t`` must be >= 0.
        path: The ``.mcap`` file to create or replace.
        metadata: Extra entries of the ``gaitfix`` metadata record (robot
            name, options, ...); values that are not strings are stored as
            JSON. ``version`` is always gaitfix's own.

    Raises:
        PatternError: A negative time (MCAP times are unsigned).
    """
    log_times = _log_times(pattern, str(path))
    samples, tfs = _sample_messages(pattern), _tf_messages(pattern, log_times)
    with atomic_write(path, "wb") as stream:
        writer = Writer(stream, compression=COMPRESSION)
        writer.start(profile="", library=f"gaitfix/{gaitfix.__version__} {LIBRARY_IDENTIFIER}")
        sample_schema = writer.register_schema(
            "gaitfix.GaitSample", "jsonschema", schema_text("gait_sample").encode())
        tf_schema = writer.register_schema(
            "foxglove.FrameTransforms", "jsonschema", json.dumps(FRAME_TRANSFORMS_SCHEMA).encode())
        sample_channel = writer.register_channel(PATTERN_TOPIC, "json", sample_schema)
        tf_channel = writer.register_channel(TF_TOPIC, "json", tf_schema)
        writer.add_metadata(METADATA_NAME, _metadata_record(metadata))
        for seq, (ns, sample, tf) in enumerate(zip(log_times, samples, tfs)):
            writer.add_message(sample_channel, ns, sample, ns, seq)
            writer.add_message(tf_channel, ns, tf, ns, seq)
        writer.finish()


def _scan(path: str | os.PathLike) -> tuple[dict[int, Channel], list[Message], list[Metadata]]:
    """All channels, messages and metadata records, reading the file front to back.

    Raises:
        InputError: The file cannot be read.
        PatternError: Not an MCAP file, truncated, or damaged.
    """
    source = str(path)
    try:
        data = Path(path).read_bytes()
    except OSError as error:
        raise InputError(f"{source}: cannot read: {error.strerror or error}") from None
    if not data.startswith(MCAP0_MAGIC):
        raise PatternError("not an MCAP file (it does not start with the MCAP magic bytes)", source)
    if len(data) < 2 * len(MCAP0_MAGIC) or not data.endswith(MCAP0_MAGIC):
        raise PatternError("truncated MCAP file (no end magic; was the writer interrupted?)", source)
    channels: dict[int, Channel] = {}
    messages: list[Message] = []
    metadata: list[Metadata] = []
    # A record cannot be longer than the file: a damaged length field fails fast.
    reader = StreamReader(io.BytesIO(data), validate_crcs=True, record_size_limit=len(data))
    try:
        for record in reader.records:
            if isinstance(record, Channel):
                channels[record.id] = record
            elif isinstance(record, Message):
                messages.append(record)
            elif isinstance(record, Metadata):
                metadata.append(record)
    except Exception as error:  # mcap, zstd, lz4, struct and unicode errors on damaged input
        raise PatternError(f"truncated or damaged MCAP file ({type(error).__name__}: {error})",
                           source) from None
    return channels, messages, metadata


def _pattern_messages(channels: dict[int, Channel], messages: list[Message], source: str) -> list[bytes]:
    """Payloads of the /gait/pattern messages in log-time order (stable)."""
    ids = {cid for cid, ch in channels.items() if ch.topic == PATTERN_TOPIC}
    if not ids:
        found = ", ".join(sorted({ch.topic for ch in channels.values()})) or "none"
        raise PatternError(
            f"not a gaitfix MCAP: no {PATTERN_TOPIC} channel; channels found: {found}", source)
    for cid in ids:
        if channels[cid].message_encoding != "json":
            raise PatternError(f"{PATTERN_TOPIC} has message encoding "
                               f"{channels[cid].message_encoding!r}, expected 'json'", source)
    selected = sorted((m for m in messages if m.channel_id in ids), key=lambda m: m.log_time)
    if not selected:
        raise PatternError(f"the {PATTERN_TOPIC} channel has no messages", source)
    return [m.data for m in selected]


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


def _columns(payloads: list[bytes], source: str) -> dict[str, np.ndarray]:
    """Samples to float64 columns, in the first sample's field order."""
    names = list(_decode_sample(payloads[0], source, 1))
    values: list[list[float]] = [[] for _ in names]
    for row, data in enumerate(payloads, start=1):
        sample = _decode_sample(data, source, row)
        if sample.keys() != set(names):
            odd = sorted(set(sample) ^ set(names))
            raise PatternError(f"fields differ from the first message's (extra or missing: "
                               f"{', '.join(odd)})", source, row, odd[0])
        for name, column in zip(names, values):
            column.append(_number(sample[name], source, row, name))
    return {name: np.array(column, dtype=np.float64) for name, column in zip(names, values)}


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
    """The ``/gait/pattern`` fields as columns, before the contract checks (errors as :func:`read_mcap`)."""
    source = str(path)
    channels, messages, _ = _scan(path)
    return _columns(_pattern_messages(channels, messages, source), source)


def read_metadata(path: str | os.PathLike) -> dict[str, str]:
    """The ``gaitfix`` metadata record of an MCAP file (empty if it has none).

    Args:
        path: The ``.mcap`` file.

    Returns:
        Key to string value, as written (non-string values are JSON text).
    """
    _, _, records = _scan(path)
    merged: dict[str, str] = {}
    for record in records:
        if record.name == METADATA_NAME:
            merged.update(record.metadata)
    return merged
