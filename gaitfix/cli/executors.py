"""Where a batch's jobs run: three executors behind one interface, the same records and files from each.

:func:`run_jobs` hands every :class:`~gaitfix.cli.batch.Job` to an executor
and collects, as each ends, its :class:`~gaitfix.cli.batch.FileResult`, in
job order. An executor is a context manager whose ``run(jobs)`` is a
generator of ``(index, record)`` as the jobs end, each job's outputs written
before its record is yielded; closing the generator early (an exception,
Ctrl-C) stops what is still running. Every executor runs a job with
:func:`gaitfix.cli.batch.run_job`, the code of a single-file run, so the
outputs, reports and summary rows are the same bytes whichever ran them
(the time column apart):

- :class:`InProcess` (``--jobs 1``, one input): one job after the other in
  this process, with the robot already loaded.
- :class:`Processes` (``--jobs N``): ``spawn``-ed worker processes of this
  machine (:mod:`gaitfix.cli.pool`: a dead worker costs its own file only).
- :class:`gaitfix.cli.cluster.DaskExecutor` (``--scheduler ADDR`` or
  ``DASK_SCHEDULER_ADDRESS``, ``--cluster local:N``): one task per job on a Dask
  cluster, without a shared filesystem unless ``--shared-fs``.

:func:`open_executor` picks one from the command's options.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from contextlib import closing

from gaitfix.cli.batch import FileResult, lost_result, run_job
from gaitfix.errors import InputError


class _ThisMachine:
    """An executor with nothing to open or close (its processes live as long as its ``run``)."""

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        pass


class InProcess(_ThisMachine):
    """The jobs one after the other in this process (the robot loaded once, or given)."""

    def __init__(self, robot=None):
        self.robot = robot

    def run(self, jobs: Sequence) -> Iterator[tuple[int, FileResult]]:
        """``(index, record)`` of each job, in order."""
        for index, job in enumerate(jobs):
            yield index, run_job(job, self.robot)


class Processes(_ThisMachine):
    """The jobs in at most ``workers`` spawned processes of this machine (:func:`gaitfix.cli.pool.imap_in_processes`,
    each process loading the robot once); a job whose worker died on both attempts gets :func:`lost_result`."""

    def __init__(self, workers: int):
        self.workers = workers

    def run(self, jobs: Sequence) -> Iterator[tuple[int, FileResult]]:
        """``(index, record)`` of each job as it ends; closed early, every worker is stopped."""
        from gaitfix.allocator import reuse_freed_arrays
        from gaitfix.cli.pool import WorkerLost, imap_in_processes

        workers = min(self.workers, len(jobs))
        with closing(imap_in_processes(run_job, jobs, workers, initializer=reuse_freed_arrays)) as ended:
            for index, outcome in ended:
                yield index, lost_result(jobs[index], outcome) if isinstance(outcome, WorkerLost) else outcome


def run_jobs(jobs: Sequence, executor=None, on_done: Callable[[FileResult], None] | None = None) -> list[FileResult]:
    """Run ``jobs`` with ``executor`` (default :class:`InProcess`); their records in job order.

    ``on_done`` is called with each record as it comes (for a progress bar). An exception here (Ctrl-C as
    :class:`~gaitfix.signals.Interrupted`) stops the executor's work and goes on; the files of the jobs
    that ended are kept, the others are not written.
    """
    executor = executor or InProcess()
    results: list = [None] * len(jobs)
    with closing(executor.run(jobs)) as ended:
        for index, result in ended:
            results[index] = result
            if on_done is not None:
                on_done(result)
    return results


def parse_cluster(spec: str) -> int:
    """The worker count of ``--cluster local:N`` (N ≥ 1).

    Raises:
        InputError: ``--cluster SPEC`` is not ``local:N``.
    """
    kind, _, count = spec.partition(":")
    if kind != "local" or not count.isdigit() or int(count) < 1:
        raise InputError(f"--cluster {spec!r}: expected local:N, N worker processes on this machine (local:2)")
    return int(count)


def open_executor(jobs: Sequence, workers: int, robot=None, robot_path: str | None = None,
                  scheduler: str | None = None, cluster: str | None = None, shared_fs: bool = False):
    """The executor of the command's options: a Dask client for ``scheduler`` or ``cluster``, else
    :class:`Processes` for ``workers`` > 1 and several jobs, else :class:`InProcess` with ``robot``.

    Raises:
        InputError: ``scheduler`` and ``cluster`` both given, ``--jobs`` with either, a bad ``cluster``,
            Dask's distributed not installed (``pip install 'gaitfix[cluster]'``), a scheduler unreachable.
    """
    if scheduler is not None and cluster is not None:
        raise InputError("give --scheduler ADDR or --cluster local:N, not both")
    if scheduler is None and cluster is None:
        if shared_fs:
            raise InputError("--shared-fs is for --scheduler or --cluster (--jobs workers read and write the paths)")
        return Processes(workers) if workers > 1 and len(jobs) > 1 else InProcess(robot)
    option = "--scheduler" if scheduler is not None else "--cluster"
    if workers > 1:
        raise InputError(f"--jobs {workers} is for this machine's processes; with {option} the cluster's workers "
                         "run the files")
    local_workers = None if cluster is None else parse_cluster(cluster)
    from gaitfix.cli.cluster import DaskExecutor, connect, require_distributed

    require_distributed(option)
    client, local = connect(scheduler, local_workers)
    return DaskExecutor(client, local, robot_path, shared_fs)
