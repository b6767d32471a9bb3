"""Gait patterns as CSV: one header row, one row per sample.

Columns and units are those of ``docs/gait-pattern.md`` (SI: s, m, rad, N;
world frame). Numbers are written with Python's ``repr`` of float64, so a
write followed by a read gives the same arrays bit for bit; the contact
flags are written as ``0``/``1``. Lines end with ``"\\n"``.
"""

from __future__ import annotations

import csv
import io
import os
from collections.abc import Iterator
from contextlib import AbstractContextManager
from typing import IO

import numpy as np

from gaitfix.errors import InputError, PatternError
from gaitfix.io.inputs import open_regular
from gaitfix.io.writer import BlockWriter, format_cells, open_block_writer
from gaitfix.pattern.gait_pattern import GaitPattern

BLOCK = 8192
"""Rows parsed at a time: bounds the Python floats held reading a long pattern (writing: ``writer.ROWS``)."""


def to_pattern(columns: dict[str, np.ndarray], source: str) -> GaitPattern:
    """Check ``columns`` against the contract, with errors attributed to ``source``.

    Args:
        columns: Column name to values, in file order.
        source: File name for error messages.

    Raises:
        PatternError: The first contract violation, naming ``source``.
    """
    try:
        return GaitPattern.from_columns(columns, source=source, copy=False)
    except PatternError as error:
        raise (error if error.source == source else error.with_source(source)) from None


def read_csv(path: str | os.PathLike) -> GaitPattern:
    """Read a CSV gait pattern.

    Args:
        path: The ``.csv`` file.

    Raises:
        PatternError: A cell that is not a number, a row with the wrong
            number of cells, an empty file, a duplicated column, or any
            contract violation, naming the file, the 1-based data row and
            the column.
        InputError: The file cannot be opened or is not UTF-8 text.
    """
    return to_pattern(read_csv_columns(path), str(path))


def read_csv_columns(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """The columns of a CSV file, in file order, before the contract checks (errors as :func:`read_csv`).

    Lines end in ``"\\n"``, ``"\\r\\n"`` or ``"\\r"`` (as :mod:`csv` reads them); the file is opened once
    (:func:`~gaitfix.io.inputs.open_regular`: a FIFO or a device is an InputError).
    """
    source = str(path)
    try:
        with open_regular(path) as binary:
            capacity, size = _line_count(binary), os.fstat(binary.fileno()).st_size
            binary.seek(0)
            with io.TextIOWrapper(binary, encoding="utf-8-sig", newline="") as stream:
                columns = _parse(csv.reader(_lines(stream, source)), source, capacity, size)
    except UnicodeDecodeError as error:
        raise InputError(f"{source}: not a UTF-8 text file ({error.reason})") from None
    except OSError as error:
        raise InputError(f"{source}: cannot read: {error.strerror or error}") from None
    except csv.Error as error:
        raise PatternError(f"not a readable CSV file ({error})", source) from None
    return columns


MAX_LINE_CHARS = 1 << 20
"""Characters a line may have (a pattern's row has tens of numbers of ~20 characters): a longer one is no
gait pattern, and is not held whole."""


def _lines(stream: IO[str], source: str) -> Iterator[str]:
    """The lines of ``stream`` (its line ends kept), each at most :data:`MAX_LINE_CHARS` long."""
    number = 0
    while line := stream.readline(MAX_LINE_CHARS + 1):
        number += 1
        if len(line) > MAX_LINE_CHARS:
            raise PatternError(f"line {number} of the file is longer than {MAX_LINE_CHARS} characters: "
                               "not a gait pattern CSV", source)
        yield line


def _line_count(stream: IO[bytes]) -> int:
    """Lines in the file, ended by ``\\n``, ``\\r\\n`` or ``\\r`` (at least the rows it can have): the columns are
    allocated once, never grown."""
    count, last = 0, b"\n"
    for chunk in iter(lambda: stream.read(1 << 20), b""):
        count += chunk.count(b"\n") + chunk.count(b"\r") - chunk.count(b"\r\n")
        count -= last == b"\r" and chunk[:1] == b"\n"  # a "\r\n" across two chunks
        last = chunk[-1:]
    return count + (last not in (b"\n", b"\r"))


def _parse(rows: Iterator[list[str]], source: str, capacity: int, size: int) -> dict[str, np.ndarray]:
    """Header and cells to float64 columns (no contract checks yet), at most ``capacity`` rows.

    A row of ``n`` cells takes at least ``n`` of the file's ``size`` bytes (``n - 1`` separators and a line
    end), so at most ``size // n + 1`` rows are allocated, however many columns the header names.
    """
    header = _read_header(rows, source)
    capacity = min(capacity, size // len(header) + 1)
    columns = [np.empty(capacity) for _ in header]
    block: list[list[str]] = []  # rows of cells not yet converted, at most BLOCK
    row = filled = 0
    for cells in rows:
        if not cells:  # blank line
            continue
        row += 1
        if len(cells) != len(header):
            filled = _convert(block, header, columns, filled, source)  # a bad cell in a row before comes first
            raise PatternError(f"row has {len(cells)} cells, the header has {len(header)}", source, row)
        block.append(cells)
        if len(block) == BLOCK:
            filled = _convert(block, header, columns, filled, source)
    filled = _convert(block, header, columns, filled, source)
    return {name: column[:filled] for name, column in zip(header, columns)}


def _convert(block: list[list[str]], header: list[str], columns: list[np.ndarray], filled: int, source: str) -> int:
    """Convert the rows of cells ``block`` (emptied) into the columns after their ``filled`` rows; the new row
    count. numpy converts a ``str`` as ``float()`` does; on a cell it cannot convert, the cells are read one
    by one in file order so that the error names the first bad one."""
    try:
        for texts, column in zip(zip(*block), columns):
            column[filled:filled + len(block)] = np.array(texts, dtype=float)
    except ValueError:
        for i, cells in enumerate(block):
            for name, cell in zip(header, cells):
                _number(cell, source, filled + i + 1, name)
        raise
    count = len(block)
    block.clear()
    return filled + count


def _read_header(rows: Iterator[list[str]], source: str) -> list[str]:
    for cells in rows:
        if cells:
            header = [cell.strip() for cell in cells]
            break
    else:
        raise PatternError("empty file: expected a header row and one row per sample", source)
    seen: set[str] = set()
    for name in header:
        if name in seen:
            raise PatternError("column appears twice in the header", source, column=name)
        seen.add(name)
    return header


def _number(cell: str, source: str, row: int, column: str) -> float:
    try:
        return float(cell)
    except ValueError:
        raise PatternError(f"{cell!r} is not a number", source, row, column) from None


class CsvWriter(BlockWriter):
    """Rows appended to a CSV text stream: the header before the first block, then one line per row."""

    def __init__(self, stream: IO[str], source: str):
        super().__init__(source)
        self._stream = stream

    def _begin(self, names: tuple[str, ...]) -> None:
        csv.writer(self._stream, lineterminator="\n").writerow(names)

    def _rows(self, columns: dict[str, np.ndarray], first: int) -> None:
        # the cells are numbers (format_cells): nothing to quote, so joined as csv.writer would write them
        rows = zip(*(format_cells(name, values) for name, values in columns.items()))
        self._stream.write("\n".join(map(",".join, rows)) + "\n")


def open_csv_writer(path: str | os.PathLike) -> AbstractContextManager[CsvWriter]:
    """A :class:`CsvWriter` on ``path``, atomic (:func:`~gaitfix.io.writer.open_block_writer`).

    Args:
        path: The ``.csv`` file to create or replace.

    Raises:
        InputError: The file cannot be written.
    """
    return open_block_writer(path, "w", lambda stream: CsvWriter(stream, str(path)))
