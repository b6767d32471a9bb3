"""A batch on a Dask cluster: one task per job, submitted to a :class:`distributed.Client`.

:class:`DaskExecutor` runs the jobs of :func:`gaitfix.cli.executors.run_jobs`
on the workers of a Dask scheduler (``--scheduler tcp://HOST:PORT``, or
``DASK_SCHEDULER_ADDRESS``) or of a :class:`distributed.LocalCluster` it starts
(``--cluster local:N``: N worker processes of one thread on 127.0.0.1).

- **What travels** (the default): the robot's files once per worker (scattered
  with ``broadcast=True``), each job with its input's bytes, and back its
  record and its outputs' bytes, written here (:mod:`gaitfix.cli.shipping`).
  With ``shared_fs`` the tasks carry the jobs' paths only; the workers read
  the inputs and robot and write the outputs themselves.
- **A window of tasks**: at most :data:`WINDOW` tasks per worker thread (of
  the cluster at the start; at least 2 tasks) are submitted at a time, the next
  as one ends: the scheduler holds the inputs of a window, not of the batch.
- **A worker that dies** under a task: the scheduler runs the task again on
  another worker (up to its ``distributed.scheduler.allowed-failures``, 3 by
  default); its outputs are written once, when its one result arrives. When
  every attempt died, the file's record is ``killed``, exit 2. A gaitfix error
  is not an exception of the task but its record (exit code and message), so
  the scheduler never retries it.
- **Interrupted** (Ctrl-C, any exception, the generator closed): the tasks not
  ended are cancelled, nothing more is written here; a local cluster is closed
  (its workers stopped). A task that a remote worker is running with ``shared_fs``
  still publishes its outputs (complete, atomically) when it ends.
"""

from __future__ import annotations

import logging
import uuid
from collections import deque
from collections.abc import Iterator, Sequence
from pathlib import Path

from gaitfix.cli.batch import INTERNAL_ERROR, KILLED, FileResult, run_job
from gaitfix.errors import InputError

WINDOW = 2
"""Tasks submitted at a time per worker thread (one running, one waiting its turn)."""
CONNECT_TIMEOUT = "10s"
"""How long the client tries to reach a scheduler."""
INSTALL = "pip install 'gaitfix[cluster]'"
QUIET_LOCAL_CLUSTER = {
    "distributed.admin.tick.interval": "500ms",
    "distributed.worker.memory.monitor-interval": "1s",
    "distributed.admin.system-monitor.interval": "2s",
    "distributed.admin.system-monitor.gil.enabled": False,
    "distributed.worker.profile.enabled": False,
}
"""Dask settings of the cluster ``--cluster local:N`` starts: its event loops' ticks, the workers' memory
monitor and system monitor less often, no statistical profiler and GIL monitor. Its workers share this
machine's cores with each other and with the client, and these wake-ups took CPU from the compensations
(docs/performance.md, "Dask"). A remote cluster keeps its own settings."""


def require_distributed(option: str) -> None:
    """Raise if Dask's ``distributed`` is not installed.

    Raises:
        InputError: ``--scheduler needs Dask's distributed package: pip install 'gaitfix[cluster]'``.
    """
    import importlib.util

    if importlib.util.find_spec("distributed") is None:
        raise InputError(f"{option} needs Dask's distributed package, which is not installed: {INSTALL}")


def connect(scheduler: str | None, local_workers: int | None):
    """A client of the scheduler at ``scheduler``, or of a new local cluster of ``local_workers`` processes;
    returns ``(client, cluster or None)``.

    Raises:
        InputError: The scheduler cannot be reached (``--scheduler ADDR: cannot connect: <reason>``).
    """
    from distributed import Client, LocalCluster

    logging.getLogger("distributed").setLevel(logging.ERROR)  # a worker's death is a record, not log lines
    # Dask's comms closed under a pending gather (Ctrl-C, a lost scheduler) log through tornado's callback logger
    # with a traceback; the batch reports those as its records and exit code, in one line.
    logging.getLogger("tornado.application").setLevel(logging.CRITICAL)
    if scheduler is None:
        import dask

        with dask.config.set(QUIET_LOCAL_CLUSTER):  # the workers take the config when spawned
            cluster = LocalCluster(n_workers=local_workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                                   dashboard_address=None, silence_logs=logging.ERROR,
                                   scheduler_kwargs={"dashboard_address": "127.0.0.1:0"})  # its HTTP server: any port
        try:
            return Client(cluster, set_as_default=False), cluster
        except BaseException:
            cluster.close()
            raise
    try:
        return Client(scheduler, timeout=CONNECT_TIMEOUT, set_as_default=False), None
    except (OSError, TimeoutError, ValueError) as error:
        raise InputError(f"--scheduler {scheduler}: cannot connect: {error}") from None


def run_on_worker(job) -> FileResult:
    """A job whose worker reads and writes its paths (``--shared-fs``): :func:`gaitfix.cli.batch.run_job`."""
    from gaitfix.allocator import reuse_freed_arrays

    reuse_freed_arrays()
    return run_job(job)


class DaskExecutor:
    """Jobs as tasks of a Dask client (see the module docstring); a context manager closing the client
    (and the local cluster it started).

    Args:
        client: A connected :class:`distributed.Client`.
        cluster: The :class:`distributed.LocalCluster` behind it if this process started it, else None.
        robot_path: The robot config TOML (shipped to the workers unless ``shared_fs``).
        shared_fs: The workers read and write the jobs' paths themselves.
    """

    def __init__(self, client, cluster, robot_path: str, shared_fs: bool = False):
        self.client, self.cluster, self.robot_path, self.shared_fs = client, cluster, robot_path, shared_fs

    def __enter__(self) -> DaskExecutor:
        return self

    def __exit__(self, *exc) -> None:
        try:
            self.client.close()
        finally:
            if self.cluster is not None:
                self.cluster.close()

    def run(self, jobs: Sequence) -> Iterator[tuple[int, FileResult]]:
        """``(index, record)`` of every job as it ends; its outputs are written before it is yielded."""
        import dask

        from gaitfix.cli.shipping import MAX_SHIPPED_BYTES, robot_files

        robot = None if self.shared_fs else self.client.scatter(robot_files(self.robot_path), broadcast=True,
                                                                hash=False)
        window = WINDOW * max(1, sum(self.client.nthreads().values()))  # no call into the client's loop after:
        #  a signal there would leave it inconsistent. The inputs travel in the tasks (sent again if a worker dies).
        with dask.config.set({"distributed.admin.large-graph-warning-threshold": f"{2 * MAX_SHIPPED_BYTES}B"}):
            yield from self._window(jobs, robot, window)

    def _window(self, jobs: Sequence, robot, window: int) -> Iterator[tuple[int, FileResult]]:
        """:meth:`run` with ``window`` tasks at a time; the ones not ended are cancelled when it is closed."""
        from distributed import as_completed

        token = uuid.uuid4().hex[:8]
        queue, running = deque(range(len(jobs))), {}
        ended = as_completed(loop=self.client.loop, with_results=True, raise_errors=False)  # results fetched by it
        try:
            while queue or running:
                while queue and len(running) < window:
                    index = queue.popleft()
                    try:
                        future = self._submit(jobs[index], f"gaitfix-{token}-{index}-{Path(jobs[index].source).name}",
                                              robot)
                    except InputError as error:  # its input cannot be sent
                        yield index, _failed(jobs[index], error.exit_code, str(error))
                        continue
                    running[future] = index
                    ended.add(future)
                if running:
                    future, outcome = next(ended)
                    index = running.pop(future)
                    yield index, _record(jobs[index], future.status, outcome)
        finally:
            if running:
                self.client.cancel(list(running), force=True)

    def _submit(self, job, key: str, robot):
        """The task of one job: its paths (``shared_fs``), or it with its input's bytes and the robot's future.

        Raises:
            InputError: The input cannot be read or is too large to send (:func:`gaitfix.cli.shipping.ship`).
        """
        from gaitfix.cli.shipping import run_shipped, ship

        if self.shared_fs:
            return self.client.submit(run_on_worker, job, key=key, pure=False)
        return self.client.submit(run_shipped, ship(job), robot, key=key, pure=False)


def _record(job, status: str, outcome) -> FileResult:
    """The record of a task that ended with ``status`` and ``outcome`` (its value, or for ``"error"`` the
    exception's ``(type, value, traceback)``): its outputs written if shipped, or the record of its failure."""
    from distributed import KilledWorker

    from gaitfix.cli.shipping import Shipment, receive

    if status == "error":
        error = outcome[1]
        if isinstance(error, KilledWorker):
            return FileResult(job.source, job.target, KILLED, f"{job.source}: its Dask worker died on every attempt "
                              "(the scheduler's allowed-failures; as the out-of-memory killer does: fewer worker "
                              "threads or more memory per worker)", None, None, 0.0, killed=True)
        return _failed(job, INTERNAL_ERROR, f"{job.source}: internal error (a bug, or the cluster's): the Dask "
                       f"task failed: {type(error).__name__}: {error}")
    if isinstance(outcome, BaseException):  # cancelled from elsewhere (the scheduler restarted)
        return _failed(job, INTERNAL_ERROR, f"{job.source}: the Dask task was cancelled: {type(outcome).__name__}")
    return receive(outcome) if isinstance(outcome, Shipment) else outcome


def _failed(job, code: int, message: str) -> FileResult:
    """The record of a job that did not run."""
    return FileResult(job.source, job.target, code, message if message.startswith(job.source) else
                      f"{job.source}: {message}", None, None, 0.0)
