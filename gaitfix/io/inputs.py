"""Input files opened as regular files only.

gaitfix reads some inputs more than once (a CSV's lines are counted before
they are parsed, an MCAP is read front to back and its summary from the end,
a robot's files are read again by workers and hashed for reports), so a FIFO,
a terminal or a device would hang it or give a different file each time. Every
input (pattern, robot config, URDF) must be a regular file: anything else is
one :class:`~gaitfix.errors.InputError` before any byte is read.
"""

from __future__ import annotations

import os
import stat
from typing import BinaryIO

from gaitfix.errors import InputError

_KINDS = ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a FIFO (named pipe)"), (stat.S_ISCHR, "a character device"),
          (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"))


def not_regular(mode: int) -> str | None:
    """What a file of ``st_mode`` ``mode`` is if not a regular file (``"a FIFO (named pipe)"``, …), else None."""
    if stat.S_ISREG(mode):
        return None
    return next((kind for test, kind in _KINDS if test(mode)), "not a regular file")


def not_regular_message(kind: str) -> str:
    """What to say of an input that is ``kind`` (:func:`not_regular`), after its name."""
    return f"not a regular file ({kind}); gaitfix reads its inputs more than once: give a file"


def open_regular(path: str | os.PathLike) -> BinaryIO:
    """Open ``path`` for reading in binary, only if it is a regular file (checked on the open file).

    The open does not block on a FIFO (``O_NONBLOCK``, cleared once the file is known to be regular).

    Raises:
        InputError: Not a regular file (names what it is).
        OSError: It cannot be opened (the caller says why, in its words).
    """
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    try:
        kind = not_regular(os.fstat(fd).st_mode)
        if kind is not None:
            raise InputError(f"{path}: {not_regular_message(kind)}")
        os.set_blocking(fd, True)
        return os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise


def check_regular(path: str | os.PathLike, message) -> None:
    """Raise ``message(kind)`` (an exception) if ``path`` exists and is not a regular file; files
    opened by other libraries (a URDF, meshes) are checked so, by name, before they are handed over."""
    try:
        mode = os.stat(path).st_mode
    except OSError:
        return  # missing or unreadable: the reader says so
    kind = not_regular(mode)
    if kind is not None:
        raise message(kind)
