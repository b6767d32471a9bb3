"""Inputs that are not regular files (a FIFO, a device): one line, exit 2, at once; never a hang.

gaitfix opens a pattern more than once (main: a FIFO as input hung, opened
twice), the robot config is read again by workers and hashed for reports: a
FIFO, a device or a socket as pattern, robot config or URDF is rejected before
a byte is read.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from gaitfix.errors import InputError
from gaitfix.io.inputs import open_regular

ROOT = Path(__file__).parents[2]
ROBOT_DIR = ROOT / "samples" / "robots" / "biped130"
WALK = ROOT / "samples" / "patterns" / "biped130_walk_4kmh.csv"
FIFO = "not a regular file (a FIFO (named pipe)); gaitfix reads its inputs more than once: give a file"


def _gaitfix(*args, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "gaitfix.cli", *map(str, args)], capture_output=True, text=True,
                          timeout=60, cwd=cwd)


@pytest.fixture
def robot(tmp_path) -> Path:
    for name in ("biped130.toml", "biped130.urdf"):
        shutil.copy(ROBOT_DIR / name, tmp_path / name)
    return tmp_path / "biped130.toml"


def _one_line(done: subprocess.CompletedProcess, line: str) -> None:
    assert done.returncode == 2, done.stderr
    assert done.stderr.splitlines() == [line]


@pytest.mark.slow
@pytest.mark.parametrize("name", ["walk.csv", "walk.mcap"])
@pytest.mark.parametrize("command", ["report", "compensate"])
def test_a_fifo_as_pattern(tmp_path, robot, name, command):
    os.mkfifo(tmp_path / name)
    extra = ["-o", tmp_path / "out.csv"] if command == "compensate" else []
    done = _gaitfix(command, name, "--robot", robot, *extra, cwd=tmp_path)
    _one_line(done, f"gaitfix: {name}: {FIFO}")


@pytest.mark.slow
@pytest.mark.parametrize("name", ["walk.csv", "walk.mcap"])
def test_a_fifo_for_convert_and_diff(tmp_path, name):
    os.mkfifo(tmp_path / name)
    _one_line(_gaitfix("convert", name, "out.csv", cwd=tmp_path), f"gaitfix: {name}: {FIFO}")
    _one_line(_gaitfix("diff", WALK, name, cwd=tmp_path), f"gaitfix: {name}: {FIFO}")


@pytest.mark.slow
def test_a_fifo_as_robot_config(tmp_path):
    os.mkfifo(tmp_path / "robot.toml")
    done = _gaitfix("report", WALK, "--robot", "robot.toml", cwd=tmp_path)
    _one_line(done, f"gaitfix: robot.toml: {FIFO}")


@pytest.mark.slow
def test_a_fifo_as_urdf(tmp_path, robot):
    (tmp_path / "biped130.urdf").unlink()
    os.mkfifo(tmp_path / "biped130.urdf")
    done = _gaitfix("report", WALK, "--robot", robot, cwd=tmp_path)
    _one_line(done, f"gaitfix: {robot}: key robot.urdf: URDF {tmp_path / 'biped130.urdf'}: {FIFO}")
    done = _gaitfix("init-robot", "biped130.urdf", "-o", "new.toml", cwd=tmp_path)
    _one_line(done, f"gaitfix: biped130.urdf: {FIFO}")


@pytest.mark.slow
def test_a_device_as_pattern(tmp_path, robot):
    """/dev/zero named walk.csv (main: read for ever)."""
    (tmp_path / "walk.csv").symlink_to("/dev/zero")
    done = _gaitfix("report", "walk.csv", "--robot", robot, cwd=tmp_path)
    _one_line(done, "gaitfix: walk.csv: " + FIFO.replace("a FIFO (named pipe)", "a character device"))


def test_open_regular(tmp_path):
    os.mkfifo(tmp_path / "pipe")
    with pytest.raises(InputError, match="a FIFO"):
        open_regular(tmp_path / "pipe")
    with pytest.raises(InputError, match="a directory"):
        open_regular(tmp_path)
    with pytest.raises(FileNotFoundError):
        open_regular(tmp_path / "missing")
    with open_regular(WALK) as stream:
        assert stream.read(2) == b"t," and os.get_blocking(stream.fileno())
