"""Atomic, all-or-nothing file writes: a reader never sees a half-written file, a command never half its outputs.

Every gaitfix writer (patterns, reports, plots, HTML, configs) goes through
:func:`atomic_write`. The data goes to an unnamed temporary file in the
target's folder (Linux ``O_TMPFILE``: it vanishes with the process, even on
``SIGKILL``), is flushed and ``fsync``-ed, and is *published* (linked to a
short temporary name, then ``os.replace``-d onto the target) only at the end.

Inside a :func:`publication`, every :func:`atomic_write` joins it: nothing is
published until the publication commits, when its files are published
together; on any exception (``KeyboardInterrupt`` and ``SystemExit``
included) every temporary is removed, every folder it created is removed
again if empty, and no target is touched. Outside one, each
:func:`atomic_write` is its own publication. If a replacement fails half-way
through a commit, the targets already replaced get their old files back
(kept by a hard link until the commit ends).

Where ``O_TMPFILE`` is not supported, named temporaries
``.gaitfix-PID-HEX.tmp`` are used instead; such names (also the short-lived
ones of a commit) left by processes that no longer run are removed the next
time a publication uses their folder. Temporary names are short whatever the
target's length, so any legal target name works.

A missing folder is created (with its parents). Every failure to create,
write, flush or publish a file is an :class:`~gaitfix.errors.InputError`
``PATH: cannot write: <reason>`` (:func:`cannot_write`).
"""

from __future__ import annotations

import contextlib
import contextvars
import errno
import io
import os
import re
import secrets
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import IO

from gaitfix.errors import InputError

TEMP_PREFIX = ".gaitfix-"
"""Named temporaries are ``.gaitfix-<pid>-<8 hex digits>.tmp`` (or another suffix, :func:`atomic_path`)."""

_TEMP_NAME = re.compile(r"\.gaitfix-(\d+)-[0-9a-f]{8}(\.[A-Za-z0-9]{1,8})?")
STALE_AGE = 60.0
"""A named temporary of a dead process is removed once this many seconds old [s]."""

_NO_TMPFILE = {errno.EOPNOTSUPP, errno.EISDIR, errno.EINVAL, errno.ENOTSUP}
"""``os.open(folder, O_TMPFILE)`` errors meaning the kernel or file system lacks it (use a named temporary)."""
_NO_LINK = {errno.EPERM, errno.EXDEV, errno.EMLINK, errno.EOPNOTSUPP, errno.ENOSYS}
"""``os.link`` errors meaning no hard link can be made there (no backup of the old target)."""

_current: contextvars.ContextVar[Publication | None] = contextvars.ContextVar("gaitfix_publication", default=None)
_swept: set[tuple[str, str | None]] = set()
"""(folder, None) and (folder, target name) whose stale temporaries this process already removed."""


def cannot_write(path: str | os.PathLike, error: OSError) -> InputError:
    """The InputError ``PATH: cannot write: <reason>`` for an OSError while writing ``path``."""
    return InputError(f"{path}: cannot write: {error.strerror or error}")


def _tmpfile_supported() -> bool:
    return hasattr(os, "O_TMPFILE") and os.path.isdir("/proc/self/fd")


def _temp_name(folder: Path, suffix: str = ".tmp") -> Path:
    return folder / f"{TEMP_PREFIX}{os.getpid()}-{secrets.token_hex(4)}{suffix}"


def _remove_quietly(path: Path | None) -> None:
    if path is not None:
        with contextlib.suppress(OSError):
            path.unlink()


def _running(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # EPERM: someone else's process
        return True
    return True


def _sweep(folder: Path, target_name: str) -> None:
    """Remove the named temporaries of dead processes in ``folder`` (once per folder per process):
    gaitfix's ``.gaitfix-PID-HEX.*`` and older versions' ``.TARGET.PID.HEX.tmp`` of ``target_name``."""
    key = (str(folder), target_name)
    if key in _swept:
        return
    first = (str(folder), None) not in _swept
    _swept.update({key, (str(folder), None)})
    legacy = re.compile(re.escape(f".{target_name}.") + r"(\d+)\.[0-9a-f]{8}\.tmp")
    now = time.time()
    with contextlib.suppress(OSError), os.scandir(folder) as entries:
        for entry in entries:
            match = (_TEMP_NAME.fullmatch(entry.name) if first else None) or legacy.fullmatch(entry.name)
            if match is None or _running(int(match.group(1))):
                continue
            with contextlib.suppress(OSError):
                if now - entry.stat(follow_symlinks=False).st_mtime > STALE_AGE:
                    os.unlink(entry.path)


class _TargetFile(io.FileIO):
    """The temporary's raw file: a failed write is ``cannot_write(target)``, not a bare OSError."""

    target: Path

    def write(self, data) -> int:
        try:
            return super().write(data)
        except OSError as error:
            raise cannot_write(self.target, error) from None


@dataclass
class _Temp:
    """One staged file: its target, the open temporary (``fd``) and its name once it has one."""

    target: Path
    fd: int | None
    name: Path | None

    def close(self) -> None:
        if self.fd is not None:
            with contextlib.suppress(OSError):
                os.close(self.fd)
            self.fd = None

    def discard(self) -> None:
        self.close()
        _remove_quietly(self.name)
        self.name = None


class Publication:
    """Files written to temporaries, published together by :meth:`commit` (see the module docstring)."""

    def __init__(self):
        self._staged: dict[str, _Temp] = {}
        self._folders: list[Path] = []
        self._closed = False

    @property
    def targets(self) -> list[Path]:
        """The targets staged so far, in order."""
        return [temp.target for temp in self._staged.values()]

    def _folder(self, target: Path) -> Path:
        """The target's folder, created (and remembered for :meth:`abort`) if missing."""
        folder = target.parent
        missing = []
        for parent in (folder, *folder.parents):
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
        _sweep(folder, target.name)
        return folder

    def _create(self, target: Path, suffix: str | None = None) -> _Temp:
        """A new temporary for ``target``: unnamed if possible (``suffix``: a named one ending so)."""
        folder = self._folder(target)
        if suffix is None and _tmpfile_supported():
            try:
                return _Temp(target, os.open(folder, os.O_TMPFILE | os.O_WRONLY, 0o666), None)
            except OSError as error:
                if error.errno not in _NO_TMPFILE:
                    raise
        name = _temp_name(folder, suffix or ".tmp")
        return _Temp(target, os.open(name, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666), name)

    def _stage(self, temp: _Temp) -> None:
        key = os.path.abspath(temp.target)
        if key in self._staged:  # written twice: the last one counts
            self._staged.pop(key).discard()
        self._staged[key] = temp

    def _name(self, temp: _Temp) -> None:
        """Link an unnamed temporary to a short name beside its target."""
        folder = os.open(temp.target.parent, os.O_RDONLY | os.O_DIRECTORY)
        try:  # a dir_fd makes os.link use linkat(AT_SYMLINK_FOLLOW) (plain link(2) would link the /proc symlink)
            while temp.name is None:
                name = _temp_name(temp.target.parent)
                try:
                    os.link(f"/proc/self/fd/{temp.fd}", name.name, dst_dir_fd=folder, follow_symlinks=True)
                except FileExistsError:
                    continue
                temp.name = name
        finally:
            os.close(folder)

    def commit(self) -> None:
        """Publish every staged file: all of them, or (on an error) none and the old targets back.

        Raises:
            InputError: ``PATH: cannot write: <reason>`` for the first target that failed.
        """
        if self._closed:
            return
        temps = list(self._staged.values())
        backups: list[tuple[_Temp, Path | None]] = []  # (temp, the old target's backup) in replacement order
        current = None
        try:
            for current in temps:
                self._name(current)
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
                _remove_quietly(backup)
            self.abort()
            if isinstance(error, OSError) and current is not None:
                raise cannot_write(current.target, error) from None
            raise
        for _, backup in backups:
            _remove_quietly(backup)
        self._staged.clear()
        self._closed = True
        self._remove_empty_folders()

    def _remove_empty_folders(self) -> None:
        """Remove the folders this publication created that hold nothing (a failed output's)."""
        for folder in reversed(self._folders):
            with contextlib.suppress(OSError):
                folder.rmdir()

    @staticmethod
    def _backup(target: Path) -> Path | None:
        """A hard link keeping the old ``target`` until the commit ends (None: no old file, or no links there)."""
        while True:
            name = _temp_name(target.parent)
            try:
                os.link(target, name, follow_symlinks=False)
                return name
            except FileExistsError:  # that temporary name is taken: draw another
                continue
            except FileNotFoundError:
                return None
            except OSError as error:
                if error.errno in _NO_LINK or error.errno == errno.EISDIR:
                    return None
                raise

    def abort(self) -> None:
        """Remove every temporary and every folder this publication created (if still empty)."""
        if self._closed:
            return
        self._closed = True
        for temp in self._staged.values():
            temp.discard()
        self._staged.clear()
        self._remove_empty_folders()


@contextlib.contextmanager
def publication() -> Iterator[Publication]:
    """Collect every :func:`atomic_write` inside the ``with``; publish them together on normal exit.

    :meth:`Publication.commit` may also be called inside the ``with`` (to
    publish before raising an error that still has complete outputs: a
    divergence's report); an exception afterwards then leaves them published.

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
    target = Path(path)
    current = _current.get()
    if current is None:
        with publication(), atomic_write(target, mode) as stream:
            yield stream
        return
    try:
        temp = current._create(target)
    except OSError as error:
        raise cannot_write(target, error) from None
    try:
        raw = _TargetFile(temp.fd, "w", closefd=False)
        raw.target = target
        binary = io.BufferedWriter(raw)
        stream = binary if mode == "wb" else io.TextIOWrapper(binary, encoding="utf-8", newline="")
    except BaseException:
        temp.discard()
        raise
    try:
        yield stream
    except BaseException:
        _close_quietly(stream)
        temp.discard()
        raise
    try:
        stream.flush()
        os.fsync(temp.fd)
        stream.close()
    except BaseException as error:
        _close_quietly(stream)
        temp.discard()
        if isinstance(error, OSError):
            raise cannot_write(target, error) from None
        raise
    current._stage(temp)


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
    target = Path(path)
    current = _current.get()
    if current is None:
        with publication(), atomic_path(target, suffix) as name:
            yield name
        return
    try:
        temp = current._create(target, suffix)
    except OSError as error:
        raise cannot_write(target, error) from None
    temp.close()
    try:
        yield temp.name
    except BaseException:
        temp.discard()
        raise
    try:
        fd = os.open(temp.name, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
    except OSError as error:
        temp.discard()
        raise cannot_write(target, error) from None
    current._stage(temp)
