"""Worker processes that die with their parent, where a dead worker costs only its own item.

:func:`map_in_processes` runs ``function(item)`` for each item in ``spawn``-ed
worker processes, one item at a time per worker, results in item order
(:func:`imap_in_processes`: each as it ends). What
:class:`concurrent.futures.ProcessPoolExecutor` does not:

- **A worker killed** (the out-of-memory killer's SIGKILL, a crash) loses only
  the item it was running: the other workers go on (a new one takes the dead
  one's place); once the other items are done, the item is run again, alone,
  in a fresh worker (the idle ones ended: the memory that may have been short
  is its own), and if that worker dies too its outcome is :class:`WorkerLost`.
  ``ProcessPoolExecutor`` instead breaks as a whole (``BrokenProcessPool``)
  and fails every item not finished, the healthy workers' included.
- **The parent killed**: each worker asks the kernel for SIGTERM when its
  parent dies (Linux ``prctl(PR_SET_PDEATHSIG)``; checked against a parent
  that died before), even by SIGKILL, and stops: nothing is left running nor
  written afterwards. (The signal comes when the parent's thread that started
  the worker ends: call from the thread that lives as long as the pool, the main one.)
- **The parent interrupted** (SIGINT, SIGTERM, SIGHUP as :class:`~gaitfix.signals.Interrupted`,
  any exception): what is queued is dropped, every worker gets SIGTERM, is
  waited for :data:`STOP_GRACE` seconds and then SIGKILLed, and the exception
  goes on; no worker outlives the call. Workers ignore SIGINT and SIGHUP (a
  terminal's Ctrl-C and hangup reach the whole process group): the parent decides.

In a worker, SIGTERM raises :class:`~gaitfix.signals.Interrupted` where the item's code is, so its
``finally`` blocks run (temporary files removed), and then the worker dies of SIGTERM.
"""

from __future__ import annotations

import ctypes
import os
import signal
import time
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from contextlib import closing
from dataclasses import dataclass
from multiprocessing import get_context
from multiprocessing.connection import wait

from gaitfix import signals

STOP_GRACE = 0.4
"""[s] How long stopped workers may take to unwind before SIGKILL."""
PR_SET_PDEATHSIG = 1
"""Linux prctl option: the signal a process gets when its parent dies."""
ATTEMPTS = 2
"""Runs of an item whose worker died: the first and one retry."""


@dataclass(frozen=True)
class WorkerLost:
    """The outcome of an item whose worker process died under it (on every attempt).

    Attributes:
        exitcode: The last worker's exit status (:attr:`multiprocessing.Process.exitcode`):
            ``-N`` when killed by signal N.
    """

    exitcode: int

    @property
    def signal(self) -> int | None:
        """The signal that killed the worker, or None if it exited."""
        return -self.exitcode if self.exitcode < 0 else None

    @property
    def cause(self) -> str:
        """``"killed by SIGKILL"`` or ``"exited with code 1"``."""
        if self.signal is None:
            return f"exited with code {self.exitcode}"
        try:
            return f"killed by {signal.Signals(self.signal).name}"
        except ValueError:
            return f"killed by signal {self.signal}"


class _Worker:
    """One worker process and the parent's end of its pipe; ``index``: the item it runs, or None."""

    def __init__(self, context, function: Callable, initializer: Callable | None):
        self.conn, self._child_conn = context.Pipe()
        self.process = context.Process(target=_serve, args=(self._child_conn, os.getpid(), function, initializer),
                                       daemon=True)
        self.index: int | None = None

    def start(self) -> None:
        """Start the process with the handled signals blocked: none can interrupt the start half-way (they are
        delivered after it), and the worker begins with them blocked, until it has its own handling."""
        blocked = signal.pthread_sigmask(signal.SIG_BLOCK, signals.HANDLED)
        try:
            self.process.start()
        finally:
            self._child_conn.close()
            signal.pthread_sigmask(signal.SIG_SETMASK, blocked)

    def run(self, index: int, item) -> None:
        self.index = index
        self.conn.send(item)


def imap_in_processes(function: Callable, items: Sequence, workers: int,
                      initializer: Callable | None = None) -> Iterator[tuple[int, object]]:
    """``(index, outcome)`` of every item as it ends, run in at most ``workers`` processes; the outcome is
    ``function(item)`` or :class:`WorkerLost`.

    ``function``, ``initializer`` (run once in each worker), the items and the results are pickled
    (module-level functions). Closing the generator before its end (``contextlib.closing``, an exception of
    the consumer) stops every worker, as an exception in this process does.
    """
    context = get_context("spawn")
    queue = deque(range(len(items)))
    attempts = [0] * len(items)
    live: list[_Worker] = []
    finished = 0
    try:
        while finished < len(items):
            _dispatch(queue, attempts, items, live, workers, lambda: _Worker(context, function, initializer))
            busy = [w for w in live if w.index is not None]
            ready = wait([w.conn for w in busy] + [w.process.sentinel for w in busy])
            for worker in busy:
                if worker.conn not in ready and worker.process.sentinel not in ready:
                    continue
                index = worker.index
                try:
                    outcome = worker.conn.recv()
                    worker.index = None
                except Exception:  # it died with its item (EOF), or was killed while sending
                    _forget(worker, live)
                    attempts[index] += 1
                    if attempts[index] < ATTEMPTS:
                        queue.append(index)
                        continue
                    outcome = WorkerLost(worker.process.exitcode)
                finished += 1
                yield index, outcome
        _close(live)
    except BaseException:  # GeneratorExit included: closed before its end
        _stop(live)
        raise


def map_in_processes(function: Callable, items: Sequence, workers: int, initializer: Callable | None = None,
                     on_done: Callable[[int, object], None] | None = None) -> list:
    """``function(item)`` of every item in at most ``workers`` processes; per item its result or :class:`WorkerLost`.

    As :func:`imap_in_processes`, in item order; ``on_done(index, outcome)`` is called in this process as each
    item ends.
    """
    outcomes: list = [None] * len(items)
    with closing(imap_in_processes(function, items, workers, initializer)) as ended:
        for index, outcome in ended:
            outcomes[index] = outcome
            if on_done is not None:
                on_done(index, outcome)
    return outcomes


def _dispatch(queue: deque, attempts: list[int], items: Sequence, live: list[_Worker], workers: int,
              start: Callable[[], _Worker]) -> None:
    """Give queued items to idle workers, starting workers up to ``workers``; a retried item runs alone, in a
    fresh worker."""
    for worker in [w for w in live if w.index is None and w.process.exitcode is not None]:
        _forget(worker, live)  # died between two items
    while queue:
        busy = [w for w in live if w.index is not None]
        index = queue[0]
        if any(attempts[w.index] for w in busy) or (attempts[index] and busy):
            return  # a retry is running, or one waits for the others to end
        if attempts[index]:  # a retry, alone: in a fresh worker, the idle ones ended (and the memory they hold)
            _close(live)
            live.clear()
        idle = [w for w in live if w.index is None]
        if not idle and len(live) >= workers:
            return
        if idle:
            worker = idle[0]
        else:
            worker = start()
            live.append(worker)  # before it starts: whatever happens next, it is stopped
            worker.start()
        queue.popleft()
        try:
            worker.run(index, items[index])
        except OSError:  # it has just died: its sentinel says so, and the item counts as run by it
            pass


def _forget(worker: _Worker, live: list[_Worker]) -> None:
    """A dead worker (or one whose message was cut short: then killed) out of ``live``, reaped."""
    live.remove(worker)
    if worker.process.exitcode is None:
        worker.process.kill()
    worker.process.join()
    worker.conn.close()


def _close(live: list[_Worker]) -> None:
    """End idle workers: each is told to stop; those that do not within :data:`STOP_GRACE` are stopped."""
    for worker in live:
        try:
            worker.conn.send(None)
        except OSError:
            pass
    _reap(live, time.monotonic() + STOP_GRACE)


def _stop(live: list[_Worker]) -> None:
    """SIGTERM to every worker (each unwinds its item), SIGKILL to those still alive after :data:`STOP_GRACE`."""
    for worker in live:
        if worker.process.pid is not None and worker.process.exitcode is None:
            worker.process.terminate()
    _reap(live, time.monotonic() + STOP_GRACE)


def _reap(live: list[_Worker], deadline: float) -> None:
    """Wait for the workers until ``deadline``, SIGKILL the rest; none is left running."""
    for worker in [w for w in live if w.process.pid is None]:  # interrupted before it started
        live.remove(worker)
        worker.conn.close()
    for worker in live:
        worker.process.join(max(0.0, deadline - time.monotonic()))
    for worker in live:
        if worker.process.exitcode is None:
            worker.process.kill()
            worker.process.join()
        worker.conn.close()


def _die_with_parent(parent_pid: int) -> None:
    """Ask for SIGTERM when the parent dies (Linux); exit now if it already did."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)
    except (OSError, AttributeError):  # not Linux: the parent's own handling stops the workers
        pass
    if os.getppid() != parent_pid:  # it died before the request: nobody would send the signal
        os._exit(128 + signal.SIGTERM)


def _serve(conn, parent_pid: int, function: Callable, initializer: Callable | None) -> None:
    """A worker's life: items from ``conn`` until None or the parent's end, each result sent back."""
    try:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGHUP, signal.SIG_IGN)
        signals.raise_on_signals([signal.SIGTERM], keep_ignored=False)
        signal.pthread_sigmask(signal.SIG_UNBLOCK, signals.HANDLED)  # blocked since the start (_Worker.start)
        _die_with_parent(parent_pid)
        if initializer is not None:
            initializer()
        while True:
            try:
                item = conn.recv()
            except EOFError:
                return
            if item is None:
                return
            conn.send(function(item))
    except KeyboardInterrupt as error:  # SIGTERM: the item's cleanup has run; die of it, as the parent sees
        signum = signals.signal_number(error)
        signal.signal(signum, signal.SIG_DFL)
        os.kill(os.getpid(), signum)
        os._exit(signals.exit_code(error))
