"""Temporary files beside a target: unnamed (Linux ``O_TMPFILE``) where possible, else short named ones.

An unnamed temporary has no name in its folder: whatever happens to the
process (``SIGKILL``, a power cut), nothing is left behind. It gets a name
only when it is published: :func:`give_name` links it (through
``/proc/self/fd``) to a short name beside the target, which the publisher then
renames onto the target (:mod:`gaitfix.io.atomic`).

Where ``O_TMPFILE`` is not supported (the kernel, the file system, or no
``/proc``), the temporary is created under a name from the start. Every name
is ``.gaitfix-<pid>-<8 hex digits>.tmp`` (:func:`temp_name`): short whatever
the target's length, so any legal target name works. :func:`sweep` removes
such names left by processes that no longer run, and the
``.<target>.<pid>.<hex>.tmp`` names of earlier gaitfix versions.
"""

from __future__ import annotations

import contextlib
import errno
import os
import re
import secrets
import time
from dataclasses import dataclass
from pathlib import Path

PREFIX = ".gaitfix-"
"""Named temporaries are ``.gaitfix-<pid>-<8 hex digits><suffix>`` (:func:`temp_name`)."""
STALE_AGE = 60.0
"""A named temporary of a dead process is removed once unmodified for this long [s] (a process of
another pid namespace sharing the folder may have that pid number and still be writing)."""

_NAME = re.compile(r"\.gaitfix-(\d+)-[0-9a-f]{8}(\.[A-Za-z0-9]{1,8})?")
_NO_TMPFILE = {errno.EOPNOTSUPP, errno.EISDIR, errno.EINVAL, errno.ENOTSUP}
"""``os.open(folder, O_TMPFILE)`` errors meaning the kernel or file system lacks it."""
_swept: set[tuple[str, str | None]] = set()
"""(folder, None) and (folder, target name) this process has swept already."""


@dataclass
class Temp:
    """A temporary for ``target``: its open file (``fd``, None once closed) and its name (None while unnamed)."""

    target: Path
    fd: int | None
    name: Path | None

    def close(self) -> None:
        if self.fd is not None:
            with contextlib.suppress(OSError):
                os.close(self.fd)
            self.fd = None

    def discard(self) -> None:
        """Close and remove it (an unnamed one vanishes with its file descriptor)."""
        self.close()
        remove_quietly(self.name)
        self.name = None


def temp_name(folder: Path, suffix: str = ".tmp") -> Path:
    """A fresh short name in ``folder``: ``.gaitfix-<pid>-<8 hex digits><suffix>``."""
    return folder / f"{PREFIX}{os.getpid()}-{secrets.token_hex(4)}{suffix}"


def remove_quietly(path: Path | None) -> None:
    if path is not None:
        with contextlib.suppress(OSError):
            path.unlink()


def _unnamed_supported() -> bool:
    return hasattr(os, "O_TMPFILE") and os.path.isdir("/proc/self/fd")


def create(target: Path, suffix: str | None = None) -> Temp:
    """A new temporary in ``target``'s (existing) folder, open for writing, permissions ``0o666`` minus the
    umask: unnamed where supported, unless ``suffix`` asks for a named one ending so (a writer that picks its
    format from the name).

    Raises:
        OSError: It cannot be created.
    """
    folder = target.parent
    sweep(folder, target.name)
    if suffix is None and _unnamed_supported():
        try:
            return Temp(target, os.open(folder, os.O_TMPFILE | os.O_WRONLY, 0o666), None)
        except OSError as error:
            if error.errno not in _NO_TMPFILE:
                raise
    name = temp_name(folder, suffix or ".tmp")
    return Temp(target, os.open(name, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666), name)


def give_name(temp: Temp) -> None:
    """Link an unnamed temporary to a short name beside its target (a named one is left as it is).

    Raises:
        OSError: The link cannot be made (a read-only or full file system).
    """
    if temp.name is not None:
        return
    folder = os.open(temp.target.parent, os.O_RDONLY | os.O_DIRECTORY)
    try:  # a dir_fd makes os.link use linkat(AT_SYMLINK_FOLLOW) (plain link(2) would link the /proc symlink)
        while temp.name is None:
            name = temp_name(temp.target.parent)
            try:
                os.link(f"/proc/self/fd/{temp.fd}", name.name, dst_dir_fd=folder, follow_symlinks=True)
            except FileExistsError:
                continue
            temp.name = name
    finally:
        os.close(folder)


def _running(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # EPERM: someone else's process
        return True
    return True


def sweep(folder: Path, target_name: str) -> None:
    """Remove, once per process, the named temporaries of dead processes in ``folder`` unmodified for
    :data:`STALE_AGE`: ``.gaitfix-PID-HEX.*``, and earlier versions' ``.TARGET.PID.HEX.tmp`` of ``target_name``."""
    key = (str(folder), target_name)
    if key in _swept:
        return
    ours = (str(folder), None) not in _swept
    _swept.update({key, (str(folder), None)})
    legacy = re.compile(re.escape(f".{target_name}.") + r"(\d+)\.[0-9a-f]{8}\.tmp")
    now = time.time()
    with contextlib.suppress(OSError), os.scandir(folder) as entries:
        for entry in entries:
            match = (_NAME.fullmatch(entry.name) if ours else None) or legacy.fullmatch(entry.name)
            if match is None or _running(int(match.group(1))):
                continue
            with contextlib.suppress(OSError):
                if now - entry.stat(follow_symlinks=False).st_mtime > STALE_AGE:
                    os.unlink(entry.path)
