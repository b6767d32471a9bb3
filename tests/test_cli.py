"""The command line over the shipped samples: outputs, exit codes, one-line errors."""

import json
import subprocess
import sys

import pytest
from click.testing import CliRunner

from gaitfix import __version__
from gaitfix.cli import cli
from robots import BIPED130, WALK_4KMH

ROBOT = ["--robot", str(BIPED130)]


@pytest.fixture
def run():
    runner = CliRunner()

    def invoke(*args):
        return runner.invoke(cli, [str(a) for a in args], catch_exceptions=False)

    return invoke


def test_version(run):
    result = run("--version")
    assert result.exit_code == 0 and __version__ in result.output


def test_help_does_not_import_pinocchio_or_mujoco():
    code = "import sys; from gaitfix.cli import main; sys.argv=['gaitfix','--help']\n" \
           "try: main()\nexcept SystemExit: pass\n" \
           "print([m for m in ('pinocchio', 'mujoco', 'matplotlib', 'scipy') if m in sys.modules])"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip().splitlines()[-1] == "[]"


def test_report_prints_the_table_and_writes_valid_json(run, tmp_path):
    out = tmp_path / "report.json"
    result = run("report", WALK_4KMH, *ROBOT, "--json", out)
    assert result.exit_code == 0, result.output
    assert "ZMP error max" in result.output
    summary = json.loads(out.read_text())
    assert summary["pattern"] == WALK_4KMH.name and summary["zmp_error"]["max_mm"] > 20


def test_report_of_mcap_equals_report_of_csv(run, tmp_path):
    csv_json, mcap_json = tmp_path / "a.json", tmp_path / "b.json"
    run("report", WALK_4KMH, *ROBOT, "--json", csv_json)
    run("report", WALK_4KMH.with_suffix(".mcap"), *ROBOT, "--json", mcap_json)
    a, b = json.loads(csv_json.read_text()), json.loads(mcap_json.read_text())
    a.pop("pattern"), b.pop("pattern")
    assert a == b


def test_fail_above_exits_1(run):
    result = run("report", WALK_4KMH, *ROBOT, "--fail-above", 1)
    assert result.exit_code == 1
    assert "exceeds --fail-above" in result.stderr
    assert run("report", WALK_4KMH, *ROBOT, "--fail-above", 1000).exit_code == 0


def test_generate_walk_then_report(run, tmp_path):
    out = tmp_path / "walk.mcap"
    result = run("generate", "walk", *ROBOT, "--speed", 2, "--steps", 4, "-o", out)
    assert result.exit_code == 0, result.output
    assert run("report", out, *ROBOT).exit_code == 0


def test_convert_round_trip_is_bit_exact(run, tmp_path):
    mcap, back = tmp_path / "w.mcap", tmp_path / "w.csv"
    assert run("convert", WALK_4KMH, mcap).exit_code == 0
    assert run("convert", mcap, back).exit_code == 0
    assert back.read_bytes() == WALK_4KMH.read_bytes()


def bad_inputs(tmp_path):
    lines = WALK_4KMH.read_text().splitlines()
    header = lines[0].split(",")
    cases = {}

    def variant(name, text):
        path = tmp_path / name
        path.write_text(text)
        cases[name] = path

    row = lines[5].split(",")
    row[header.index("body_x")] = "nan"
    variant("nan.csv", "\n".join(lines[:5] + [",".join(row)] + lines[6:]) + "\n")
    variant("unknown.csv", "\n".join([lines[0] + ",bogus"] + [l + ",0" for l in lines[1:]]) + "\n")
    variant("ragged.csv", "\n".join(lines[:3] + [lines[3] + ",1"] + lines[4:]) + "\n")
    variant("nota.mcap", "hello")
    return cases


@pytest.mark.parametrize("name, where", [
    ("nan.csv", "row 5"), ("unknown.csv", "bogus"), ("ragged.csv", "row 3"), ("nota.mcap", "nota.mcap"),
])
def test_bad_input_is_one_line_exit_2_and_no_output(run, tmp_path, name, where):
    path = bad_inputs(tmp_path)[name]
    out = tmp_path / "out.json"
    result = run("report", path, *ROBOT, "--json", out)
    assert result.exit_code == 2
    assert len(result.stderr.strip().splitlines()) == 1
    assert str(path.name) in result.stderr and where in result.stderr
    assert "Traceback" not in result.stderr
    assert not out.exists()


def test_bad_robot_config_is_exit_2(run, tmp_path):
    config = tmp_path / "robot.toml"
    config.write_text(BIPED130.read_text().replace("\"l_knee\", \"l_ankle_pitch\"", "\"l_kne\", \"l_ankle_pitch\"").replace('urdf = "biped130.urdf"', f'urdf = "{BIPED130.parent / "biped130.urdf"}"'))
    result = run("report", WALK_4KMH, "--robot", config)
    assert result.exit_code == 2
    assert "l_kne" in result.stderr and "valid joints" in result.stderr


def test_unknown_extension_is_exit_2(run, tmp_path):
    path = tmp_path / "walk.txt"
    path.write_text("t\n0\n")
    result = run("report", path, *ROBOT)
    assert result.exit_code == 2 and "valid extensions" in result.stderr


def test_internal_error_exits_4_with_traceback(run, monkeypatch):
    import gaitfix.reporting

    def broken(*args, **kwargs):
        raise ZeroDivisionError("boom")

    monkeypatch.setattr(gaitfix.reporting, "report", broken)
    result = run("report", WALK_4KMH, *ROBOT)
    assert result.exit_code == 4
    assert "Traceback" in result.stderr and "ZeroDivisionError" in result.stderr
