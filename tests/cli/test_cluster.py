"""Batches on a Dask cluster (gaitfix/cli/cluster.py, shipping.py, executors.py): the bytes of every other executor,
a killed worker's file run again elsewhere and written once, Ctrl-C cancelling the cluster's tasks. Every cluster
is on 127.0.0.1, of processes, and every wait is bounded."""

from __future__ import annotations

import importlib
import os
import shutil
import signal
import time
from pathlib import Path

import pytest
from click.testing import CliRunner
from processes import alive, start_gaitfix, wait_until
from robots import BIPED130, PATTERNS, sha256

from gaitfix.cli import cli

pytestmark = pytest.mark.slow  # clusters of worker processes
distributed = pytest.importorskip("distributed")

ROBOT = ["--robot", str(BIPED130)]
FAST = ["--knee", "off", "--fb", "off"]
RUN_6KMH = PATTERNS / "biped130_run_6kmh.csv"  # diverges without the knee stage (exit 3)
CLUSTER_MODULE = importlib.import_module("gaitfix.cli.cluster")
SHIPPING = importlib.import_module("gaitfix.cli.shipping")


def invoke(*args, env=None):
    return CliRunner().invoke(cli, [str(a) for a in args], catch_exceptions=False, env=env)


@pytest.fixture(scope="module")
def dask_cluster():
    """A scheduler and two worker processes of one thread on 127.0.0.1, and a client of it (for the tests' looks)."""
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                       dashboard_address=None, silence_logs=40,
                                       scheduler_kwargs={"dashboard_address": "127.0.0.1:0"})
    client = distributed.Client(cluster, set_as_default=False)
    yield cluster, client
    client.close()
    cluster.close()


@pytest.fixture(scope="module")
def patterns(biped130, tmp_path_factory):
    """Twenty 4-step walks at five speeds (CSV and MCAP), a bad input (exit 2), in one folder."""
    from gaitfix.generate.walk import generate_walk
    from gaitfix.io import write_pattern

    folder = tmp_path_factory.mktemp("patterns")
    walks = {speed: generate_walk(biped130, speed_kmh=speed, steps=4) for speed in (2.0, 2.5, 3.0, 3.5, 4.0)}
    paths = []
    for i in range(20):
        path = folder / f"w{i:02d}.{'mcap' if i % 4 == 3 else 'csv'}"
        write_pattern(walks[(2.0, 2.5, 3.0, 3.5, 4.0)[i % 5]], path)
        paths.append(path)
    return paths


@pytest.fixture(scope="module")
def one_by_one(patterns, tmp_path_factory):
    """Each pattern compensated alone (``-o``, ``--report``): file name to SHA-256."""
    folder = tmp_path_factory.mktemp("single")
    for path in patterns:
        result = invoke("compensate", path, *ROBOT, *FAST, "-o", folder / path.name, "--report",
                        folder / f"{path.stem}.report.json")
        assert result.exit_code == 0, result.output
    return {p.name: sha256(p) for p in folder.iterdir()}


def _bad(folder: Path) -> Path:
    path = folder / "bad.csv"
    path.write_text("t,zmp_x\n0.0,0.0\n0.005,0.0\n")
    return path


def _rows(stdout: str) -> list[list[str]]:
    """The summary table's rows without the time column."""
    return [line.split()[:-1] for line in stdout.splitlines()]


def _hashes(folder: Path) -> dict[str, str]:
    return {p.name: sha256(p) for p in folder.iterdir()}


def test_every_executor_writes_the_same_bytes_and_summary(patterns, one_by_one, dask_cluster, tmp_path):
    """--jobs 1, --jobs 2, --cluster local:2, --scheduler ADDR, DASK_SCHEDULER_ADDRESS, --shared-fs: the outputs,
    reports, failure lines and summary rows (the time apart) of one-by-one runs."""
    cluster, _ = dask_cluster
    inputs = [*patterns[:5], _bad(tmp_path), shutil.copy(RUN_6KMH, tmp_path / "run.csv")]  # exit 2, exit 3
    ways = {"jobs 1": [], "jobs 2": ["--jobs", 2], "local": ["--cluster", "local:2"],
            "scheduler": ["--scheduler", cluster.scheduler_address], "environment": [],
            "shared": ["--scheduler", cluster.scheduler_address, "--shared-fs"]}
    seen = {}
    for way, options in ways.items():
        env = {"DASK_SCHEDULER_ADDRESS": cluster.scheduler_address} if way == "environment" else None
        out = tmp_path / way.replace(" ", "")
        result = invoke("compensate", *inputs, *ROBOT, *FAST, "--out-dir", out, *options, env=env)
        assert result.exit_code == 3, (way, result.output)
        assert {n: h for n, h in _hashes(out).items() if n.startswith("w")} == {n: one_by_one[n] for n in
                                                                               _hashes(out) if n.startswith("w")}
        assert len(_hashes(out)) == 11, way  # five patterns and their reports, the run's report, nothing of bad.csv
        seen.setdefault("run.report.json", set()).add(sha256(out / "run.report.json"))
        seen[way] = (_rows(result.stdout), result.stderr)
    assert len(seen.pop("run.report.json")) == 1  # the diverged run's report up to that time: one content
    assert all(value == seen["jobs 1"] for value in seen.values()), seen
    assert seen["jobs 1"][1].startswith(f"gaitfix: {inputs[-2]}: missing column")
    assert seen["jobs 1"][1].splitlines()[1].startswith(f"gaitfix: {inputs[-1]}: stage ff")
    assert [row[1] for row in seen["jobs 1"][0][-2:]] == ["bad", "diverged"]


def test_the_environment_s_scheduler_gives_way_to_jobs(patterns, tmp_path, monkeypatch):
    monkeypatch.setattr(CLUSTER_MODULE, "CONNECT_TIMEOUT", "1s")
    env = {"DASK_SCHEDULER_ADDRESS": "tcp://127.0.0.1:9"}  # nobody listens there
    result = invoke("compensate", *patterns[:2], *ROBOT, *FAST, "--out-dir", tmp_path / "a", env=env)
    assert result.exit_code == 2 and result.stderr.startswith("gaitfix: --scheduler tcp://127.0.0.1:9: cannot connect")
    assert not (tmp_path / "a").exists()
    result = invoke("compensate", *patterns[:2], *ROBOT, *FAST, "--out-dir", tmp_path / "b", "--jobs", 2, env=env)
    assert result.exit_code == 0, result.output
    result = invoke("compensate", patterns[0], *ROBOT, *FAST, "-o", tmp_path / "c.csv", env=env)
    assert result.exit_code == 0, result.output


def test_without_distributed_the_cluster_options_say_how_to_install_it(patterns, tmp_path, monkeypatch):
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "distributed" else real(name, *a))
    for options in (["--scheduler", "tcp://127.0.0.1:8786"], ["--cluster", "local:2"]):
        result = invoke("compensate", patterns[0], *ROBOT, "--out-dir", tmp_path / "out", *options)
        assert result.exit_code == 2
        assert result.stderr == (f"gaitfix: {options[0]} needs Dask's distributed package, which is not installed: "
                                 "pip install 'gaitfix[cluster]'\n")
        assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("options, message", [
    (["--cluster", "remote:2"], "--cluster 'remote:2': expected local:N"),
    (["--cluster", "local:0"], "--cluster 'local:0': expected local:N"),
    (["--cluster", "local:2", "--jobs", "2"], "--jobs 2 is for this machine's processes"),
    (["--cluster", "local:2", "--scheduler", "tcp://127.0.0.1:1"], "give --scheduler ADDR or --cluster local:N"),
    (["--shared-fs"], "--shared-fs is for --scheduler or --cluster"),
])
def test_conflicting_options_are_input_errors(patterns, tmp_path, options, message):
    result = invoke("compensate", patterns[0], *ROBOT, "--out-dir", tmp_path / "out", *options)
    assert result.exit_code == 2 and result.stderr.startswith(f"gaitfix: {message}"), result.stderr


def test_an_input_too_large_to_ship_asks_for_shared_fs(patterns, dask_cluster, tmp_path, monkeypatch):
    cluster, _ = dask_cluster
    monkeypatch.setattr(SHIPPING, "MAX_SHIPPED_BYTES", patterns[0].stat().st_size - 1)
    result = invoke("compensate", patterns[0], *ROBOT, *FAST, "--out-dir", tmp_path / "out", "--scheduler",
                    cluster.scheduler_address)
    assert result.exit_code == 2
    assert result.stderr.startswith(f"gaitfix: {patterns[0]}: 0 MiB is more than the 0 MiB") and "--shared-fs" in \
        result.stderr


def _start(inputs, out, *options):
    """The batch in a process of its own, once its first output is written."""
    process = start_gaitfix("compensate", *inputs, *ROBOT, *FAST, "--out-dir", out, *options)
    assert wait_until(lambda: any(out.glob("*.report.json")) or process.poll() is not None, 120), "no output"
    assert process.poll() is None, process.communicate()
    return process


def _no_temporaries(folder: Path) -> bool:
    return not [p for p in folder.rglob("*") if p.name.startswith(".") or p.name.endswith(".tmp")]


def test_a_worker_killed_mid_batch_costs_nothing(patterns, one_by_one, dask_cluster, tmp_path):
    """SIGKILL to one of the two workers while it runs a file of the 20: its tasks run again on the other, and every
    output is written once, complete, the bytes of one-by-one runs."""
    cluster, client = dask_cluster
    out = tmp_path / "out"
    process = _start(patterns, out, "--scheduler", cluster.scheduler_address)
    pids = client.run(os.getpid)
    busy = []
    assert wait_until(lambda: busy.extend(a for a, keys in client.processing().items() if keys) or busy, 30)
    assert process.poll() is None, "the batch ended before a worker could be killed"
    os.kill(pids[busy[0]], signal.SIGKILL)
    stdout, stderr = process.communicate(timeout=300)
    assert (process.returncode, stderr) == (0, "")
    assert _hashes(out) == one_by_one  # every output and report, each the bytes of its one-by-one run
    assert [row[1] for row in _rows(stdout)[1:]] == ["done"] * len(patterns)
    assert _no_temporaries(out)
    client.wait_for_workers(2, timeout=60)  # the nanny's new worker, for the next test


@pytest.mark.parametrize("where", ["local", "scheduler"])
def test_ctrl_c_keeps_the_finished_files_and_cancels_the_tasks(patterns, one_by_one, dask_cluster, tmp_path, where):
    cluster, client = dask_cluster
    out = tmp_path / "out"
    options = ["--cluster", "local:2"] if where == "local" else ["--scheduler", cluster.scheduler_address]
    process = _start(patterns, out, *options)
    process.send_signal(signal.SIGINT)
    _, stderr = process.communicate(timeout=60)
    assert (process.returncode, stderr) == (130, "gaitfix: interrupted (SIGINT)\n")
    written = _hashes(out)
    assert 0 < len(written) < len(one_by_one)  # stopped, not finished
    assert written == {name: one_by_one[name] for name in written}  # each complete
    reports = {name.removesuffix(".report.json") for name in written if name.endswith(".report.json")}
    assert {Path(name).stem for name in written if not name.endswith(".report.json")} == reports  # with its report
    assert _no_temporaries(out)
    if where == "scheduler":  # the cluster's tasks cancelled: it runs nothing of the batch
        assert wait_until(lambda: not any(client.processing().values()), 30), client.processing()
    time.sleep(1.0)
    assert _hashes(out) == written  # nothing written after


def test_the_robot_travels_as_its_files_and_loads_once_per_worker(tmp_path):
    files = SHIPPING.robot_files(BIPED130)
    assert files.config == "biped130.toml" and {name for name, _ in files.files} == {"biped130.toml", "biped130.urdf"}
    assert SHIPPING.robot_files(BIPED130).digest == files.digest
    robot = SHIPPING.worker_robot(files)
    assert SHIPPING.worker_robot(files) is robot and robot.name == "biped130"


def test_a_local_cluster_stops_its_workers_when_done(patterns, tmp_path):
    before = {p for p in _children(os.getpid())}
    result = invoke("compensate", *patterns[:2], *ROBOT, *FAST, "--out-dir", tmp_path / "out", "--cluster", "local:2")
    assert result.exit_code == 0, result.output
    assert wait_until(lambda: not (_children(os.getpid()) - before), 10), "workers left running"


def _children(pid: int) -> set[int]:
    from processes import children

    return {child for child in children(pid) if alive(child)}


def test_shipped_outputs_are_written_all_or_none(tmp_path):
    from gaitfix.cli.batch import FileResult

    blocker = tmp_path / "blocker"
    blocker.write_text("a file where a folder should be")
    result = FileResult("a.csv", str(tmp_path / "a.csv"), 0, "", (1.0, 0.5), (0.1, 0.05), 1.0)
    shipment = SHIPPING.Shipment(result, ((str(tmp_path / "a.csv"), b"t\n"), (str(blocker / "a.report.json"), b"{}")))
    record = SHIPPING.receive(shipment)
    assert (record.exit_code, record.after) == (2, None) and record.message.startswith("a.csv: ")
    assert "cannot write" in record.message
    assert not (tmp_path / "a.csv").exists()  # not one of the two


def test_a_gaitfix_error_is_the_task_s_result_not_its_exception(tmp_path):
    """What keeps the scheduler from retrying a bad input: the task returns its record (client paths in it)."""
    from gaitfix.cli.batch import Job
    from gaitfix.compensation.options import Options

    bad = _bad(tmp_path)
    job = Job(str(bad), str(tmp_path / "out" / "bad.csv"), str(BIPED130), Options(), report=str(tmp_path / "r.json"))
    shipment = SHIPPING.run_shipped(SHIPPING.ship(job), SHIPPING.robot_files(BIPED130))
    assert (shipment.result.exit_code, shipment.result.status, shipment.files) == (2, "bad input", ())
    assert shipment.result.message.startswith(f"{bad}: missing column")
    assert (shipment.result.source, shipment.result.target) == (job.source, job.target)


def test_a_task_whose_workers_all_died_is_killed_exit_2():
    from gaitfix.cli.batch import Job
    from gaitfix.compensation.options import Options

    job = Job("a.csv", "o/a.csv", str(BIPED130), Options())
    error = distributed.KilledWorker("gaitfix-x-0-a.csv", "tcp://127.0.0.1:1", [])
    record = CLUSTER_MODULE._record(job, "error", (type(error), error, None))
    assert (record.exit_code, record.status) == (2, "killed") and record.message.startswith("a.csv: its Dask worker")
    other = CLUSTER_MODULE._record(job, "error", (ValueError, ValueError("lost"), None))
    assert (other.exit_code, other.status) == (4, "internal error") and "ValueError: lost" in other.message


def test_each_worker_loads_the_robot_once(patterns, dask_cluster, tmp_path):
    cluster, client = dask_cluster
    result = invoke("compensate", *patterns[:6], *ROBOT, *FAST, "--out-dir", tmp_path / "out", "--scheduler",
                    cluster.scheduler_address)
    assert result.exit_code == 0, result.output

    def robots():
        from gaitfix.cli import shipping

        return list(shipping._robots)

    loaded = client.run(robots)
    assert sorted(len(digests) for digests in loaded.values()) in ([0, 1], [1, 1]), loaded  # at most once each
