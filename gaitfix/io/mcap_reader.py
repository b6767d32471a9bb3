"""Reading gait patterns from MCAP (the layout of :mod:`gaitfix.io.mcapfile`).

Reading streams the records (one chunk held at a time: :mod:`gaitfix.io.mcap_records`), drops the other
channels' messages as they come and decodes the samples a block at a time
into float64 columns allocated once (:mod:`gaitfix.io.mcap_samples`): the memory is the columns (8 bytes a
value) plus one chunk and one block of samples, not the file's messages.
"""

from __future__ import annotations

import array
import os

import numpy as np
from mcap.records import Channel, Message, Metadata

from gaitfix.errors import PatternError
from gaitfix.io.csvfile import BLOCK, to_pattern
from gaitfix.io.mcap_records import pattern_records, record_room, records, summary_count
from gaitfix.io.mcap_samples import SampleColumns, decode_sample
from gaitfix.io.mcapfile import METADATA_NAME, PATTERN_TOPIC
from gaitfix.pattern.gait_pattern import GaitPattern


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
    for message in pattern_records(path, ids):
        if message.log_time < least:
            first, least = message.data, message.log_time
        times.append(message.log_time)
    if not times:
        raise _no_messages(source)
    order = np.argsort(np.frombuffer(times, dtype=np.uint64), kind="stable")
    rank = np.empty(len(order), dtype=np.intp)
    rank[order] = np.arange(len(order))
    del order, times
    samples = SampleColumns(source, len(rank), record_room(path), list(decode_sample(first, source, 1)))
    for row, message in zip(rank.tolist(), pattern_records(path, ids)):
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
    records (:func:`~gaitfix.io.mcap_records.records`) in file order: ``/tf`` and other channels'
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
    capacity = summary_count(path)
    samples: SampleColumns | None = SampleColumns(source, BLOCK if capacity is None else capacity, record_room(path))
    channels: dict[int, Channel] = {}
    current: set[int] = set()  # /gait/pattern channel ids so far
    taken: set[int] = set()  # channel ids of the messages taken as samples ...
    skipped: set[int] = set()  # ... and of the others
    count = last = 0
    for record in records(path):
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

    Reads the whole file (:func:`~gaitfix.io.mcap_records.records`), so damage anywhere is reported.

    Args:
        path: The ``.mcap`` file.

    Returns:
        Key to string value, as written (non-string values are JSON text).

    Raises:
        InputError: The file cannot be read.
        PatternError: Not an MCAP file, truncated, or damaged.
    """
    merged: dict[str, str] = {}
    for record in records(path):
        if isinstance(record, Metadata) and record.name == METADATA_NAME:
            merged.update(record.metadata)
    return merged
