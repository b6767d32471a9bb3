"""gaitfix.visuals.wire: FrameTransforms in bulk, read back by the protobuf classes of foxglove-schemas-protobuf."""

from __future__ import annotations

import numpy as np
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms

from gaitfix.visuals.wire import TransformsEncoder, timestamp_field, varint


def test_varint_as_protobuf_writes_it():
    from google.protobuf.internal.encoder import _VarintBytes

    for value in (0, 1, 127, 128, 300, 2**28 - 1, 2**28, 999_999_999, 2**63 - 1):
        assert varint(value) == _VarintBytes(value)


def test_messages_read_back_bit_for_bit():
    frames = [("world", "pelvis"), ("pelvis", "l_thigh"), ("world", "zmp_désiré"), ("a" * 130, "b")]
    rng = np.random.default_rng(7)
    n = 300
    translations, quaternions = rng.normal(size=(n, len(frames), 3)), rng.normal(size=(n, len(frames), 4))
    translations[0] = 0.0  # zeros are written too (every field present)
    times = sorted(rng.integers(0, 5 * 10**12, n).tolist())
    times[:4] = [0, 10**9, 999_999_999, 2**40]  # no seconds, no nanoseconds, both, a long varint
    messages = TransformsEncoder(frames).encode(times, translations, quaternions)
    for k, data in enumerate(messages):
        message = FrameTransforms.FromString(data)
        assert len(message.transforms) == len(frames)
        for i, transform in enumerate(message.transforms):
            assert (transform.parent_frame_id, transform.child_frame_id) == frames[i]
            assert transform.timestamp.seconds * 10**9 + transform.timestamp.nanos == times[k]
            t, r = transform.translation, transform.rotation
            assert [t.x, t.y, t.z] == translations[k, i].tolist()
            assert [r.x, r.y, r.z, r.w] == quaternions[k, i].tolist()


def test_timestamp_field_is_the_classes_own():
    from google.protobuf.timestamp_pb2 import Timestamp

    for ns in (0, 5, 10**9, 3 * 10**9 + 7):
        stamp = Timestamp(seconds=ns // 10**9, nanos=ns % 10**9).SerializeToString()
        assert timestamp_field(ns) == b"\x0a" + varint(len(stamp)) + stamp


def test_timestamp_fields_in_bulk_are_the_single_ones():
    from gaitfix.visuals.wire import timestamp_fields

    times = np.array([0, 1, 127, 128, 10**9, 10**9 + 1, 2**28, 999_999_999, 5 * 10**12 + 3, 2**62], dtype=np.uint64)
    seen = 0
    for rows, fields in timestamp_fields(times):
        for row, field in zip(rows.tolist(), fields):
            assert field.tobytes() == timestamp_field(int(times[row]))
            seen += 1
    assert seen == len(times)
