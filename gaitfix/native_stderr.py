"""What C and C++ libraries print on the process's stderr, captured instead of shown.

urdfdom (under Pinocchio's URDF parser) and MuJoCo's model compiler write
their diagnostics straight to file descriptor 2, several lines each, before
gaitfix can say anything. :func:`quiet_native` runs one such call with fd 2
redirected to a temporary file (restored however the call ends), so that the
user sees only gaitfix's own line; :func:`gist` makes one line of what was
captured, for that line. A call that fails, or succeeds but printed something
(urdfdom's "is not a float" means it dropped a value and built another
robot), is a :class:`~gaitfix.errors.ConfigError` quoting the gist.
"""

from __future__ import annotations

import os
import re
import sys
import tempfile
from collections.abc import Callable
from contextlib import contextmanager
from typing import TypeVar

from gaitfix.errors import ConfigError

T = TypeVar("T")

GIST_LENGTH = 300
"""Longest gist [characters]; a longer one is cut with an ellipsis."""
GIST_MESSAGES = 2
"""How many of the captured messages a gist quotes."""
_NOISE = re.compile(r"^\s*(at line \d+ in \S+|in .*\.(cpp|cc|c|h|hpp)(:\d+)?)\s*$")
"""Lines that only say where in the C++ sources a message comes from."""
_PREFIX = re.compile(r"^\s*(Error|Warning|WARNING|ERROR)\s*:\s*")


class Captured:
    """What was written on fd 2 during a :func:`captured_stderr` block (``text``, set when it ends)."""

    text = ""


@contextmanager
def captured_stderr():
    """Redirect file descriptor 2 to a temporary file for the block; yield a :class:`Captured`.

    Python's ``sys.stderr`` is flushed first so nothing of gaitfix's own is
    captured; fd 2 is restored however the block ends. Without a usable fd 2
    (closed) or a temporary file (full or read-only temporary folder), the
    block runs uncaptured.
    """
    captured = Captured()
    redirect = _redirect()
    if redirect is None:
        yield captured
        return
    saved, sink = redirect
    with sink:
        try:
            yield captured
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            sink.seek(0)
            captured.text = sink.read().decode("utf-8", errors="replace")


def _redirect():
    """fd 2 pointed to a new temporary file: ``(a duplicate of the old fd 2, the file)``, or None."""
    try:
        sink = tempfile.TemporaryFile()
    except OSError:
        return None
    try:
        saved = os.dup(2)
    except OSError:
        sink.close()
        return None
    sys.stderr.flush()
    os.dup2(sink.fileno(), 2)
    return saved, sink


def gist(text: str) -> str:
    """One line of a library's captured messages: the first :data:`GIST_MESSAGES` (the cause, then what it
    was in: urdfdom names the link or joint second), without ``Error:`` prefixes and the C++ source
    locations (:func:`one_line`)."""
    lines = [line for line in text.splitlines() if line.strip() and not _NOISE.match(line)]
    return one_line("; ".join(_PREFIX.sub("", line) for line in lines[:GIST_MESSAGES]))


def one_line(text: str) -> str:
    """``text`` without an ``Error:`` prefix, whitespace (newlines too) collapsed, at most
    :data:`GIST_LENGTH` characters."""
    line = " ".join(_PREFIX.sub("", text.strip()).split())
    return line if len(line) <= GIST_LENGTH else line[: GIST_LENGTH - 1] + "…"


def quiet_native(call: Callable[[], T], what: str, source: str) -> T:
    """``call()`` with its fd-2 output captured (:func:`captured_stderr`).

    Args:
        call: The library call (Pinocchio's URDF parser, MuJoCo's compiler, …).
        what: What it does, for the message (``"Pinocchio cannot read the URDF"``).
        source: The file it reads, for the message.

    Raises:
        ConfigError: the call raised (message: the captured gist, else the exception's), or it returned
            but printed something (message: the gist; a library that complains has read another file
            than the one given).
    """
    failure: Exception | None = None
    with captured_stderr() as captured:
        try:
            result = call()
        except Exception as exc:  # the libraries raise plain ValueError/RuntimeError
            failure = exc
    said = gist(captured.text)
    if failure is not None:
        detail = said or one_line(str(failure)) or type(failure).__name__
        raise ConfigError(f"{what}: {detail}", source) from None
    if said:
        raise ConfigError(f"{what}: {said}", source)
    return result
