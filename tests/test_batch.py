"""Batch compensation (gaitfix/batch.py, compensate --out-dir --jobs): same bytes as single runs, failures apart."""

from __future__ import annotations

import importlib
import json
import shutil

import pytest
from click.testing import CliRunner
from robots import BIPED130, PATTERNS, sha256

from gaitfix.batch import FileResult, Job, output_names, run_job
from gaitfix.cli import cli
from gaitfix.reporting.table import format_batch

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


def test_run_job_records_the_failure_instead_of_raising(bad_input, tmp_path):
    job = Job(str(bad_input), str(tmp_path / "bad.csv"), str(BIPED130), {"knee": False, "fb": False})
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
