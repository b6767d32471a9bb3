"""Atomic file writes: a reader never sees a half-written file.

Every gaitfix writer (patterns, reports, plots) goes through
:func:`atomic_write`. The data goes to a temporary file in the target's
folder, which replaces the target (``os.replace``) only once everything was
written; if anything fails the temporary file is removed and an existing
target is left as it was.
"""

from __future__ import annotations

import contextlib
import os
import secrets
from collections.abc import Iterator
from pathlib import Path
from typing import IO


def _temp_path(target: Path) -> Path:
    """A fresh, hidden temporary name next to ``target``."""
    return target.with_name(f".{target.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp")


def _remove_quietly(path: Path) -> None:
    with contextlib.suppress(FileNotFoundError):
        path.unlink()


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike, mode: str = "w") -> Iterator[IO]:
    """Open ``path`` for writing so that it appears complete or not at all.

    Text mode writes UTF-8 without newline translation (what is written is
    what ends up in the file, ``"\\n"`` included). The file gets the usual
    permissions (``0o666`` minus the umask), like a plain ``open``.

    Args:
        path: The file to create or replace.
        mode: ``"w"`` (text) or ``"wb"`` (binary).

    Yields:
        The open temporary file; write to it as to ``path``.

    Raises:
        ValueError: For any other ``mode``.
        OSError: If the folder does not exist or is not writable.
    """
    if mode not in ("w", "wb"):
        raise ValueError(f"atomic_write mode must be 'w' or 'wb', got {mode!r}")
    target = Path(path)
    temp = _temp_path(target)
    fd = os.open(temp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
    try:
        if mode == "w":
            stream = os.fdopen(fd, "w", encoding="utf-8", newline="")
        else:
            stream = os.fdopen(fd, "wb")
    except BaseException:
        os.close(fd)
        _remove_quietly(temp)
        raise
    try:
        with stream:
            yield stream
            stream.flush()
            os.fsync(stream.fileno())
        os.replace(temp, target)
    except BaseException:
        _remove_quietly(temp)
        raise
