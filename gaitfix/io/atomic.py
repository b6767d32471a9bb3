"""Atomic, all-or-nothing file writes: a reader never sees a half-written file, a command never half its outputs.

Every gaitfix writer (patterns, reports, plots, HTML, configs, video) goes
through :func:`atomic_write` (or :func:`atomic_path`). The data goes to a
temporary beside the target (:mod:`gaitfix.io.temporaries`: unnamed where
Linux ``O_TMPFILE`` allows, so that even ``SIGKILL`` leaves nothing), is
flushed and ``fsync``-ed, and is *published* (given a short name, then
``os.replace``-d onto the target) only at the end.

Inside a :func:`publication`, every :func:`atomic_write` joins it: nothing is
published until the publication commits, when its files are published
together; on any exception (``KeyboardInterrupt`` and ``SystemExit``
included) every temporary is removed and no target is touched. Outside one,
each :func:`atomic_write` is its own publication. If a replacement fails
half-way through a commit, the targets already replaced get their old files
back (kept by a hard link until the commit ends).

A missing folder is created (with its parents), and removed again when the
publication ends with nothing in it. Every failure to create, write, flush
or publish a file is an :class:`~gaitfix.errors.InputError`
``PATH: cannot write: <reason>`` (:func:`cannot_write`).
"""

from __future__ import annotations

import contextlib
import contextvars
import errno
import io
import os
from collections.abc import Iterator
from pathlib import Path
from typing import IO

from gaitfix.errors import InputError
from gaitfix.io import temporaries
from gaitfix.io.temporaries import Temp, remove_quietly, temp_name

_NO_LINK = {errno.EPERM, errno.EXDEV, errno.EMLINK, errno.EOPNOTSUPP, errno.ENOSYS, errno.EISDIR}
"""``os.link`` errors meaning no hard link of the old target can be made (then it has no backup)."""

_current: contextvars.ContextVar[Publication | None] = contextvars.ContextVar("gaitfix_publication", default=None)


def cannot_write(path: str | os.PathLike, error: OSError) -> InputError:
    """The InputError ``PATH: cannot write: <reason>`` for an OSError while writing ``path``."""
    return InputError(f"{path}: cannot write: {error.strerror or error}")


class _TargetFile(io.FileIO):
    """The temporary's raw file: a failed write is ``cannot_write(target)``, not a bare OSError."""

    target: Path

    def write(self, data) -> int:
        try:
            return super().write(data)
        except OSError as error:
            raise cannot_write(self.target, error) from None


class Publication:
    """Files written to temporaries, published together by :meth:`commit` (see the module docstring)."""

    def __init__(self):
        self._staged: dict[str, Temp] = {}
        self._folders: list[Path] = []

    def create(self, target: Path, suffix: str | None = None) -> Temp:
        """A temporary for ``target`` (:func:`gaitfix.io.temporaries.create`), its folder created if missing.

        Raises:
            OSError: The folder or the temporary cannot be created (``ENOTDIR``: a file in the way).
        """
        missing = []
        for parent in (target.parent, *target.parent.parents):
            if parent.is_dir():
                break
            missing.append(parent)
        for parent in reversed(missing):
            try:
                parent.mkdir()
            except FileExistsError:
                if not parent.is_dir():
                    raise OSError(errno.ENOTDIR, f"{parent} is not a folder") from None
                continue
            self._folders.append(parent)
        return temporaries.create(target, suffix)

    def stage(self, temp: Temp) -> None:
        """Add a complete (written and synced) temporary, to be published by :meth:`commit`."""
        key = os.path.abspath(temp.target)
        if key in self._staged:  # written twice: the last one counts
            self._staged.pop(key).discard()
        self._staged[key] = temp

    def commit(self) -> None:
        """Publish every file staged so far: all of them, or (on an error) none and the old targets back.

        Raises:
            InputError: ``PATH: cannot write: <reason>`` for the target that failed (none was published;
                every staged temporary is removed).
        """
        temps = list(self._staged.values())
        backups: list[tuple[Temp, Path | None]] = []  # (temp, the old target's backup) in replacement order
        current = None
        try:
            for current in temps:
                temporaries.give_name(current)
                current.close()
            for current in temps:
                backups.append((current, self._backup(current.target)))
                os.replace(current.name, current.target)
                current.name = None
        except BaseException as error:
            for temp, backup in reversed(backups):
                with contextlib.suppress(OSError):
                    if temp.name is None:  # replaced: put the old file back, or remove the new one
                        if backup is not None:
                            os.replace(backup, temp.target)
                        else:
                            temp.target.unlink()
                remove_quietly(backup)
            self.abort()
            if isinstance(error, OSError) and current is not None:
                raise cannot_write(current.target, error) from None
            raise
        for _, backup in backups:
            remove_quietly(backup)
        self._staged.clear()

    @staticmethod
    def _backup(target: Path) -> Path | None:
        """A hard link keeping the old ``target`` until the commit ends (None: no old file, or no link possible)."""
        while True:
            name = temp_name(target.parent)
            try:
                os.link(target, name, follow_symlinks=False)
                return name
            except FileExistsError:  # that temporary name is taken: draw another
                continue
            except FileNotFoundError:
                return None
            except OSError as error:
                if error.errno in _NO_LINK:
                    return None
                raise

    def abort(self) -> None:
        """Remove every temporary staged and not yet published."""
        for temp in self._staged.values():
            temp.discard()
        self._staged.clear()

    def close(self) -> None:
        """Remove the folders this publication created that hold nothing (those of failed outputs)."""
        for folder in reversed(self._folders):
            with contextlib.suppress(OSError):
                folder.rmdir()
        self._folders.clear()


@contextlib.contextmanager
def publication() -> Iterator[Publication]:
    """Collect every :func:`atomic_write` inside the ``with``; publish them together on normal exit.

    :meth:`Publication.commit` may also be called inside the ``with``: it
    publishes what was written so far (before raising an error that still
    has complete outputs: a divergence's report); an exception afterwards
    discards only what was written after it.

    Raises:
        InputError: A file could not be published (none was).
    """
    outer = Publication()
    token = _current.set(outer)
    try:
        yield outer
        _current.reset(token)
        token = None
        outer.commit()
    except BaseException:
        outer.abort()
        raise
    finally:
        if token is not None:
            _current.reset(token)
        outer.close()


def _close_quietly(stream) -> None:
    """Close after a failure: the first error is the one to report (a failing flush of the rest is not)."""
    with contextlib.suppress(OSError, InputError):
        stream.close()


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike, mode: str = "w") -> Iterator[IO]:
    """Open ``path`` for writing so that it appears complete or not at all (with the rest of its publication).

    Text mode writes UTF-8 without newline translation (what is written is
    what ends up in the file, ``"\\n"`` included). The file gets the usual
    permissions (``0o666`` minus the umask), like a plain ``open``. Missing
    folders are created.

    Args:
        path: The file to create or replace.
        mode: ``"w"`` (text) or ``"wb"`` (binary).

    Yields:
        The open temporary file; write to it as to ``path``.

    Raises:
        ValueError: For any other ``mode``.
        InputError: ``PATH: cannot write: <reason>`` when the file cannot be
            created, written, flushed or published; other exceptions of the
            code inside the ``with`` (an OSError included) pass unchanged.
    """
    if mode not in ("w", "wb"):
        raise ValueError(f"atomic_write mode must be 'w' or 'wb', got {mode!r}")
    with _temporary(path) as temp:
        raw = _TargetFile(temp.fd, "w", closefd=False)
        raw.target = temp.target
        binary = io.BufferedWriter(raw)
        stream = binary if mode == "wb" else io.TextIOWrapper(binary, encoding="utf-8", newline="")
        try:
            yield stream
        except BaseException:
            _close_quietly(stream)
            raise
        try:
            stream.flush()
            os.fsync(temp.fd)
            stream.close()
        except BaseException as error:
            _close_quietly(stream)
            if isinstance(error, OSError):
                raise cannot_write(temp.target, error) from None
            raise


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike, suffix: str) -> Iterator[Path]:
    """A named temporary beside ``path``, for a writer that needs a file name (ffmpeg); published like
    :func:`atomic_write` when the ``with`` ends without an exception (``fsync``-ed first).

    Args:
        path: The file to create or replace.
        suffix: The temporary's suffix (``".mp4"``: the writer may pick its format from it).

    Raises:
        InputError: ``PATH: cannot write: <reason>`` when it cannot be created, synced or published.
    """
    with _temporary(path, suffix) as temp:
        temp.close()
        yield temp.name
        try:
            fd = os.open(temp.name, os.O_RDONLY)
            try:
                os.fsync(fd)
            finally:
                os.close(fd)
        except OSError as error:
            raise cannot_write(temp.target, error) from None


@contextlib.contextmanager
def _temporary(path: str | os.PathLike, suffix: str | None = None) -> Iterator[Temp]:
    """A temporary for ``path`` in the current publication (outside one, in a publication of its own): staged
    when the ``with`` ends normally, removed on an exception.

    Raises:
        InputError: ``PATH: cannot write: <reason>`` when it cannot be created (or published, on its own).
    """
    target = Path(path)
    current = _current.get()
    if current is None:
        with publication(), _temporary(target, suffix) as temp:
            yield temp
        return
    try:
        temp = current.create(target, suffix)
    except OSError as error:
        raise cannot_write(target, error) from None
    try:
        yield temp
    except BaseException:
        temp.discard()
        raise
    current.stage(temp)
