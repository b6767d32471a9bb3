"""gaitfix/io/atomic.py: publications (all or nothing), missing folders, write faults as one InputError."""

from __future__ import annotations

import errno
import json
import math
import os

import pytest

from gaitfix.cli.common import write_json
from gaitfix.errors import InputError
from gaitfix.io.atomic import atomic_path, atomic_write, publication


def _files(folder):
    return sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*"))


@pytest.fixture
def dev_full(monkeypatch, tmp_path):
    """Every temporary opened for writing in tmp_path/full is /dev/full: writes fail with ENOSPC."""
    real_open = os.open
    folder = tmp_path / "full"
    folder.mkdir()

    def open_(path, flags, mode=0o777, *, dir_fd=None):
        if flags & os.O_WRONLY and str(folder) in os.fspath(path):
            return real_open("/dev/full", os.O_WRONLY)
        return real_open(path, flags, mode, dir_fd=dir_fd)
    monkeypatch.setattr(os, "open", open_)
    return folder


# -- one file --------------------------------------------------------------------------------------
@pytest.mark.parametrize("size", [10, 1 << 20])  # flushed only at the end / written by the body
def test_full_disk_is_one_input_error_not_the_second_enospc_of_close(dev_full, size):
    target = dev_full / "out.csv"
    with pytest.raises(InputError) as info:
        with atomic_write(target) as stream:
            stream.write("x" * size)
    assert str(info.value) == f"{target}: cannot write: No space left on device"
    assert list(dev_full.iterdir()) == []


def test_a_failing_fsync_is_one_input_error_and_the_old_file_stays(tmp_path, monkeypatch):
    target = tmp_path / "out.json"
    target.write_text("old")
    monkeypatch.setattr(os, "fsync", lambda fd: (_ for _ in ()).throw(OSError(errno.EIO, "Input/output error")))
    with pytest.raises(InputError, match=r"out.json: cannot write: Input/output error$"):
        with atomic_write(target) as stream:
            stream.write("new")
    assert target.read_text() == "old" and _files(tmp_path) == ["out.json"]


def test_an_os_error_of_the_callers_code_passes_unchanged(tmp_path):
    with pytest.raises(FileNotFoundError), atomic_write(tmp_path / "out.txt") as stream:
        stream.write("x")
        (tmp_path / "no" / "such").read_bytes()
    assert _files(tmp_path) == []


def test_missing_folders_are_created_and_removed_again_on_failure(tmp_path):
    target = tmp_path / "a" / "b" / "out.txt"
    with pytest.raises(RuntimeError), atomic_write(target) as stream:
        stream.write("x")
        raise RuntimeError
    assert _files(tmp_path) == []
    with atomic_write(target) as stream:
        stream.write("x")
    assert target.read_text() == "x"


def test_a_file_as_folder_is_an_input_error(tmp_path):
    (tmp_path / "file").write_text("")
    with pytest.raises(InputError, match=r"file/x/out.txt: cannot write: .*file is not a folder$"):
        with atomic_write(tmp_path / "file" / "x" / "out.txt") as stream:
            stream.write("x")


def test_a_255_byte_name_works_and_256_is_one_line(tmp_path):
    longest = tmp_path / ("n" * 251 + ".csv")
    with atomic_write(longest) as stream:
        stream.write("x")
    assert longest.read_text() == "x" and _files(tmp_path) == [longest.name]
    with pytest.raises(InputError, match="cannot write: File name too long$"):
        with atomic_write(tmp_path / ("n" * 252 + ".csv")) as stream:
            stream.write("x")
    assert _files(tmp_path) == [longest.name]


def test_permissions_are_those_of_open(tmp_path):
    umask = os.umask(0o027)
    try:
        with atomic_write(tmp_path / "out.txt") as stream:
            stream.write("x")
    finally:
        os.umask(umask)
    assert (tmp_path / "out.txt").stat().st_mode & 0o777 == 0o640


# -- publications ----------------------------------------------------------------------------------
def test_a_publication_publishes_nothing_until_it_ends(tmp_path):
    with publication():
        for name in ("a.json", "b/c.json"):
            write_json(tmp_path / name, {"name": name})
            assert not (tmp_path / name).exists()
    assert json.loads((tmp_path / "b" / "c.json").read_text()) == {"name": "b/c.json"}


@pytest.mark.parametrize("error", [RuntimeError, KeyboardInterrupt, SystemExit])
def test_an_exception_in_a_publication_publishes_nothing(tmp_path, error):
    (tmp_path / "a.json").write_text("old")
    with pytest.raises(error), publication():
        write_json(tmp_path / "a.json", {"new": 1})
        write_json(tmp_path / "new" / "b.json", {"new": 2})
        raise error
    assert _files(tmp_path) == ["a.json"] and (tmp_path / "a.json").read_text() == "old"


def test_a_failing_last_file_publishes_none(dev_full, tmp_path):
    (tmp_path / "a.json").write_text("old")
    with pytest.raises(InputError, match="full/b.json: cannot write: No space left on device"), publication():
        write_json(tmp_path / "a.json", {"new": 1})
        write_json(dev_full / "b.json", {"new": 2})
    assert (tmp_path / "a.json").read_text() == "old" and _files(dev_full) == []


def test_commit_then_error_keeps_what_was_published(tmp_path):
    with pytest.raises(RuntimeError), publication() as outputs:
        write_json(tmp_path / "a.json", {})
        outputs.commit()
        raise RuntimeError
    assert _files(tmp_path) == ["a.json"]


def test_writes_after_a_commit_are_published_at_the_end_or_discarded(tmp_path):
    with publication() as outputs:
        write_json(tmp_path / "a.json", {})
        outputs.commit()
        write_json(tmp_path / "b.json", {})
        assert _files(tmp_path) == ["a.json"]
    assert _files(tmp_path) == ["a.json", "b.json"]
    with pytest.raises(RuntimeError), publication() as outputs:
        write_json(tmp_path / "c.json", {})
        outputs.commit()
        write_json(tmp_path / "d.json", {})
        raise RuntimeError
    assert _files(tmp_path) == ["a.json", "b.json", "c.json"]


@pytest.mark.parametrize("old", [True, False])
def test_a_failing_replacement_puts_the_old_files_back(tmp_path, monkeypatch, old):
    if old:
        for name in ("a.json", "b.json"):
            (tmp_path / name).write_text("old " + name)
    real_replace = os.replace

    def replace(source, target, **kwargs):
        if os.fspath(target).endswith("c.json"):
            raise OSError(errno.EROFS, "Read-only file system")
        return real_replace(source, target, **kwargs)
    monkeypatch.setattr(os, "replace", replace)
    with pytest.raises(InputError, match=r"c.json: cannot write: Read-only file system$"), publication():
        for name in ("a.json", "b.json", "c.json"):
            write_json(tmp_path / name, {"new": name})
    assert _files(tmp_path) == (["a.json", "b.json"] if old else [])
    if old:
        assert [(tmp_path / n).read_text() for n in ("a.json", "b.json")] == ["old a.json", "old b.json"]


def test_a_failing_link_publishes_none(tmp_path, monkeypatch):
    real_link = os.link
    calls = []

    def link(source, target, **kwargs):
        calls.append(target)
        if len(calls) == 2:
            raise OSError(errno.ENOSPC, "No space left on device")
        return real_link(source, target, **kwargs)
    monkeypatch.setattr(os, "link", link)
    with pytest.raises(InputError, match=r"b.json: cannot write: No space left on device$"), publication():
        write_json(tmp_path / "a.json", {})
        write_json(tmp_path / "b.json", {})
    assert _files(tmp_path) == []


def test_the_same_target_twice_keeps_the_last(tmp_path):
    with publication():
        write_json(tmp_path / "a.json", {"n": 1})
        write_json(tmp_path / "." / "a.json", {"n": 2})
    assert json.loads((tmp_path / "a.json").read_text()) == {"n": 2} and _files(tmp_path) == ["a.json"]


def test_atomic_path_is_published_with_the_rest(tmp_path):
    with publication():
        with atomic_path(tmp_path / "video.mp4", ".mp4") as temp:
            assert temp.parent == tmp_path and temp.name.startswith(".gaitfix-") and temp.suffix == ".mp4"
            temp.write_bytes(b"frames")
        write_json(tmp_path / "r.json", {})
        assert _files(tmp_path) == [temp.name]
    assert _files(tmp_path) == ["r.json", "video.mp4"] and (tmp_path / "video.mp4").read_bytes() == b"frames"


# -- JSON ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_json_refuses_nan_and_leaves_no_half_file(tmp_path, value):
    (tmp_path / "r.json").write_text("old")
    with pytest.raises(ValueError, match="Out of range float values are not JSON compliant"):
        write_json(tmp_path / "r.json", {"a": [1.0] * 5000, "b": value})
    assert _files(tmp_path) == ["r.json"] and (tmp_path / "r.json").read_text() == "old"

