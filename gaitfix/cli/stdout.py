"""Standard output that cannot fail a command: a closed pipe or a full disk is reported once, at the end.

``gaitfix report … | head -1`` closes the pipe while gaitfix still writes its
table; ``> /dev/full`` fails every flush. A failed write must not turn into an
internal error nor stop the command halfway (its outputs are published, or
not, by the command alone), and Python's own flush at shutdown must not print
``Exception ignored``. :class:`GuardedStdout` takes the place of
``sys.stdout`` for the command: the first failed write or flush is kept in
:attr:`GuardedStdout.error`, the file descriptor is pointed to ``/dev/null``
(so every later write and the shutdown flush succeed, going nowhere), and the
command goes on. The command line then says ``stdout: cannot write: Broken
pipe`` in one line and exits 2 (:func:`stdout_error`), as ``cat`` or ``ls`` would.

A standard descriptor closed when gaitfix starts (``gaitfix … >&-``) is opened on ``/dev/null``
first (:func:`reopen_closed_fds`): else the next file gaitfix opens would get its number, and a
library's message to stdout or stderr would land in that file. Writing to a closed stdout is then
the error ``Bad file descriptor``.
"""

from __future__ import annotations

import errno
import os
from typing import IO

from gaitfix.errors import InputError


class GuardedStdout:
    """A text stream forwarding to ``stream`` whose write failures are kept, not raised.

    Attributes:
        error: The first :class:`OSError` of a write or flush, or None.
    """

    def __init__(self, stream: IO[str] | None):
        """``stream`` None: stdout was closed when the process started (:func:`reopen_closed_fds`), and the
        first text written is the error."""
        self._closed = stream is None
        self._stream = open(os.devnull, "w") if stream is None else stream
        self.error: OSError | None = None

    def write(self, text: str) -> int:
        if self._closed and text and self.error is None:
            self.error = OSError(errno.EBADF, os.strerror(errno.EBADF))
        if self.error is None:
            try:
                return self._stream.write(text)
            except OSError as error:
                self._failed(error)
        return len(text)

    def flush(self) -> None:
        if self.error is None:
            try:
                self._stream.flush()
            except OSError as error:
                self._failed(error)

    def _failed(self, error: OSError) -> None:
        """Keep ``error`` and point the descriptor to /dev/null: what stays in the buffer goes nowhere."""
        self.error = error
        try:
            fd = self._stream.fileno()
        except (OSError, ValueError):  # not a file descriptor (a test's stream): nothing to redirect
            return
        devnull = os.open(os.devnull, os.O_WRONLY)
        try:
            os.dup2(devnull, fd)
        finally:
            os.close(devnull)
        try:
            self._stream.flush()  # the buffer's rest, now to /dev/null
        except OSError:
            pass

    def __getattr__(self, name: str):
        return getattr(self._stream, name)


def stdout_error(stream: GuardedStdout) -> InputError | None:
    """The error to report after the command for a stdout that failed, after a last flush; None if it did not."""
    stream.flush()
    if stream.error is None:
        return None
    return InputError(f"stdout: cannot write: {stream.error.strerror or stream.error}")


def reopen_closed_fds() -> None:
    """Open ``/dev/null`` on each of the descriptors 0, 1, 2 that is closed (none is reused for a file)."""
    for fd in (0, 1, 2):
        try:
            os.fstat(fd)
        except OSError:
            devnull = os.open(os.devnull, os.O_RDONLY if fd == 0 else os.O_WRONLY)
            if devnull != fd:
                os.dup2(devnull, fd)
                os.close(devnull)
