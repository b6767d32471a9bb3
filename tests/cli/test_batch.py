"""Batch compensation (gaitfix/cli/batch.py, compensate --out-dir --jobs): same bytes as single runs, failures apart."""

from __future__ import annotations

import importlib
import json
import os
import shutil
import signal
import time
from pathlib import Path

import pytest
from click.testing import CliRunner
from processes import alive, bytes_read, start_gaitfix, wait_until, workers
from robots import BIPED130, PATTERNS, sha256

from gaitfix.cli import cli
from gaitfix.cli.batch import FileResult, Job, output_names, run_job
from gaitfix.compensation.options import Options
from gaitfix.reporting.table import format_batch

pytestmark = pytest.mark.slow  # worker processes

ROBOT = ["--robot", str(BIPED130)]
COMMAND = importlib.import_module("gaitfix.cli.compensate")  # the module, not the command it defines
FAST = ["--knee", "off", "--fb", "off"]  # a few seconds per 2-step walk
RUN_6KMH = PATTERNS / "biped130_run_6kmh.csv"  # diverges without the knee stage (exit 3)


def invoke(*args):
    return CliRunner().invoke(cli, [str(a) for a in args], catch_exceptions=False)


@pytest.fixture(scope="module")
def walks(biped130, tmp_path_factory):
    """Three short walks (2 steps), CSV and MCAP, in one folder."""
    from gaitfix.generate.walk import generate_walk
    from gaitfix.io import write_pattern

    folder = tmp_path_factory.mktemp("walks")
    paths = []
    for name, speed in (("a.csv", 3.0), ("b.mcap", 2.0), ("c.csv", 4.0)):
        write_pattern(generate_walk(biped130, speed_kmh=speed, steps=2), folder / name)
        paths.append(folder / name)
    return paths


@pytest.fixture
def bad_input(tmp_path):
    """A pattern file missing most columns (exit 2)."""
    path = tmp_path / "bad.csv"
    path.write_text("t,zmp_x\n0.0,0.0\n0.005,0.0\n")
    return path


def test_batch_writes_the_bytes_of_single_runs(walks, tmp_path):
    for walk in walks:
        single = tmp_path / "single" / walk.name
        result = invoke("compensate", walk, *ROBOT, *FAST, "-o", single, "--report",
                        tmp_path / "single" / f"{walk.stem}.report.json")
        assert result.exit_code == 0, result.output
    result = invoke("compensate", *walks, *ROBOT, *FAST, "--out-dir", tmp_path / "batch", "--jobs", 2)
    assert result.exit_code == 0, result.output
    written = sorted(p.name for p in (tmp_path / "batch").iterdir())
    assert written == ["a.csv", "a.report.json", "b.mcap", "b.report.json", "c.csv", "c.report.json"]
    for name in written:
        assert sha256(tmp_path / "batch" / name) == sha256(tmp_path / "single" / name), name
    lines = result.stdout.splitlines()
    assert lines[0].split()[:2] == ["file", "status"] and len(lines) == 4
    for walk, line in zip(walks, lines[1:]):
        report = json.loads((tmp_path / "batch" / f"{walk.stem}.report.json").read_text())
        before, after = (report["stages"]["input"]["zmp_error"], report["output"]["zmp_error"])
        assert line.split()[:8] == [str(walk), "done", f"{before['max_mm']:.2f}", "/", f"{before['rms_mm']:.2f}",
                                    f"{after['max_mm']:.2f}", "/", f"{after['rms_mm']:.2f}"]


def test_failures_do_not_stop_the_others_and_the_worst_code_wins(walks, bad_input, tmp_path):
    run = shutil.copy(RUN_6KMH, tmp_path / "run.csv")
    out = tmp_path / "out"
    result = invoke("compensate", bad_input, walks[2], run, *ROBOT, *FAST, "--out-dir", out, "--jobs", 2)
    assert result.exit_code == 3  # bad input 2, diverged 3: the worst
    errors = result.stderr.splitlines()
    assert len(errors) == 2
    assert errors[0].startswith(f"gaitfix: {bad_input}") and "missing column" in errors[0]
    assert errors[1].startswith(f"gaitfix: {run}") and "stage ff" in errors[1]
    assert (out / "c.csv").exists() and (out / "c.report.json").exists()
    assert not (out / "bad.csv").exists() and not (out / "run.csv").exists()
    assert json.loads((out / "run.report.json").read_text())["diverged"]["stage"] == "ff"  # up to that time
    rows = [line.split() for line in result.stdout.splitlines()[1:]]
    assert [row[1] for row in rows] == ["bad", "done", "diverged"]  # in input order
    assert rows[0][3:5] == ["–", "–"] and rows[2][-2] == "–"  # the run's input was measured, no output
    assert float(rows[2][2]) > 100.0


def test_an_internal_error_is_exit_4_and_named(walks, bad_input, tmp_path, monkeypatch):
    def broken(*args, **kwargs):
        raise ZeroDivisionError("a bug")

    for run in ("gaitfix.compensation.pipeline.compensate", "gaitfix.compensation.windows.compensate_windows"):
        monkeypatch.setattr(run, broken)  # in-process: --jobs 1
    result = invoke("compensate", walks[0], bad_input, *ROBOT, "--out-dir", tmp_path / "out")
    assert result.exit_code == 4
    first = result.stderr.splitlines()[0]
    assert first.startswith(f"gaitfix: {walks[0]}: internal error") and "ZeroDivisionError: a bug" in first
    assert len(result.stderr.splitlines()) == 2  # one line per failure, no traceback


def test_same_file_name_twice_is_an_input_error(walks, tmp_path):
    other = tmp_path / "elsewhere" / walks[0].name
    other.parent.mkdir()
    shutil.copy(walks[0], other)
    result = invoke("compensate", walks[0], other, *ROBOT, "--out-dir", tmp_path / "out")
    assert result.exit_code == 2
    assert f"{walks[0]} and {other} both have the file name a.csv" in result.stderr
    assert not (tmp_path / "out").exists()


def test_an_output_replacing_its_input_is_an_input_error(walks):
    result = invoke("compensate", walks[0], *ROBOT, "--out-dir", walks[0].parent)
    assert result.exit_code == 2 and "would replace the input" in result.stderr


def test_report_names_use_the_stem_unless_two_inputs_share_it():
    assert output_names(["x/a.csv", "y/b.mcap"]) == ["a", "b"]
    assert output_names(["x/walk.csv", "x/walk.mcap", "c.csv"]) == ["walk.csv", "walk.mcap", "c"]


@pytest.mark.parametrize("terminal, quiet, shown", [(False, False, False), (True, False, True), (True, True, False)])
def test_progress_bar_only_on_a_terminal_and_not_quiet(bad_input, tmp_path, monkeypatch, terminal, quiet, shown):
    monkeypatch.setattr(COMMAND, "_stderr_is_terminal", lambda: terminal)
    result = invoke("compensate", bad_input, *ROBOT, "--out-dir", tmp_path / "out", *(["--quiet"] if quiet else []))
    assert result.exit_code == 2
    assert ("compensating" in result.stderr) == shown
    assert sum(line.startswith("gaitfix: ") for line in result.stderr.splitlines()) == 1


def test_progress_counts_done_and_failed_files_and_samples(walks, bad_input, tmp_path, monkeypatch):
    import click._termui_impl

    monkeypatch.setattr(COMMAND, "_stderr_is_terminal", lambda: True)
    monkeypatch.setattr(click._termui_impl, "isatty", lambda stream: True)  # the bar drawn, as on a terminal
    result = invoke("compensate", walks[0], bad_input, *ROBOT, *FAST, "--out-dir", tmp_path / "out")
    assert result.exit_code == 2
    last = result.stderr.split("\r")[-1].splitlines()[0]  # the bar's last state
    assert "2/2" in last and "1 done, 1 failed" in last and "samples/s" in last, last


def test_progress_rate_is_input_samples_over_the_wall_time(monkeypatch):
    from gaitfix.cli import progress

    clock = iter([10.0, 12.0])
    monkeypatch.setattr(progress.time, "perf_counter", lambda: next(clock))
    bar = progress.BatchProgress(3, hidden=True)
    with bar:
        bar.update(FileResult("a.csv", "o/a.csv", 0, "", None, None, 1.0, samples=1000))
        bar.update(FileResult("b.csv", "o/b.csv", 2, "b.csv: bad", None, None, 0.0))
        assert bar._counts(None) == "1 done, 1 failed, 500 samples/s"


def test_report_dir_takes_the_reports(walks, tmp_path):
    result = invoke("compensate", *walks[:2], *ROBOT, *FAST, "--out-dir", tmp_path / "out", "--report-dir",
                    tmp_path / "reports")
    assert result.exit_code == 0, result.output
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["a.csv", "b.mcap"]
    assert sorted(p.name for p in (tmp_path / "reports").iterdir()) == ["a.report.json", "b.report.json"]
    result = invoke("compensate", walks[0], *ROBOT, "-o", tmp_path / "x.csv", "--report-dir", tmp_path / "r")
    assert result.exit_code == 2 and "--report-dir is for --out-dir batches" in result.stderr


def test_run_job_records_the_failure_instead_of_raising(bad_input, tmp_path):
    job = Job(str(bad_input), str(tmp_path / "bad.csv"), str(BIPED130), Options(knee=False, fb=False))
    result = run_job(job)
    assert (result.exit_code, result.status, result.before, result.after) == (2, "bad input", None, None)
    assert result.message.startswith(str(bad_input)) and "missing column" in result.message


def test_summary_table_aligns_and_marks_what_is_missing():
    results = [FileResult("a.csv", "o/a.csv", 0, "", (21.304, 3.41), (0.18, 0.02), 2.46),
               FileResult("long/name.mcap", "o/name.mcap", 3, "boom", (734.9, 44.1), None, 12.0)]
    lines = format_batch(results).splitlines()
    assert len({len(line) for line in lines}) == 1  # aligned
    assert lines[1].split() == ["a.csv", "done", "21.30", "/", "3.41", "0.18", "/", "0.02", "2.5"]
    assert lines[2].split() == ["long/name.mcap", "diverged", "734.90", "/", "44.10", "–", "12.0"]


# Real processes (tests/processes.py): the batch's parent and its workers, killed and interrupted.


@pytest.fixture
def smalls(walks, tmp_path):
    """Eight copies of a 2-step walk (a fraction of a second each), in a folder of their own."""
    folder = tmp_path / "in"
    folder.mkdir()
    return [shutil.copy(walks[0], folder / f"s{i}.csv") for i in range(1, 9)]


def _listing(folder):
    """Every file under ``folder`` with its size (temporaries included)."""
    return sorted((p.relative_to(folder).as_posix(), p.stat().st_size) for p in folder.rglob("*") if p.is_file())


def _no_temporaries(folder) -> bool:
    return not [name for name, _ in _listing(folder) if Path(name).name.startswith(".") or name.endswith(".tmp")]


def _start_batch(inputs, out, *options, session=False):
    """``compensate INPUTS --out-dir OUT --jobs 2``, once both workers run a file (the first output written)."""
    process = start_gaitfix("compensate", *inputs, *ROBOT, *options, "--out-dir", out, "--jobs", 2, session=session)
    assert wait_until(lambda: any(out.glob("*.report.json")) or process.poll() is not None, 120), "no output"
    assert process.poll() is None, process.communicate()
    return process


@pytest.mark.parametrize("signum", [signal.SIGKILL, signal.SIGTERM], ids=["SIGKILL", "SIGTERM"])
def test_the_workers_die_with_their_parent_and_write_nothing_more(smalls, tmp_path, signum):
    """`kill PID`, subprocess.run(timeout=...) (SIGKILL), a container stop (SIGTERM)."""
    out = tmp_path / "out"
    process = _start_batch(smalls, out, *FAST)
    pids = workers(process.pid)
    assert len(pids) == 2
    process.send_signal(signum)
    _, stderr = process.communicate(timeout=30)
    assert wait_until(lambda: not any(alive(pid) for pid in pids), timeout=5.0), "orphan workers"
    if signum == signal.SIGTERM:
        assert (process.returncode, stderr) == (143, "gaitfix: interrupted (SIGTERM)\n")
    written = _listing(out)
    time.sleep(1.0)
    assert _listing(out) == written  # nothing written after
    assert _no_temporaries(out)
    assert len(written) < 2 * len(smalls)  # it was stopped, not finished


@pytest.mark.parametrize("terminal", [False, True], ids=["kill -INT", "Ctrl-C"])
def test_ctrl_c_cancels_the_queue_and_exits_130_within_a_second(smalls, tmp_path, terminal):
    """Ctrl-C in a terminal reaches every process of the job (the process group); `kill -INT` the parent only."""
    out = tmp_path / "out"
    process = _start_batch(smalls, out, *FAST, session=terminal)
    pids = workers(process.pid)
    started = time.monotonic()
    if terminal:
        os.killpg(process.pid, signal.SIGINT)
    else:
        process.send_signal(signal.SIGINT)
    _, stderr = process.communicate(timeout=30)
    seconds = time.monotonic() - started
    assert (process.returncode, stderr) == (130, "gaitfix: interrupted (SIGINT)\n")
    assert seconds < 1.0, f"{seconds:.2f} s"
    assert not any(alive(pid) for pid in pids)  # stopped before the parent exits
    written = _listing(out)
    time.sleep(1.0)
    assert _listing(out) == written and _no_temporaries(out)
    assert len(written) < 2 * len(smalls)


@pytest.mark.parametrize("kills", [1, 2])
def test_a_killed_worker_costs_only_its_own_file(long_walk, smalls, tmp_path, kills):
    """The out-of-memory killer's SIGKILL to the worker of the long file while the other worker runs the small ones:
    the file is run again, alone, in a fresh worker; killed again, it is reported, the others are done."""
    smalls = smalls[:4]  # together less than half the long file (how its worker is told apart)
    victim = Path(shutil.copy(long_walk, smalls[0].parent / "long.csv"))
    assert sum(small.stat().st_size for small in smalls) < victim.stat().st_size / 2
    out = tmp_path / "out"
    process = _start_batch([victim, *smalls], out)  # the long file goes to the first worker
    first = workers(process.pid)
    imports = min(bytes_read(pid) for pid in first)  # what a worker reads to start, and a small file or two

    killed: set[int] = set()

    def victims() -> set[int]:  # the workers that have read the long file (the others read small ones only)
        return {pid for pid in workers(process.pid) - killed if bytes_read(pid) > imports + 0.9 * victim.stat().st_size}

    for kill in range(kills):  # the second, once the small files are done: the run again
        assert wait_until(lambda: victims() or process.poll() is not None, 300)
        (pid,) = victims()
        os.kill(pid, signal.SIGKILL)
        killed.add(pid)
    stdout, stderr = process.communicate(timeout=300)
    rows = {line.split()[0]: line.split()[1] for line in stdout.splitlines()[1:]}
    assert [rows[str(small)] for small in smalls] == ["done"] * len(smalls)  # the healthy worker's too
    assert all((out / small.name).exists() and (out / f"{small.stem}.report.json").exists() for small in smalls)
    if kills == 1:
        assert (process.returncode, stderr, rows[str(victim)]) == (0, "", "done")
        assert (out / "long.csv").exists()
    else:
        assert (process.returncode, rows[str(victim)]) == (2, "killed")
        assert stderr == (f"gaitfix: {victim}: worker killed by SIGKILL, also when run again alone (as the "
                          "out-of-memory killer does: try fewer --jobs)\n")
        assert not (out / "long.csv").exists()
    assert _no_temporaries(out)  # a SIGKILLed worker's temporaries are unnamed (gaitfix/io/temporaries.py)


def test_a_lost_file_is_killed_for_a_signal_from_outside_an_internal_error_for_a_crash():
    from gaitfix.cli.batch import lost_result
    from gaitfix.cli.pool import WorkerLost

    job = Job("a.csv", "o/a.csv", str(BIPED130), Options())
    killed, crashed, exited = (lost_result(job, WorkerLost(code)) for code in (-signal.SIGKILL, -signal.SIGSEGV, 1))
    assert (killed.exit_code, killed.status) == (2, "killed") and "worker killed by SIGKILL" in killed.message
    assert (crashed.exit_code, crashed.status) == (4, "internal error") and "killed by SIGSEGV" in crashed.message
    assert (exited.exit_code, exited.status) == (4, "internal error") and "exited with code 1" in exited.message
