"""Writing a pattern block by block, so that a long one is never held whole.

A block writer receives consecutive row blocks of one pattern (same columns
in the same order, any number of rows >= 1 each) and appends them to the
file; what ends up in the file depends on the rows only, never on where the
blocks were cut. Each format (:mod:`gaitfix.io.csvfile`,
:mod:`gaitfix.io.mcapfile`) subclasses :class:`BlockWriter`; :func:`gaitfix.io.write_pattern` writes
the whole pattern as one block.

Memory: the writer holds at most :data:`ROWS` rows as Python objects
(plus what the format buffers: one MCAP chunk), whatever the block size.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable, Iterator, Mapping
from typing import IO, TypeVar

import numpy as np

from gaitfix.io.atomic import atomic_write, cannot_write
from gaitfix.pattern.columns import CONTACT_COLUMNS
from gaitfix.pattern.gait_pattern import GaitPattern

ROWS = 4096
"""Rows formatted at a time: bounds the Python objects held (~40 columns x 4096 rows: ~10 MB)."""


def format_cells(name: str, values: np.ndarray) -> list[str]:
    """The cells of one column as text: ``repr`` of each float64, contact flags ``0``/``1``.

    ``repr`` is the shortest text that reads back bit for bit, and it is
    also how ``json`` writes a float (``float.__repr__``), so the CSV cells,
    the MCAP sample fields and the ``/tf`` translations are the same strings.

    Args:
        name: Column name.
        values: Its values, shape (n,).
    """
    if name in CONTACT_COLUMNS:
        return [str(int(v)) for v in values.tolist()]
    return list(map(repr, values.tolist()))


class BlockWriter:
    """Appends consecutive row blocks of one pattern to an open file (base of the formats' writers).

    Subclasses implement :meth:`_begin` (once, with the column names, before
    the first rows), :meth:`_rows` (at most :data:`ROWS` rows at a time) and
    :meth:`_end` (after the last rows).

    Attributes:
        source: The file name, for messages.
        metadata: Entries for the file's metadata (formats that have a place for them:
            MCAP's ``gaitfix`` record); may be completed until the writer closes.
        names: The column names, fixed by the first block (None before it).
        rows: Rows written so far.
    """

    def __init__(self, source: str):
        self.source = source
        self.metadata: dict = {}
        self.names: tuple[str, ...] | None = None
        self.rows = 0
        self._closed = False

    def write(self, block: GaitPattern | Mapping[str, np.ndarray]) -> None:
        """Append the rows of ``block``.

        Args:
            block: The next n >= 1 rows: a :class:`GaitPattern` (e.g.
                ``pattern.rows(start, stop)``, any size) or a mapping of
                column name to values of shape (n,). The blocks together must
                form a valid pattern; the writer checks only what the format
                needs (MCAP: ``t >= 0``, finite values), not the contract
                across blocks.

        Raises:
            ValueError: Columns other than the first block's (names or order),
                columns of unequal lengths, no rows, or a closed writer —
                programming errors, not user input.
            PatternError: The format cannot store a value (MCAP: ``t < 0``),
                naming the row counted from 1 over the whole pattern.
            InputError: The file cannot be written.
        """
        if self._closed:
            raise ValueError(f"{self.source}: the pattern writer is closed")
        columns = block.columns if isinstance(block, GaitPattern) else block
        names = tuple(columns)
        if self.names is not None and names != self.names:
            raise ValueError(f"{self.source}: a block's columns {', '.join(names)} differ from the first "
                             f"block's {', '.join(self.names)} (same names in the same order needed)")
        arrays = {name: np.asarray(values, dtype=np.float64).reshape(-1) for name, values in columns.items()}
        lengths = {len(values) for values in arrays.values()}
        if len(lengths) != 1 or 0 in lengths:
            raise ValueError(f"{self.source}: a block needs columns of one length >= 1, got lengths "
                             f"{sorted(lengths)}")
        (n,) = lengths
        try:
            if self.names is None:
                self._begin(names)
                self.names = names
            for start in range(0, n, ROWS):
                self._rows({name: values[start:start + ROWS] for name, values in arrays.items()},
                           self.rows + start)
        except OSError as error:
            raise cannot_write(self.source, error) from None
        self.rows += n

    def close(self) -> None:
        """Finish the file after the last block (OSError is the caller's to translate).

        Raises:
            ValueError: No rows were written.
        """
        if self.names is None:
            raise ValueError(f"{self.source}: the pattern writer was closed without any rows")
        self._closed = True
        self._end()

    def _begin(self, names: tuple[str, ...]) -> None:
        """Called once, before the first rows."""

    def _rows(self, columns: dict[str, np.ndarray], first: int) -> None:
        """Append at most :data:`ROWS` rows; ``first`` is the 0-based index of the first one in the pattern."""
        raise NotImplementedError

    def _end(self) -> None:
        """Called once, after the last rows."""


Writer = TypeVar("Writer", bound=BlockWriter)


@contextlib.contextmanager
def open_block_writer(path: str | os.PathLike, mode: str, make: Callable[[IO], Writer]) -> Iterator[Writer]:
    """``make(stream)`` on an :func:`~gaitfix.io.atomic.atomic_write` stream, closed and put in place on exit.

    On normal exit the writer is closed and the file replaces ``path``
    atomically; on an exception inside the ``with`` nothing is left behind
    and an existing ``path`` is untouched.

    Args:
        path: The file to create or replace.
        mode: ``"w"`` (text) or ``"wb"`` (binary), for :func:`atomic_write`.
        make: Builds the format's writer on the open stream (it may write a
            preamble).

    Raises:
        InputError: The file cannot be created, written or put in place
            (the OSError's message); an OSError raised by the code inside
            the ``with`` itself passes unchanged.
    """
    with atomic_write(path, mode) as stream:
        try:
            writer = make(stream)
        except OSError as error:
            raise cannot_write(path, error) from None
        yield writer
        try:
            writer.close()
        except OSError as error:
            raise cannot_write(path, error) from None
