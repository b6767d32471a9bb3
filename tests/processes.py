"""Real gaitfix processes for the signal and batch tests: start one, watch it and its workers in /proc (Linux)."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path


def _default_signals() -> None:
    """In the child: SIGINT and SIGHUP as a terminal's process has them (a non-interactive shell's background
    job, pytest under some runners, start with them ignored, and gaitfix keeps an ignored signal ignored)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.signal(signal.SIGHUP, signal.SIG_DFL)


def start_gaitfix(*args, cwd=None, session: bool = False, stdout=subprocess.PIPE) -> subprocess.Popen:
    """``python -m gaitfix.cli ARGS`` (the console script's main), stderr piped; ``session``: in a new
    session and process group (for :func:`os.killpg`, as a terminal's Ctrl-C reaches every process of the job)."""
    return subprocess.Popen([sys.executable, "-m", "gaitfix.cli", *map(str, args)], cwd=cwd, stdout=stdout,
                            stderr=subprocess.PIPE, text=True, preexec_fn=_default_signals,
                            start_new_session=session)


def _status(pid: int) -> dict[str, str]:
    try:
        lines = Path(f"/proc/{pid}/status").read_text().splitlines()
    except (FileNotFoundError, ProcessLookupError):
        return {}
    return dict(line.split(":\t", 1) for line in lines if ":\t" in line)


def catches(pid: int, signum: int) -> bool:
    """Whether process ``pid`` has a handler for ``signum`` (its /proc status SigCgt mask)."""
    mask = _status(pid).get("SigCgt")
    return mask is not None and bool(int(mask, 16) >> (signum - 1) & 1)


def alive(pid: int) -> bool:
    """Whether ``pid`` is a process that has not ended (a zombie has ended)."""
    state = _status(pid).get("State", "")
    return bool(state) and not state.startswith(("Z", "X"))


def children(pid: int) -> set[int]:
    """The live processes whose parent is ``pid``."""
    found = set()
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit() and _status(int(entry.name)).get("PPid") == str(pid) and alive(int(entry.name)):
            found.add(int(entry.name))
    return found


def workers(pid: int) -> set[int]:
    """The live worker processes of gaitfix ``pid`` (its children running multiprocessing's ``spawn_main``)."""
    found = set()
    for child in children(pid):
        try:
            if b"spawn_main" in Path(f"/proc/{child}/cmdline").read_bytes():
                found.add(child)
        except FileNotFoundError:
            pass
    return found


def bytes_read(pid: int) -> int:
    """Bytes process ``pid`` has read (/proc io rchar), 0 if it has ended."""
    try:
        lines = Path(f"/proc/{pid}/io").read_text().splitlines()
    except (FileNotFoundError, ProcessLookupError):
        return 0
    return int(dict(line.split(": ") for line in lines)["rchar"])


def wait_until(condition, timeout: float, step: float = 0.01) -> bool:
    """Poll ``condition()`` until it is true (True) or ``timeout`` seconds passed (False)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(step)
    return bool(condition())


def wait_for_handlers(process: subprocess.Popen, timeout: float = 30.0) -> None:
    """Wait until gaitfix has installed its signal handlers (so it is past its imports, in the command)."""
    assert wait_until(lambda: catches(process.pid, signal.SIGTERM) or process.poll() is not None, timeout), \
        "gaitfix did not start"
    assert process.poll() is None, process.communicate()
