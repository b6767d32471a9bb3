"""The batch's progress bar on stderr: files done and failed, samples per second, time left.

:class:`BatchProgress` wraps :func:`click.progressbar` (its bar and ETA, from
the files ended so far) and adds after it ``D done, F failed, R samples/s``:
R is the input samples of the ended files over the wall time since the start
[1/s]. Hidden (nothing written) when stderr is not a terminal or ``--quiet``.
"""

from __future__ import annotations

import sys
import time

import click


class BatchProgress:
    """A context manager; call :meth:`update` with each :class:`~gaitfix.cli.batch.FileResult` as it ends.

    Args:
        files: Number of files of the batch.
        hidden: Show nothing.
    """

    def __init__(self, files: int, hidden: bool):
        self.done = self.failed = self.samples = 0
        self.started = time.perf_counter()
        self._bar = click.progressbar(length=files, label="compensating", file=sys.stderr, hidden=hidden,
                                      show_eta=True, show_pos=True, item_show_func=self._counts)

    def __enter__(self) -> BatchProgress:
        self._bar.__enter__()
        return self

    def __exit__(self, *exc) -> None:
        self._bar.__exit__(*exc)

    def _counts(self, _item) -> str:
        """``D done, F failed, R samples/s`` (R over the time since the start)."""
        seconds = time.perf_counter() - self.started
        rate = self.samples / seconds if seconds > 0 else 0.0
        return f"{self.done} done, {self.failed} failed, {rate:.0f} samples/s"

    def update(self, result) -> None:
        """Count one ended file: done (exit 0) or failed; its input samples, if it was read."""
        if result.exit_code:
            self.failed += 1
        else:
            self.done += 1
        self.samples += result.samples or 0
        self._bar.update(1, result)
