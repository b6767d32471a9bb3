"""The ``/gait/pattern`` messages of an MCAP file decoded into float64 columns, a block at a time.

Each message is one JSON object of the sample's columns (:mod:`gaitfix.io.mcapfile`); the columns
are allocated once for the count the file can hold and filled in place, so the memory is the
columns (8 bytes a value) plus a constant, not the file's messages.
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np

from gaitfix.errors import PatternError
from gaitfix.io.csvfile import BLOCK
from gaitfix.io.mcap_records import FIELD_BYTES, MESSAGE_RECORD_BYTES


def decode_sample(data: bytes, source: str, row: int) -> dict[str, Any]:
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


class SampleColumns:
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
                self._start(list(decode_sample(data, self.source, row + 1)))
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
        sample = decode_sample(data, self.source, row)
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
