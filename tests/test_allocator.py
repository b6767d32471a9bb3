"""The glibc malloc settings the commands run with (gaitfix/allocator.py)."""

import sys

import pytest
from click.testing import CliRunner

from gaitfix import allocator
from gaitfix.cli import cli


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's mallopt")
def test_the_thresholds_are_set_on_linux():
    assert allocator.reuse_freed_arrays()


def test_every_command_sets_them(monkeypatch, tmp_path):
    calls = []
    monkeypatch.setattr(allocator, "reuse_freed_arrays", lambda: calls.append(1) or True)
    result = CliRunner().invoke(cli, ["convert", str(tmp_path / "missing.csv"), str(tmp_path / "out.mcap")])
    assert result.exit_code == 2 and calls == [1]  # set before the command ran (and failed on its input)
