"""The command line over the shipped samples: outputs, exit codes, one-line errors."""

import json
import subprocess
import sys

import pytest
from click.testing import CliRunner
from robots import BIPED130, WALK_4KMH

from gaitfix import __version__
from gaitfix.cli import cli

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


@pytest.mark.slow
def test_help_does_not_import_pinocchio_or_mujoco():
    code = "import sys; from gaitfix.cli import main; sys.argv=['gaitfix','--help']\n" \
           "try: main()\nexcept SystemExit: pass\n" \
           "print([m for m in ('pinocchio', 'mujoco', 'matplotlib', 'scipy') if m in sys.modules])"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip().splitlines()[-1] == "[]"


@pytest.mark.slow
def test_report_prints_the_table_and_writes_valid_json(run, tmp_path):
    out = tmp_path / "report.json"
    result = run("report", WALK_4KMH, *ROBOT, "--json", out)
    assert result.exit_code == 0, result.output
    assert "ZMP error max" in result.output
    summary = json.loads(out.read_text())
    assert summary["pattern"] == WALK_4KMH.name and summary["zmp_error"]["max_mm"] > 20


@pytest.mark.slow
def test_report_of_mcap_equals_report_of_csv(run, tmp_path):
    csv_json, mcap_json = tmp_path / "a.json", tmp_path / "b.json"
    run("report", WALK_4KMH, *ROBOT, "--json", csv_json)
    run("report", WALK_4KMH.with_suffix(".mcap"), *ROBOT, "--json", mcap_json)
    a, b = json.loads(csv_json.read_text()), json.loads(mcap_json.read_text())
    a.pop("pattern"), b.pop("pattern")
    assert a == b


@pytest.mark.slow
def test_fail_above_exits_1(run):
    result = run("report", WALK_4KMH, *ROBOT, "--fail-above", 1)
    assert result.exit_code == 1
    assert "exceeds --fail-above" in result.stderr
    assert run("report", WALK_4KMH, *ROBOT, "--fail-above", 1000).exit_code == 0


@pytest.mark.slow
def test_generate_walk_then_report(run, tmp_path):
    out = tmp_path / "walk.mcap"
    result = run("generate", "walk", *ROBOT, "--speed", 2, "--steps", 4, "-o", out)
    assert result.exit_code == 0, result.output
    assert run("report", out, *ROBOT).exit_code == 0


@pytest.mark.slow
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
    import gaitfix.reporting.stream

    def broken(*args, **kwargs):
        raise ZeroDivisionError("boom")

    monkeypatch.setattr(gaitfix.reporting.stream, "stream_report", broken)  # what `report` measures with
    result = run("report", WALK_4KMH, *ROBOT)
    assert result.exit_code == 4
    assert "Traceback" in result.stderr and "ZeroDivisionError" in result.stderr


@pytest.fixture(scope="module")
def short_walk(tmp_path_factory):
    """A 4-step walk at 3 km/h, in CSV and MCAP."""
    from gaitfix.generate.walk import generate_walk
    from gaitfix.io import write_pattern
    from gaitfix.model import load_robot

    folder = tmp_path_factory.mktemp("short")
    pattern = generate_walk(load_robot(BIPED130), speed_kmh=3.0, steps=4)
    for suffix in (".csv", ".mcap"):
        write_pattern(pattern, folder / f"walk{suffix}")
    return folder / "walk.csv", folder / "walk.mcap"


@pytest.mark.slow
def test_compensate_writes_pattern_table_and_report(run, tmp_path, short_walk):
    from gaitfix.io import read_metadata, read_pattern
    from gaitfix.io.schema import validate

    out, report_json = tmp_path / "out.mcap", tmp_path / "report.json"
    result = run("compensate", short_walk[1], *ROBOT, "-o", out, "--report", report_json, "--plots", tmp_path / "p")
    assert result.exit_code == 0, result.output
    for name in ("zmp_error", "models", "moment_force", "zmp_top"):
        png = (tmp_path / "p" / f"{name}.png").read_bytes()
        assert png.startswith(b"\x89PNG") and len(png) > 10_000
    for stage in ("input", "knee", "ff", "fb"):
        assert any(line.startswith(stage) for line in result.output.splitlines())
    summary = json.loads(report_json.read_text())
    validate(summary, "report")
    assert summary["output"]["zmp_error"]["max_mm"] < summary["stages"]["input"]["zmp_error"]["max_mm"]
    assert "zmp0_x" in read_pattern(out).columns
    assert json.loads(read_metadata(out)["options"])["ff"] == "ff3"
    again = run("report", out, *ROBOT, "--json", tmp_path / "again.json")
    assert again.exit_code == 0
    measured = json.loads((tmp_path / "again.json").read_text())["zmp_error"]
    assert measured["max_mm"] == pytest.approx(summary["output"]["zmp_error"]["max_mm"], abs=1e-6)


@pytest.mark.slow
def test_compensate_creates_the_output_folder(run, tmp_path, short_walk):
    out = tmp_path / "new" / "folder" / "out.csv"
    result = run("compensate", short_walk[0], *ROBOT, "-o", out, "--report", tmp_path / "r" / "report.json")
    assert result.exit_code == 0, result.output
    assert out.exists() and (tmp_path / "r" / "report.json").exists()


@pytest.mark.slow
def test_compensate_out_dir_keeps_names_and_formats(run, tmp_path, short_walk):
    result = run("compensate", *short_walk, *ROBOT, "--out-dir", tmp_path / "out", "--ff", "ff2", "--fb", "off")
    assert result.exit_code == 0, result.output
    assert (tmp_path / "out" / "walk.csv").exists() and (tmp_path / "out" / "walk.mcap").exists()


@pytest.mark.parametrize("args, message", [
    ((), "either -o"),
    (("-o", "a.csv", "--out-dir", "d"), "either -o"),
])
def test_compensate_usage_errors_exit_2(run, short_walk, args, message):
    result = run("compensate", short_walk[0], *ROBOT, *args)
    assert result.exit_code == 2 and message in result.stderr


@pytest.mark.slow
def test_compensate_divergence_exits_3_with_report_and_no_pattern(run, tmp_path, short_walk):
    config = tmp_path / "robot.toml"
    text = BIPED130.read_text().replace('urdf = "biped130.urdf"', f'urdf = "{BIPED130.parent / "biped130.urdf"}"')
    config.write_text(text + "\n[compensation]\nmax_pendulum = 0.001\n")
    out, report_json = tmp_path / "out.csv", tmp_path / "report.json"
    result = run("compensate", short_walk[0], "--robot", config, "-o", out, "--report", report_json,
                 "--plots", tmp_path / "p")
    assert result.exit_code == 3
    assert (tmp_path / "p" / "models.png").stat().st_size > 10_000  # plots up to that time
    assert "pendulum" in result.stderr and "t=" in result.stderr and "stage ff" in result.stderr
    assert not out.exists()
    summary = json.loads(report_json.read_text())
    assert summary["diverged"]["stage"] == "ff"
    assert summary["output"]["duration_s"] <= summary["diverged"]["t_s"] + 1e-9
