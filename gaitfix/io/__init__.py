"""Reading and writing gait pattern files (``docs/gait-pattern.md``).

The format follows the file extension: ``.csv`` or ``.mcap``. Both hold the
same columns in SI units (s, m, rad, N; world frame), and converting one
into the other and back gives the same numbers bit for bit. Every writer is
atomic (:func:`gaitfix.io.atomic.atomic_write`)::

    from gaitfix.io import open_pattern_writer, read_pattern, write_pattern
    pattern = read_pattern("walk.csv")
    write_pattern(pattern, "walk.mcap", metadata={"robot": "biped130"})
    with open_pattern_writer("long.mcap", metadata={"robot": "biped130"}) as writer:
        for block in blocks:  # consecutive rows of one pattern: same bytes as write_pattern
            writer.write(block)
"""

from __future__ import annotations

import os
from contextlib import AbstractContextManager
from pathlib import Path

from gaitfix.errors import InputError
from gaitfix.io.csvfile import open_csv_writer, read_csv_columns, to_pattern
from gaitfix.io.mcap_reader import read_mcap_columns, read_metadata
from gaitfix.io.mcapfile import open_mcap_writer
from gaitfix.io.writer import BlockWriter
from gaitfix.pattern.gait_pattern import GaitPattern

__all__ = ["EXTENSIONS", "open_pattern_writer", "pattern_format", "read_metadata", "read_pattern", "write_pattern"]

EXTENSIONS = (".csv", ".mcap")
"""File extensions gaitfix reads and writes patterns in."""


def pattern_format(path: str | os.PathLike) -> str:
    """``".csv"`` or ``".mcap"`` from the file name (case-insensitive).

    Raises:
        InputError: Any other extension.
    """
    suffix = Path(path).suffix.lower()
    if suffix not in EXTENSIONS:
        raise InputError(
            f"{path}: unknown pattern file extension {suffix or '(none)'!r}; "
            f"valid extensions: {', '.join(EXTENSIONS)}"
        )
    return suffix


def read_columns(path: str | os.PathLike) -> dict:
    """The columns of a ``.csv`` or ``.mcap`` pattern file as read, before the contract is checked.

    Raises:
        InputError: An unknown extension or an unreadable file.
        PatternError: A file whose rows or columns cannot be read (names file, row, column).
    """
    return read_csv_columns(path) if pattern_format(path) == ".csv" else read_mcap_columns(path)


def read_pattern(path: str | os.PathLike) -> GaitPattern:
    """Read and validate a gait pattern file (the contract of docs/gait-pattern.md).

    A file giving the CoM (``com_x, com_y, com_z``) in place of the root position needs the robot:
    :func:`gaitfix.kinematics.com_input.load_pattern`; here it is a PatternError.

    Args:
        path: A ``.csv`` or ``.mcap`` file.

    Returns:
        The pattern, with ``source`` set to ``str(path)``.

    Raises:
        InputError: An unknown extension or an unreadable file.
        PatternError: A file that breaks the contract (names file, row, column).
    """
    return to_pattern(read_columns(path), str(path))


def open_pattern_writer(
    path: str | os.PathLike, metadata: dict | None = None
) -> AbstractContextManager[BlockWriter]:
    """Write a pattern file block by block, atomically, never holding the whole pattern.

    Use as ``with open_pattern_writer(path, metadata) as writer:
    writer.write(block)`` for consecutive row blocks of one pattern (same
    columns in the same order, any sizes >= 1; see
    :meth:`~gaitfix.io.writer.BlockWriter.write`). The file's bytes are those
    of :func:`write_pattern` of all the rows, wherever the blocks are cut. On
    normal exit the complete file replaces ``path``; on an exception inside
    the ``with`` nothing is left and an existing ``path`` is untouched.

    Args:
        path: A ``.csv`` or ``.mcap`` file to create or replace.
        metadata: As for :func:`write_pattern`.

    Raises:
        InputError: An unknown extension (at the call), or the file cannot
            be written.
        PatternError: From ``write``: a row the format cannot store (MCAP
            needs ``t >= 0``), its 1-based row counted over all blocks.
        ValueError: From ``write``: a block whose columns differ from the
            first block's (names or order), or no rows at all on exit — a
            programming error, not user input.
    """
    if pattern_format(path) == ".csv":
        return open_csv_writer(path)
    return open_mcap_writer(path, metadata)


def write_pattern(pattern: GaitPattern, path: str | os.PathLike, metadata: dict | None = None) -> None:
    """Write a gait pattern file, atomically (:func:`open_pattern_writer` with one block).

    Args:
        pattern: The pattern to write.
        path: A ``.csv`` or ``.mcap`` file to create or replace.
        metadata: Entries for the MCAP ``gaitfix`` metadata record (robot
            name, options that shaped the result); ignored for CSV, which
            has no place for them.

    Raises:
        InputError: An unknown extension, or the file cannot be written.
        PatternError: The pattern cannot be stored in that format (MCAP
            needs ``t >= 0``).
    """
    with open_pattern_writer(path, metadata) as writer:
        writer.write(pattern)
