"""gaitfix/io/temporaries.py: unnamed temporaries that cannot outlive the process, short named ones elsewhere."""

from __future__ import annotations

import errno
import os
import signal
import subprocess
import sys
import time

import pytest

from gaitfix.io import temporaries
from gaitfix.io.atomic import atomic_write

DEAD_PID = 2**22 + 12345  # above the default pid_max of 4194304: never a running process


def _files(folder):
    return sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*"))


def test_temporaries_are_unnamed_while_written(tmp_path):
    with atomic_write(tmp_path / "out.txt") as stream:
        stream.write("x" * 100_000)
        stream.flush()
        assert _files(tmp_path) == []  # O_TMPFILE: nothing to leave behind on SIGKILL
    assert _files(tmp_path) == ["out.txt"]


@pytest.mark.slow
def test_sigkill_leaves_no_temporary(tmp_path):
    code = ("import sys, time\nfrom gaitfix.io.atomic import atomic_write\n"
            "with atomic_write(sys.argv[1]) as stream:\n"
            "    stream.write('x' * 10_000_000); stream.flush(); print('written', flush=True); time.sleep(60)\n")
    (tmp_path / "out.csv").write_text("old")
    child = subprocess.Popen([sys.executable, "-c", code, str(tmp_path / "out.csv")], stdout=subprocess.PIPE, text=True)
    assert child.stdout.readline() == "written\n"
    child.send_signal(signal.SIGKILL)
    child.wait()
    child.stdout.close()
    assert _files(tmp_path) == ["out.csv"] and (tmp_path / "out.csv").read_text() == "old"


# -- named temporaries where O_TMPFILE is missing ----------------------------------------------------
@pytest.fixture
def no_tmpfile(monkeypatch):
    real_open = os.open

    def open_(path, flags, mode=0o777, *, dir_fd=None):
        if flags & os.O_TMPFILE == os.O_TMPFILE:
            raise OSError(errno.EOPNOTSUPP, "Operation not supported")
        return real_open(path, flags, mode, dir_fd=dir_fd)
    monkeypatch.setattr(os, "open", open_)
    monkeypatch.setattr(temporaries, "_swept", set())


def test_without_o_tmpfile_a_short_named_temporary_is_used(tmp_path, no_tmpfile):
    target = tmp_path / ("n" * 251 + ".csv")
    with atomic_write(target) as stream:
        stream.write("x")
        (temp,) = _files(tmp_path)
        assert temp.startswith(".gaitfix-") and len(temp) < 40
    assert _files(tmp_path) == [target.name]


def test_stale_temporaries_of_dead_processes_are_removed(tmp_path, no_tmpfile):
    old = time.time() - 3600
    stale = [tmp_path / f".gaitfix-{DEAD_PID}-0123abcd.tmp", tmp_path / f".out.csv.{DEAD_PID}.0123abcd.tmp"]
    kept = [tmp_path / f".gaitfix-{os.getpid()}-0123abcd.tmp",  # a running process's
            tmp_path / f".other.csv.{DEAD_PID}.0123abcd.tmp",  # an older version's, of another target
            tmp_path / ".gaitfix-notes.tmp"]  # not ours
    for path in stale + kept:
        path.write_text("")
        os.utime(path, (old, old))
    fresh = tmp_path / f".gaitfix-{DEAD_PID}-89abcdef.tmp"  # may still be in use by a process in another pid namespace
    fresh.write_text("")
    with atomic_write(tmp_path / "out.csv") as stream:
        stream.write("x")
    assert _files(tmp_path) == sorted(p.name for p in [*kept, fresh, tmp_path / "out.csv"])
