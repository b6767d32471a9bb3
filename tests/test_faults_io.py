"""I/O faults on the command line: a full, read-only or failing disk, a missing folder, a file as folder,
over-long names: exit 2, one line ``PATH: cannot write: <reason>``, and all of a command's outputs or none.

Each command runs in a subprocess whose ``os`` calls fail for one folder (``bad/``): ``full`` opens every file
written there on /dev/full (the kernel's ENOSPC on every write), ``readonly`` fails every open for writing,
mkdir, link and rename there with EROFS, ``replace`` fails the final rename there with EIO. The faulty output is
the LAST one the command writes, so the outputs written before it prove all or nothing: their old files are
intact, their new ones absent. (We run as root, for whom chmod does not make a folder read-only.)
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from robots import BIPED130

pytestmark = pytest.mark.slow  # each command in a subprocess

HARNESS = r"""
import errno, os, sys
fault, folder = os.environ["FAULT"], os.path.abspath(os.environ["FAULT_DIR"])
real_open, real_mkdir, real_replace, real_link = os.open, os.mkdir, os.replace, os.link

def inside(path, dir_fd=None):
    if dir_fd is not None and not os.path.isabs(path):
        path = os.path.join(os.readlink(f"/proc/self/fd/{dir_fd}"), path)
    path = os.path.abspath(os.fspath(path))
    return path == folder or path.startswith(folder + os.sep)

def fail(code):
    raise OSError(code, os.strerror(code))

def open_(path, flags, mode=0o777, *, dir_fd=None):
    if flags & (os.O_WRONLY | os.O_RDWR) and inside(path, dir_fd):
        if fault == "full":
            return real_open("/dev/full", os.O_WRONLY)
        if fault == "readonly":
            fail(errno.EROFS)
    return real_open(path, flags, mode, dir_fd=dir_fd)

def mkdir(path, mode=0o777, *, dir_fd=None):
    if fault == "readonly" and inside(path, dir_fd):
        fail(errno.EROFS)
    return real_mkdir(path, mode, dir_fd=dir_fd)

def replace(source, target, **kwargs):
    if fault in ("readonly", "replace") and inside(target, kwargs.get("dst_dir_fd")):
        fail(errno.EROFS if fault == "readonly" else errno.EIO)
    return real_replace(source, target, **kwargs)

def link(source, target, **kwargs):
    if fault == "readonly" and inside(target, kwargs.get("dst_dir_fd")):
        fail(errno.EROFS)
    return real_link(source, target, **kwargs)

os.open, os.mkdir, os.replace, os.link = open_, mkdir, replace, link
sys.argv[0] = "gaitfix"
from gaitfix.cli import main
main()
"""
REASON = {"full": "No space left on device", "readonly": "Read-only file system", "replace": "Input/output error"}
ROBOT = ["--robot", str(BIPED130)]
FAST = ["--knee", "off", "--fb", "off"]


@pytest.fixture(scope="module")
def walk(biped130, tmp_path_factory):
    """A 2-step walk (a few seconds to compensate)."""
    from gaitfix.generate.walk import generate_walk
    from gaitfix.io import write_pattern

    path = tmp_path_factory.mktemp("walk") / "walk.csv"
    write_pattern(generate_walk(biped130, speed_kmh=3.0, steps=2), path)
    return path


@pytest.fixture(scope="module")
def standing(biped130, tmp_path_factory):
    """Standing still for 0.3 s (a quick replay)."""
    from robots import standing_pattern_of

    from gaitfix.io import write_pattern

    path = tmp_path_factory.mktemp("standing") / "standing.csv"
    write_pattern(standing_pattern_of(biped130, 0.3), path)
    return path


def gaitfix(folder: Path, *args, fault: str | None = None):
    """Run gaitfix in ``folder`` with ``fault`` in ``folder/bad`` (created, empty)."""
    (folder / "bad").mkdir(exist_ok=True)
    env = {**os.environ, "FAULT": fault or "none", "FAULT_DIR": str(folder / "bad")}
    return subprocess.run([sys.executable, "-c", HARNESS, *map(str, args)], cwd=folder, env=env,
                          capture_output=True, text=True, timeout=600)


def files(folder: Path) -> dict[str, bytes]:
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def assert_one_line(result, line: str):
    assert result.returncode == 2, (result.returncode, result.stderr)
    assert result.stderr == f"gaitfix: {line}\n", result.stderr


def old_outputs(folder: Path, *names: str) -> dict[str, bytes]:
    """Old files at ``names`` under ``folder``; returns every file there (what must stay)."""
    for name in names:
        (folder / name).parent.mkdir(parents=True, exist_ok=True)
        (folder / name).write_bytes(b"old " + name.encode())
    return files(folder)


def no_temporaries(folder: Path):
    hidden = [p for p in folder.rglob(".*")]
    assert hidden == [], hidden


# -- report: JSON, plots, then HTML ----------------------------------------------------------------
@pytest.mark.parametrize("fault", ["full", "readonly", "replace"])
def test_report_with_a_failing_last_output_writes_none(tmp_path, walk, fault):
    before = old_outputs(tmp_path, "out/r.json", "out/p/zmp_error.png")
    result = gaitfix(tmp_path, "report", walk, *ROBOT, "--json", "out/r.json", "--plots", "out/p",
                     "--html", "bad/r.html", fault=fault)
    assert_one_line(result, f"bad/r.html: cannot write: {REASON[fault]}")
    assert files(tmp_path) == before
    no_temporaries(tmp_path)


def test_report_without_a_fault_writes_all(tmp_path, walk):
    old_outputs(tmp_path, "out/r.json")
    result = gaitfix(tmp_path, "report", walk, *ROBOT, "--json", "out/r.json", "--plots", "new/p", "--html", "bad/r.html")
    assert result.returncode == 0, result.stderr
    assert sorted(files(tmp_path)) == ["bad/r.html", "new/p/joint_effort.png", "new/p/moment_force.png",
                                       "new/p/zmp_error.png", "new/p/zmp_top.png", "out/r.json"]
    assert files(tmp_path)["out/r.json"].startswith(b"{")


@pytest.mark.parametrize("fault", ["full", "readonly"])
def test_report_plots_on_a_failing_disk(tmp_path, walk, fault):
    before = old_outputs(tmp_path, "out/r.json")
    result = gaitfix(tmp_path, "report", walk, *ROBOT, "--json", "out/r.json", "--plots", "bad/p", fault=fault)
    assert_one_line(result, f"bad/p/zmp_error.png: cannot write: {REASON[fault]}")
    assert files(tmp_path) == before
    no_temporaries(tmp_path)


def test_missing_folders_are_created_and_removed_again_when_the_command_fails(tmp_path, walk):
    result = gaitfix(tmp_path, "report", walk, *ROBOT, "--json", "new/deep/r.json", "--html", "bad/r.html",
                     fault="full")
    assert_one_line(result, "bad/r.html: cannot write: No space left on device")
    assert not (tmp_path / "new").exists()


# -- compensate: the pattern, then the report / plots / HTML ------------------------------------------
@pytest.mark.parametrize("fault", ["full", "replace"])
def test_compensate_with_a_failing_report_writes_no_pattern(tmp_path, walk, fault):
    before = old_outputs(tmp_path, "out/o.csv")
    result = gaitfix(tmp_path, "compensate", walk, *ROBOT, *FAST, "-o", "out/o.csv", "--report", "bad/r.json",
                     fault=fault)
    assert_one_line(result, f"bad/r.json: cannot write: {REASON[fault]}")
    assert files(tmp_path) == before
    no_temporaries(tmp_path)


def test_compensate_with_failing_plots_writes_no_pattern_nor_report(tmp_path, walk):
    before = old_outputs(tmp_path, "out/o.csv", "out/r.json")
    result = gaitfix(tmp_path, "compensate", walk, *ROBOT, *FAST, "-o", "out/o.csv", "--report", "out/r.json",
                     "--plots", "bad", fault="full")
    assert_one_line(result, "bad/zmp_error.png: cannot write: No space left on device")
    assert files(tmp_path) == before
    no_temporaries(tmp_path)


@pytest.mark.parametrize("suffix", [".csv", ".mcap"])
@pytest.mark.parametrize("fault", ["full", "readonly"])
def test_compensate_written_window_by_window_on_a_failing_disk(tmp_path, walk, fault, suffix):
    before = old_outputs(tmp_path, f"bad/o{suffix}")
    result = gaitfix(tmp_path, "compensate", walk, *ROBOT, *FAST, "-o", f"bad/o{suffix}", fault=fault)
    assert_one_line(result, f"bad/o{suffix}: cannot write: {REASON[fault]}")
    assert files(tmp_path) == before
    no_temporaries(tmp_path)


def test_batch_is_all_or_nothing_per_input(tmp_path, walk):
    """b's plot folder is on the failing disk: a's pattern, report and plots are written, none of b's."""
    (tmp_path / "in").mkdir()
    for name in ("a.csv", "b.csv"):
        (tmp_path / "in" / name).write_bytes(walk.read_bytes())
    (tmp_path / "bad" / "b").mkdir(parents=True)
    result = subprocess.run([sys.executable, "-c", HARNESS, "compensate", "in/a.csv", "in/b.csv", *ROBOT, *FAST,
                             "--out-dir", "out", "--plots", "bad"], cwd=tmp_path,
                            env={**os.environ, "FAULT": "full", "FAULT_DIR": str(tmp_path / "bad" / "b")},
                            capture_output=True, text=True, timeout=600)
    assert result.returncode == 2, result.stderr
    assert result.stderr == "gaitfix: in/b.csv: bad/b/zmp_error.png: cannot write: No space left on device\n"
    written = sorted(files(tmp_path))
    assert [name for name in written if not name.startswith("in/")] == [
        "bad/a/models.png", "bad/a/moment_force.png", "bad/a/zmp_error.png", "bad/a/zmp_top.png", "out/a.csv",
        "out/a.report.json"]
    no_temporaries(tmp_path)


# -- the other commands --------------------------------------------------------------------------------
@pytest.mark.parametrize("fault", ["full", "readonly", "replace"])
@pytest.mark.parametrize("target", ["bad/o.mcap", "bad/o.csv"])
def test_convert_on_a_failing_disk(tmp_path, walk, fault, target):
    result = gaitfix(tmp_path, "convert", walk, target, fault=fault)
    assert_one_line(result, f"{target}: cannot write: {REASON[fault]}")
    assert files(tmp_path) == {}


@pytest.mark.parametrize("kind", [["walk", "--speed", "2"], ["run", "--speed", "6"]])
def test_generate_on_a_full_disk(tmp_path, kind):
    result = gaitfix(tmp_path, "generate", kind[0], *ROBOT, *kind[1:], "--steps", "2", "-o", "bad/g.csv", fault="full")
    assert_one_line(result, "bad/g.csv: cannot write: No space left on device")
    assert files(tmp_path) == {}


def test_init_robot_on_a_read_only_disk(tmp_path):
    result = gaitfix(tmp_path, "init-robot", BIPED130.with_suffix(".urdf"), "-o", "bad/r.toml", fault="readonly")
    assert_one_line(result, "bad/r.toml: cannot write: Read-only file system")
    assert files(tmp_path) == {}


@pytest.mark.parametrize("video", [False, True])
def test_replay_with_failing_plots_writes_no_json_nor_video(tmp_path, standing, video):
    before = old_outputs(tmp_path, "out/r.json")
    args = ["--video", "out/v.mp4"] if video else []
    result = gaitfix(tmp_path, "replay", standing, *ROBOT, *args, "--json", "out/r.json", "--plots", "bad", fault="full")
    if video and "cannot render offscreen" in result.stderr:
        pytest.skip(f"no offscreen OpenGL here: {result.stderr.strip()}")
    assert_one_line(result, "bad/replay_zmp.png: cannot write: No space left on device")
    assert files(tmp_path) == before
    no_temporaries(tmp_path)


def test_replay_video_on_a_read_only_disk(tmp_path, standing):
    result = gaitfix(tmp_path, "replay", standing, *ROBOT, "--video", "bad/v.mp4", fault="readonly")
    if "cannot render offscreen" in result.stderr:
        pytest.skip(f"no offscreen OpenGL here: {result.stderr.strip()}")
    assert_one_line(result, "bad/v.mp4: cannot write: Read-only file system")
    assert files(tmp_path) == {}


# -- faults found before any work ----------------------------------------------------------------------
@pytest.mark.parametrize("args, line", [
    (["--json", "in.csv/r.json"], "in.csv/r.json: cannot write: in.csv is not a folder"),
    (["--plots", "in.csv/p"], "in.csv/p/zmp_error.png: cannot write: in.csv is not a folder"),
    (["--html", "x" * 252 + ".html"], "x" * 252 + ".html: cannot write: File name too long"),
    (["--plots", "/".join(["d" * 200] * 21)], "/".join(["d" * 200] * 21) + "/zmp_error.png: cannot write: "
                                                                         "File name too long"),
])
def test_impossible_output_paths_are_refused_before_any_work(tmp_path, args, line):
    """The input is not a pattern: only a check before reading it names the output."""
    (tmp_path / "in.csv").write_text("not a pattern\n")
    before = files(tmp_path)
    result = gaitfix(tmp_path, "report", "in.csv", *ROBOT, *args)
    assert_one_line(result, line)
    assert result.stdout == "" and files(tmp_path) == before


def test_a_255_byte_output_name_works(tmp_path, walk):
    name = "n" * 250 + ".mcap"
    result = gaitfix(tmp_path, "convert", walk, name)
    assert result.returncode == 0, result.stderr
    assert list(files(tmp_path)) == [name]


def test_a_folder_in_place_of_a_batch_report_is_refused_before_any_work(tmp_path):
    (tmp_path / "in.csv").write_text("not a pattern\n")
    (tmp_path / "out" / "in.report.json").mkdir(parents=True)
    result = gaitfix(tmp_path, "compensate", "in.csv", *ROBOT, "--out-dir", "out")
    assert_one_line(result, "out/in.report.json: cannot write: Is a directory")
