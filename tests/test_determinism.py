"""The same inputs and options give byte-identical files: ``generate walk|run`` and ``compensate``
(CSV and MCAP patterns, the ``--report`` JSON).

Each command runs twice, in different folders (so no path can leak into an output): once in a
fresh Python process with another hash seed (set and dict orders, import-time state), once in
this one (after the other tests: caches and module state). Patterns are short (a 2-step walk at
50 Hz) to keep this fast.
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner
from robots import BIPED130

from gaitfix.cli import cli

pytestmark = pytest.mark.slow  # each command also in a fresh Python process

ROBOT = ["--robot", str(BIPED130)]
SHORT = ["--speed", "3", "--steps", "2", "--dt", "0.02"]

CASES = {
    "generate walk": (["generate", "walk", *ROBOT, *SHORT, "-o", "{out}/walk.csv"], ["walk.csv"]),
    "generate turning walk": (["generate", "walk", *ROBOT, *SHORT, "--turn", "10", "-o", "{out}/turn.mcap"],
                              ["turn.mcap"]),
    "generate run": (["generate", "run", *ROBOT, "--speed", "6", "--steps", "2", "--dt", "0.02",
                      "-o", "{out}/run.mcap"], ["run.mcap"]),
    "compensate csv and report": (["compensate", "{inputs}/walk.csv", *ROBOT, "-o", "{out}/comp.csv",
                                   "--report", "{out}/comp.json"], ["comp.csv", "comp.json"]),
    "compensate mcap": (["compensate", "{inputs}/walk.mcap", *ROBOT, "-o", "{out}/comp.mcap"], ["comp.mcap"]),
}
"""name: (arguments with {out} and {inputs} folders, files written into {out})."""


@pytest.fixture(scope="module")
def inputs(tmp_path_factory) -> Path:
    """A folder with the same short walk as walk.csv and walk.mcap."""
    from gaitfix.generate.walk import generate_walk
    from gaitfix.io import write_pattern
    from gaitfix.model import load_robot

    folder = tmp_path_factory.mktemp("inputs")
    pattern = generate_walk(load_robot(BIPED130), speed_kmh=3.0, steps=2, dt=0.02)
    for name in ("walk.csv", "walk.mcap"):
        write_pattern(pattern, folder / name)
    return folder


def other_hash_seed() -> str:
    """A PYTHONHASHSEED for the child that differs from this process's (0 disables randomisation)."""
    seed = os.environ.get("PYTHONHASHSEED", "random")
    return str(int(seed) + 1) if seed.isdigit() else "0"


def run_in_subprocess(args: list[str]) -> None:
    env = {**os.environ, "PYTHONHASHSEED": other_hash_seed()}
    code = "from gaitfix.cli import main; main()"
    done = subprocess.run([sys.executable, "-c", code, *args], env=env, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr


def run_in_process(args: list[str]) -> None:
    result = CliRunner().invoke(cli, args, catch_exceptions=False)
    assert result.exit_code == 0, result.output


def digests(folder: Path, names: list[str]) -> dict[str, str]:
    """SHA-256 of each output file (which must exist and not be empty)."""
    out = {}
    for name in names:
        data = (folder / name).read_bytes()
        assert data, name
        out[name] = hashlib.sha256(data).hexdigest()
    return out


@pytest.mark.parametrize("case", sorted(CASES))
def test_two_runs_write_the_same_bytes(case, inputs, tmp_path):
    template, names = CASES[case]
    runs = {}
    for label, runner in (("subprocess", run_in_subprocess), ("in-process", run_in_process)):
        out = tmp_path / label
        out.mkdir()
        runner([arg.format(out=out, inputs=inputs) for arg in template])
        runs[label] = digests(out, names)
    assert runs["subprocess"] == runs["in-process"]
