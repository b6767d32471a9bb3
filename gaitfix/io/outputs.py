"""Output paths that would replace an input, or each other: refused before a command does any work.

A command lists every file it reads (pattern, robot config, the URDF it
names, mesh files) and every file it will write (pattern, report JSON, HTML,
each plot file, video), each with the option that names it;
:func:`check_outputs` compares them and raises one
:class:`~gaitfix.errors.InputError` naming both options and the path for the
first output that is the same file as an input or as an earlier output.

Two paths are the same file when they are, through any spelling (symlinks,
``..``, relative or absolute, hard links):

- both exist: the same ``(st_dev, st_ino)`` (``os.stat``, following symlinks);
- otherwise: the same ``os.path.realpath`` (symlinks of the existing part
  resolved, ``..`` and ``.`` removed, made absolute).

It also refuses, before any work, an output that cannot be written whatever
the disk: an existing folder, one under a file (``a.csv/out.json``), a name
longer than the file system's NAME_MAX or a path longer than its PATH_MAX. Other faults (a
full or read-only disk) show when the file is written
(:mod:`gaitfix.io.atomic`).
"""

from __future__ import annotations

import errno
import os
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from gaitfix.errors import InputError
from gaitfix.io.atomic import cannot_write


@dataclass(frozen=True)
class Use:
    """One file a command reads or writes.

    Attributes:
        option: How the user names it: ``-o``, ``--report``, ``INPUT``, ``--robot``,
            ``--robot's URDF``, …
        path: The path as given (or derived: ``DIR/NAME.report.json``, ``PLOTS/zmp_error.png``).
    """

    option: str
    path: str | os.PathLike


def identity(path: str | os.PathLike) -> tuple:
    """What makes two paths the same file: ``("inode", dev, ino)`` of an existing file, else
    ``("path", realpath)`` (see the module docstring)."""
    try:
        status = os.stat(path)
    except (OSError, ValueError):  # missing, a name too long, a NUL byte: compared by its resolved path
        return ("path", os.path.realpath(os.fspath(path)))
    return ("inode", status.st_dev, status.st_ino)


def _creatable(path: str | os.PathLike) -> None:
    """Raise OSError if ``path`` can never be written: a folder, under a file, or a name or path too long."""
    spelled = Path(path)
    if spelled.is_dir():
        raise OSError(errno.EISDIR, os.strerror(errno.EISDIR))
    existing = next(parent for parent in spelled.parents if os.path.exists(parent))
    if not existing.is_dir():
        raise OSError(errno.ENOTDIR, f"{existing} is not a folder")
    name_max, path_max = os.pathconf(existing, "PC_NAME_MAX"), os.pathconf(existing, "PC_PATH_MAX")
    if any(len(os.fsencode(part)) > name_max for part in spelled.parts) or len(os.fsencode(path)) >= path_max:
        raise OSError(errno.ENAMETOOLONG, os.strerror(errno.ENAMETOOLONG))


def check_outputs(inputs: Iterable[Use], outputs: Iterable[Use]) -> None:
    """Refuse an output that is the same file as an input or as another output, or that cannot be created.

    Args:
        inputs: Every file the command reads.
        outputs: Every file it writes, in the order the user gave them.

    Raises:
        InputError: ``OPTION PATH would replace the input INPUT-OPTION PATH (the same file); …`` or
            ``OPTION PATH and OTHER-OPTION PATH are the same file; …``, for the first collision;
            ``PATH: cannot write: <reason>`` for an output under a file or with a name too long.
    """
    read = {}
    for use in inputs:
        read.setdefault(identity(use.path), use)
    written: dict[tuple, Use] = {}
    for use in outputs:
        try:
            _creatable(use.path)
        except OSError as error:
            raise cannot_write(use.path, error) from None
        key = identity(use.path)
        if key in read:
            source = read[key]
            raise InputError(f"{use.option} {use.path} would replace the input {source.option} {source.path} "
                             f"(the same file); choose another {use.option}")
        if key in written:
            other = written[key]
            raise InputError(f"{use.option} {use.path} and {other.option} {other.path} are the same file; "
                             "give each output its own path")
        written[key] = use
