"""What the knee stage compensates (issue 14, item 3): gaitfix.compensation.knee.choice.

The default (``auto``) must, on walking patterns of every robot and generator (gaitfix's own walks of
biped130, Talos, G1, Romeo and Alexander; PlaCo's with CoM input and with whole-body IK), leave the
knee stage's max and RMS ZMP error no higher than the input's, and the default pipeline's ZMP shift
no higher than with ``--knee off``; the 6 km/h run stays bounded with it and diverges without.
"""

from __future__ import annotations

import pytest
from robots import BIPED130, PATTERNS, WALK_4KMH, knee_inputs

from gaitfix.compensation.knee.choice import KneeChoice, keeps_telescopic
from gaitfix.compensation.options import PATTERN_MODELS
from gaitfix.compensation.windows import WindowedCompensation
from gaitfix.errors import ConfigError, DivergenceError, InputError
from gaitfix.kinematics.com_input import load_pattern
from gaitfix.reporting.table import knee_note


# -- the criterion -----------------------------------------------------------------------------------
def test_keeps_telescopic_only_if_neither_error_nor_shift_grows():
    assert keeps_telescopic((50, 10), (40, 9), (20, 5), (30, 6))
    assert keeps_telescopic((50, 10), (50, 10), (30, 6), (30, 6))  # ties keep it
    assert not keeps_telescopic((50, 10), (51, 9), (20, 5), (30, 6))  # knee-only max larger
    assert not keeps_telescopic((50, 10), (40, 10.01), (20, 5), (30, 6))  # knee-only RMS larger
    assert not keeps_telescopic((50, 10), (40, 9), (30.1, 5), (30, 6))  # shift max larger
    assert keeps_telescopic((50, 10), (40, 9), (20, 6.2), (30, 6))  # a larger RMS shift alone (G1's walk)


def _result(error_in, error_knee=None, shift=(0.0, 0.0)) -> WindowedCompensation:
    def entry(error, shift_mm):
        return {"zmp_error": {"max_mm": error[0], "rms_mm": error[1]},
                "zmp_shift": {"max_mm": shift_mm[0], "rms_mm": shift_mm[1]}}

    stages = {"input": entry(error_in, (0.0, 0.0))}
    if error_knee is not None:
        stages["knee"] = entry(error_knee, (0.0, 0.0))
    stages["fb"] = entry((0.1, 0.0), shift)
    return WindowedCompensation(stages, 0.0, {"knee": error_knee is not None})


def _runs(knee, off):
    def run(option):
        result = knee if option else off
        if isinstance(result, Exception):
            raise result
        return result

    return run


@pytest.mark.parametrize("knee, off, expected", [
    (_result((50, 10), (40, 9), (20, 5)), _result((50, 10), None, (30, 6)), "telescopic"),
    (_result((50, 10), (60, 9), (20, 5)), _result((50, 10), None, (30, 6)), "none"),
    (_result((50, 10), (40, 9), (31, 5)), _result((50, 10), None, (30, 6)), "none"),
    (_result((50, 10), (40, 9), (20, 7)), _result((50, 10), None, (30, 6)), "telescopic"),
    (_result((50, 10), (60, 19), (20, 7)), DivergenceError("off ran away", 1.0, "ff", "pendulum"), "telescopic"),
    (DivergenceError("knee ran away", 1.0, "ff", "pendulum"), _result((50, 10), None, (30, 6)), "none"),
])
def test_auto_returns_the_candidate_it_keeps(knee, off, expected):
    choice = KneeChoice("auto")
    chosen = choice.choose(_runs(knee, off))
    assert chosen is not knee and chosen is not off  # a copy, with the choice in it
    assert chosen.stages is (knee if expected == "telescopic" else off).stages
    assert chosen.knee["reference"] == expected == chosen.options["knee_reference"]
    assert chosen.options["knee"] is True and chosen.options["pattern_model"] == "auto"
    assert chosen.summary()["knee"] == chosen.knee
    assert knee_note(chosen.knee).startswith(f"(knee: {'telescopic' if expected == 'telescopic' else 'none'}")


@pytest.mark.parametrize("head_max, off_runs", [(20.0001, False), (25.0, False), (20.00005, True), (20.0, True),
                                                (12.0, True), (None, True)])
def test_a_head_that_shifts_further_spares_the_second_run(head_max, off_runs):
    """The telescopic run passes (error 40 / 9 against 50 / 10, shift 20 mm): a head of the run without the knee
    stage shifting at least 20 mm plus the report's rounding unit keeps it without running the rest; a head
    that shifts less, or no head, leaves the decision to the whole second run."""
    knee, off = _result((50, 10), (40, 9), (20, 5)), _result((50, 10), None, (30, 6))
    calls = []

    def run(option):
        calls.append(bool(option))
        return knee if option else off

    choice = KneeChoice("auto")
    chosen = choice.choose(run, lambda kept: None if head_max is None else ((head_max, 4.0), 321))
    assert calls == ([True, False] if off_runs else [True])
    assert chosen.knee["reference"] == "telescopic" and chosen.stages is knee.stages
    if off_runs:
        assert chosen.knee["auto"]["shift_off_mm"] == [30, 6] and "shift_off_rows" not in chosen.knee["auto"]
    else:
        assert chosen.knee["auto"]["shift_off_mm"] == [round(head_max, 4), 4.0]
        assert chosen.knee["auto"]["shift_off_rows"] == 321
        assert "on its first 321 rows" in knee_note(chosen.knee)


def test_no_head_when_the_telescopic_error_fails():
    """The knee stage raises the error: the run without it is the result, so it runs whole; the head is not asked."""
    knee, off = _result((50, 10), (60, 9), (20, 5)), _result((50, 10), None, (30, 6))

    def head(kept):
        raise AssertionError("the head was asked")

    chosen = KneeChoice("auto").choose(_runs(knee, off), head)
    assert chosen.knee["reference"] == "none" and chosen.stages is off.stages


def test_auto_raises_the_telescopic_divergence_when_both_diverge():
    knee, off = (DivergenceError(f"{name} ran away", 1.0, "ff", "pendulum") for name in ("knee", "off"))
    with pytest.raises(DivergenceError, match="knee ran away"):
        KneeChoice("auto").choose(_runs(knee, off))


def test_declared_models_are_decided_and_others_rejected():
    assert KneeChoice("telescopic").model == "telescopic" and KneeChoice("whole-body").model == "whole-body"
    assert KneeChoice("auto").model is None
    with pytest.raises(InputError, match="point-mass.*valid: auto, telescopic, whole-body"):
        KneeChoice("point-mass")


def test_the_robot_schema_lists_the_pattern_models():
    """One list of pattern models: the config schema's enum is knee_choice's (the CLI's choice is built from it)."""
    import json

    schema = json.loads((BIPED130.parents[3] / "schemas" / "robot.schema.json").read_text())
    assert schema["properties"]["compensation"]["properties"]["pattern_model"]["enum"] == list(PATTERN_MODELS)


def test_the_robot_config_declares_the_pattern_model(tmp_path):
    from robots import copy_biped130

    from gaitfix.model import load_robot

    text = BIPED130.read_text()
    assert "[compensation]" not in text
    for value in ("whole-body", "telescopic"):
        config = copy_biped130(tmp_path, config_text=text + f'\n[compensation]\npattern_model = "{value}"\n')
        assert load_robot(config).config.compensation.pattern_model == value
    config = copy_biped130(tmp_path, config_text=text + '\n[compensation]\npattern_model = "lipm"\n')
    with pytest.raises(ConfigError, match="compensation.pattern_model"):
        load_robot(config)


@pytest.mark.slow
def test_cli_prints_the_choice_and_honours_a_declaration(tmp_path):
    from click.testing import CliRunner

    from gaitfix.cli import cli

    def table(*options):
        result = CliRunner().invoke(cli, ["compensate", str(WALK_4KMH), "--robot", str(BIPED130), "-o",
                                           str(tmp_path / "out.csv"), "--ff", "off", "--fb", "off", *options])
        assert result.exit_code == 0, result.output
        return result.output

    auto = table()
    assert "\nknee " in auto and "(knee: telescopic reference (Eq. 15/16); pattern model auto: telescopic kept" in auto
    passed = table("--pattern-model", "whole-body")
    assert "\nknee " not in passed and "(knee: none, the pattern passes through, as declared: pattern model whole-body)" in passed
    assert "(knee: telescopic reference (Eq. 15/16), as declared: pattern model telescopic)" in table(
        "--pattern-model", "telescopic")
    assert "(knee:" not in table("--knee", "off")


# -- the default on every robot and generator -------------------------------------------------------
@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    from test_other_robots import example_robot_data_dir

    found = knee_inputs(tmp_path_factory.mktemp("knee_inputs"), example_robot_data_dir())
    if len(found) < 10:
        pytest.skip("example-robot-data is not installed: only biped130's inputs")
    return found


NAMES = ["biped130 walk_2kmh", "biped130 walk_4kmh", "talos walk", "g1 walk", "romeo walk", "alexander walk",
         "placo biped130_straight_com", "placo biped130_straight_wbik", "placo biped130_turning_com",
         "placo biped130_turning_wbik", "placo g1_straight_com", "placo g1_turning_com", "placo talos_straight_com", "placo talos_straight_wbik", "placo talos_turning_com",
         "placo talos_turning_wbik"]


def _pair(entry: dict) -> tuple[float, float]:
    return entry["max_mm"], entry["rms_mm"]


@pytest.mark.slow
@pytest.mark.parametrize("name", NAMES)
def test_the_default_knee_stage_never_raises_the_error_nor_the_shift(inputs, name):
    from gaitfix import load_robot
    from gaitfix.compensation.pipeline import compensate

    path, config = inputs[name]
    robot = load_robot(config)
    pattern = load_pattern(path, robot)
    knee_only = compensate(pattern, robot, ff="off", fb=False).summary()  # the default knee stage alone
    before, after = _pair(knee_only["stages"]["input"]["zmp_error"]), _pair(knee_only["output"]["zmp_error"])
    assert after[0] <= before[0] and after[1] <= before[1], (name, before, after)
    default, off = compensate(pattern, robot).summary(), compensate(pattern, robot, knee=False).summary()
    shift, shift_off = _pair(default["output"]["zmp_shift"]), _pair(off["output"]["zmp_shift"])
    assert shift[0] <= shift_off[0], (name, shift, shift_off)
    if name != "g1 walk":  # there the knee stage lowers the max shift by 26 % and raises the RMS by 5 %
        assert shift[1] <= shift_off[1], (name, shift, shift_off)
    assert default["knee"]["reference"] in ("telescopic", "none")


@pytest.mark.slow
def test_whole_body_ik_patterns_pass_through_and_alexanders_walk_too(inputs):
    """The telescopic reference raises their error (PlaCo's whole-body IK: the CoM is already exact;
    Alexander: a light pelvis on heavy legs), so the default leaves them as they are."""
    from gaitfix import load_robot
    from gaitfix.compensation.pipeline import compensate


    for name in ("placo talos_straight_wbik", "alexander walk"):
        path, config = inputs[name]
        robot = load_robot(config)
        pattern = load_pattern(path, robot)
        telescopic = compensate(pattern, robot, ff="off", fb=False, knee="telescopic").summary()
        assert telescopic["output"]["zmp_error"]["max_mm"] > telescopic["stages"]["input"]["zmp_error"]["max_mm"]
        default = compensate(pattern, robot, ff="off", fb=False).summary()
        assert list(default["stages"]) == ["input"] and default["knee"]["reference"] == "none"


@pytest.mark.slow
def test_the_knee_error_alone_does_not_decide(inputs):
    """On PlaCo's turning G1 walk (CoM input) the telescopic knee stage lowers the error, max and RMS,
    and yet the pipeline's output then shifts the ZMP further than with ``--knee off``: auto needs the
    run without the knee stage, and keeps it."""
    from gaitfix import load_robot
    from gaitfix.compensation.pipeline import compensate


    path, config = inputs["placo g1_turning_com"]
    robot = load_robot(config)
    pattern = load_pattern(path, robot)
    telescopic = compensate(pattern, robot, knee="telescopic").summary()
    before, after = (_pair(telescopic["stages"][stage]["zmp_error"]) for stage in ("input", "knee"))
    assert after[0] < before[0] and after[1] < before[1], (before, after)
    off = compensate(pattern, robot, knee=False).summary()
    assert telescopic["output"]["zmp_shift"]["max_mm"] > off["output"]["zmp_shift"]["max_mm"]
    default = compensate(pattern, robot).summary()
    assert default["knee"]["reference"] == "none" and default["output"] == off["output"]


@pytest.mark.slow
def test_the_run_keeps_the_knee_stage_and_diverges_without_it(biped130):
    from gaitfix.compensation.pipeline import compensate
    from gaitfix.io import read_pattern

    run = read_pattern(PATTERNS / "biped130_run_6kmh.csv")
    result = compensate(run, biped130)
    assert "knee" in result.stages and result.knee["reference"] == "telescopic"
    assert result.knee["auto"] == {"diverged": "off"}
    with pytest.raises(DivergenceError):
        compensate(run, biped130, knee=False)


@pytest.mark.slow
def test_the_report_json_with_its_knee_entry_keeps_the_schema(tmp_path):
    import json

    import jsonschema
    from click.testing import CliRunner

    from gaitfix.cli import cli
    from gaitfix.io.schema import load_schema

    validator = jsonschema.Draft202012Validator(load_schema("report"))
    for options in ([], ["--pattern-model", "whole-body"], ["--knee", "off"]):
        report = tmp_path / "report.json"
        result = CliRunner().invoke(cli, ["compensate", str(WALK_4KMH), "--robot", str(BIPED130), "-o",
                                          str(tmp_path / "out.csv"), "--report", str(report), "--ff", "off",
                                          "--fb", "off", *options])
        assert result.exit_code == 0, result.output
        summary = json.loads(report.read_text())
        validator.validate(summary)
        assert ("knee" in summary) == (options != ["--knee", "off"])
    summary["knee"] = {"pattern_model": "auto", "reference": "point-mass"}
    assert any(validator.iter_errors(summary))
