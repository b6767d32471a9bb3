"""A batch job without a shared filesystem: its input's bytes travel to a worker, its outputs' bytes come back.

On a cluster whose workers do not see the client's files, the client turns
each :class:`~gaitfix.cli.batch.Job` into a :class:`ShippedJob` (the job and
its input file's bytes: :func:`ship`) and sends the robot once per worker as
:class:`RobotFiles` (the config, its URDF and meshes, laid out under their
common folder as on the client). A worker (:func:`run_shipped`) writes the
input and the robot into a scratch folder of its own, runs the job there with
:func:`gaitfix.cli.batch.run_job` (the code of every other batch and of a
single-file run) and returns a :class:`Shipment`: the job's
:class:`~gaitfix.cli.batch.FileResult` and the bytes of every file it wrote,
named by the client's paths. The client publishes them (:func:`receive`) in
one :func:`gaitfix.io.atomic.publication`: all of a job's files or none,
each complete. The scratch files keep the client's file names, so reports,
HTML pages and messages read as those of a local run (messages name the
client's paths).

Both sides hold a job's input and outputs in memory while it travels: an input above
:data:`MAX_SHIPPED_BYTES` is refused (exit 2) with a pointer to ``--shared-fs``,
where workers read and write the paths themselves.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from dataclasses import dataclass, replace
from pathlib import Path

from gaitfix.errors import InputError

MAX_SHIPPED_BYTES = 256 * 2**20
"""[bytes] The largest input file sent over the network (256 MiB: a CSV pattern of ~1.2 million samples,
1.7 hours at 200 Hz; its compensated CSV comes back at about 2.3 times that); bigger ones need ``--shared-fs``."""


@dataclass(frozen=True)
class RobotFiles:
    """A robot config with every file it reads, to rebuild it on a worker.

    Attributes:
        digest: SHA-256 of the files (names and bytes), hex: a worker loads each robot once.
        config: The config's path relative to the files' common folder.
        files: ``(path relative to the common folder, bytes)`` of the config, its URDF and meshes.
    """

    digest: str
    config: str
    files: tuple[tuple[str, bytes], ...]


@dataclass(frozen=True)
class ShippedJob:
    """A job and the bytes of its input file.

    Attributes:
        job: The job, its paths the client's.
        data: The input file's bytes.
    """

    job: object
    data: bytes


@dataclass(frozen=True)
class Shipment:
    """What a worker sends back for a :class:`ShippedJob`.

    Attributes:
        result: The job's record, its paths and messages the client's.
        files: ``(client path, bytes)`` of every file the job wrote (pattern, report, plots, HTML).
    """

    result: object
    files: tuple[tuple[str, bytes], ...]


def robot_files(config_path: str | os.PathLike) -> RobotFiles:
    """The config at ``config_path``, its URDF and meshes, relative to their common folder.

    Raises:
        ConfigError: The config cannot be read.
        InputError: One of the files cannot be read.
    """
    from gaitfix.cli.paths import robot_inputs

    paths = list(dict.fromkeys(os.path.abspath(use.path) for use in robot_inputs(config_path)))
    root = os.path.commonpath([os.path.dirname(path) for path in paths])
    files = tuple((os.path.relpath(path, root), _read(path)) for path in paths)
    digest = hashlib.sha256()
    for name, data in files:
        digest.update(f"{name}\0{len(data)}\0".encode())
        digest.update(data)
    return RobotFiles(digest.hexdigest(), files[0][0], files)


def ship(job) -> ShippedJob:
    """The job with its input's bytes.

    Raises:
        InputError: The input cannot be read, or is larger than :data:`MAX_SHIPPED_BYTES`.
    """
    size = _size(job.source)
    if size > MAX_SHIPPED_BYTES:
        raise InputError(f"{job.source}: {size / 2**20:.0f} MiB is more than the {MAX_SHIPPED_BYTES // 2**20} MiB "
                         "a batch sends over the network; give --shared-fs (workers read and write the paths on a "
                         "filesystem they share with this machine)")
    return ShippedJob(job, _read(job.source))


def _size(path: str) -> int:
    try:
        return os.stat(path).st_size
    except OSError as error:
        raise InputError(f"{path}: cannot read: {error.strerror or error}") from None


def _read(path: str) -> bytes:
    try:
        return Path(path).read_bytes()
    except OSError as error:
        raise InputError(f"{path}: cannot read: {error.strerror or error}") from None


_robots: dict[str, tuple[tempfile.TemporaryDirectory, object]] = {}
"""Per :attr:`RobotFiles.digest`, the folder its files were written to and the loaded robot (one per worker)."""


def worker_robot(files: RobotFiles):
    """The robot of ``files``, written to a folder and loaded the first time this process sees them."""
    if files.digest not in _robots:
        from gaitfix.model import load_robot

        folder = tempfile.TemporaryDirectory(prefix="gaitfix-robot-", dir=_scratch_root())
        for name, data in files.files:
            path = Path(folder.name) / name
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(data)
        _robots[files.digest] = (folder, load_robot(Path(folder.name) / files.config))
    return _robots[files.digest][1]


def _scratch_root() -> str | None:
    """The Dask worker's own folder (its nanny removes it when the worker dies), else the system's temp folder."""
    try:
        from distributed import get_worker

        return get_worker().local_directory
    except (ImportError, ValueError):
        return None


def run_shipped(shipped: ShippedJob, files: RobotFiles) -> Shipment:
    """Run a shipped job in a scratch folder (the worker's task): its record and the bytes of what it wrote."""
    from gaitfix.allocator import reuse_freed_arrays
    from gaitfix.cli.batch import run_job

    reuse_freed_arrays()
    job = shipped.job
    robot = worker_robot(files)
    with tempfile.TemporaryDirectory(prefix="gaitfix-job-", dir=_scratch_root()) as scratch:
        root = Path(scratch)
        local = {job.source: root / "in" / Path(job.source).name, job.target: root / "out" / Path(job.target).name}
        if job.report:
            local[job.report] = root / "report" / Path(job.report).name
        if job.plots:
            local[job.plots] = root / "plots"
        if job.html:
            local[str(Path(job.html).parent)] = root / "html"
        local[job.source].parent.mkdir()
        local[job.source].write_bytes(shipped.data)
        html = None if job.html is None else str(root / "html" / Path(job.html).name)
        here = replace(job, source=str(local[job.source]), target=str(local[job.target]),
                       report=job.report and str(local[job.report]), plots=job.plots and str(local[job.plots]),
                       html=html)
        result = run_job(here, robot)
        back = {str(path): client for client, path in local.items()}
        written = tuple((str(Path(back[str(folder)]) / path.relative_to(folder)), path.read_bytes())
                        for client, folder in ((c, local[c]) for c in local if c != job.source)
                        for path in sorted(_files(folder)))
        message = result.message
        for path in sorted(back, key=len, reverse=True):  # the longest first: a folder's files before it
            message = message.replace(path, back[path])
    return Shipment(replace(result, source=job.source, target=job.target, message=message), written)


def _files(folder: Path) -> list[Path]:
    """The files under ``folder`` (itself, if it is one)."""
    if folder.is_file():
        return [folder]
    return [path for path in folder.rglob("*") if path.is_file()] if folder.is_dir() else []


def receive(shipment: Shipment):
    """Publish a shipment's files together (all or none, each complete); its record, or on a failure to write
    the record of that failure (exit 2, ``PATH: cannot write: <reason>``, as a local run's)."""
    from gaitfix.errors import GaitfixError
    from gaitfix.io.atomic import atomic_write, publication

    result = shipment.result
    try:
        with publication():
            for path, data in shipment.files:
                with atomic_write(path, "wb") as stream:
                    stream.write(data)
    except GaitfixError as error:
        if result.exit_code:  # its own failure first, as a local run reports it
            return result
        return replace(result, exit_code=error.exit_code, message=f"{result.source}: {error}", after=None)
    return result
