"""Reading and writing gait pattern files (``docs/gait-pattern.md``).

The format follows the file extension: ``.csv`` or ``.mcap``. Both hold the
same columns in SI units (s, m, rad, N; world frame), and converting one
into the other and back gives the same numbers bit for bit. Every writer is
atomic (:func:`gaitfix.io.atomic.atomic_write`)::

    from gaitfix.io import read_pattern, write_pattern
    pattern = read_pattern("walk.csv")
    write_pattern(pattern, "walk.mcap", metadata={"robot": "biped130"})
"""

from __future__ import annotations

import os
from pathlib import Path

from gaitfix.errors import InputError
from gaitfix.io.csvfile import read_csv_columns, to_pattern, write_csv
from gaitfix.io.mcapfile import read_mcap_columns, read_metadata, write_mcap
from gaitfix.pattern import GaitPattern, gives_com

__all__ = ["read_pattern", "write_pattern", "read_metadata", "pattern_format", "EXTENSIONS"]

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


def read_pattern(path: str | os.PathLike, robot=None) -> GaitPattern:
    """Read and validate a gait pattern file.

    Args:
        path: A ``.csv`` or ``.mcap`` file.
        robot: The :class:`~gaitfix.robot.model.Robot` the pattern is for: a
            file giving the CoM (``com_x, com_y, com_z``) in place of the root
            position is converted with it (:mod:`gaitfix.robot.com_input`);
            without one, such a file is a PatternError.

    Returns:
        The pattern, with ``source`` set to ``str(path)``.

    Raises:
        InputError: An unknown extension or an unreadable file.
        PatternError: A file that breaks the contract (names file, row,
            column).
    """
    source = str(path)
    columns = read_csv_columns(path) if pattern_format(path) == ".csv" else read_mcap_columns(path)
    if robot is not None and gives_com(columns, source):
        from gaitfix.robot.com_input import com_to_root

        return com_to_root(robot, columns, source)
    return to_pattern(columns, source)


def write_pattern(pattern: GaitPattern, path: str | os.PathLike, metadata: dict | None = None) -> None:
    """Write a gait pattern file, atomically.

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
    kind = pattern_format(path)
    try:
        if kind == ".csv":
            write_csv(pattern, path)
        else:
            write_mcap(pattern, path, metadata)
    except OSError as error:
        raise InputError(f"{path}: cannot write: {error.strerror or error}") from None
