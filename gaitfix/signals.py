"""Signals as exceptions: SIGINT, SIGTERM and SIGHUP unwind the stack as Ctrl-C does, then exit 128 + the signal.

Python turns SIGINT into :class:`KeyboardInterrupt`; SIGTERM and SIGHUP kill the
process where it stands, so no ``finally`` runs and temporaries stay behind.
:func:`raise_on_signals` makes each of them raise :class:`Interrupted` (a
:class:`KeyboardInterrupt`) in the main thread, at the next bytecode: every
``finally`` and ``except BaseException`` on the stack runs, as for Ctrl-C.

Guarantees, for code that cleans up on the way out:

- the exception is raised between two Python bytecodes of the main thread,
  never inside a system call that already returned (a rename either happened
  or not);
- once one signal was raised, the process is unwinding: further SIGINT,
  SIGTERM and SIGHUP are ignored, so cleanup (removing temporaries, rolling
  back a publication, stopping worker processes) is not itself interrupted.
  SIGKILL still ends the process; cleanup is bounded so that it is not needed.

A signal that was ignored when the process started (``nohup``'s SIGHUP, SIGINT
of a background job of a non-interactive shell) stays ignored, as the caller asked.

The exit code is ``128 + signal`` (130 SIGINT, 143 SIGTERM, 129 SIGHUP), the
shell's convention, and the message one line: ``interrupted (SIGTERM)``.
"""

from __future__ import annotations

import signal
from collections.abc import Iterable

HANDLED = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
"""The signals that end a command cleanly."""

_raised: int | None = None
"""The signal already raised in this process, if any (then the others are ignored)."""


class Interrupted(KeyboardInterrupt):
    """A signal asked the process to stop; raised where the main thread was.

    Attributes:
        signum: The signal number.
    """

    def __init__(self, signum: int):
        self.signum = signum
        super().__init__(f"interrupted ({signal.Signals(signum).name})")


def signal_number(error: KeyboardInterrupt) -> int:
    """The signal behind a :class:`KeyboardInterrupt` (SIGINT for Python's own)."""
    return getattr(error, "signum", signal.SIGINT)


def exit_code(error: KeyboardInterrupt) -> int:
    """``128 + signal``: 130 for SIGINT, 143 for SIGTERM, 129 for SIGHUP."""
    return 128 + signal_number(error)


def message(error: KeyboardInterrupt) -> str:
    """The one line to print: ``interrupted (SIGINT)``."""
    return f"interrupted ({signal.Signals(signal_number(error)).name})"


def _raise(signum: int, frame) -> None:
    global _raised
    if _raised is not None:  # already unwinding: let the cleanup finish
        return
    _raised = signum
    raise Interrupted(signum)


def raise_on_signals(signums: Iterable[int] = HANDLED, keep_ignored: bool = True) -> None:
    """Make each signal of ``signums`` raise :class:`Interrupted` in the main thread (call from it).

    Args:
        signums: The signals.
        keep_ignored: Leave a signal that is ignored (``SIG_IGN``) ignored.
    """
    for signum in signums:
        if keep_ignored and signal.getsignal(signum) is signal.SIG_IGN:
            continue
        signal.signal(signum, _raise)
