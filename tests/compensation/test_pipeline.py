"""The compensation pipeline on the sample walk: the numbers of issue 3, limits, invariance."""

import numpy as np
import pytest
from robots import copy_biped130, moved_pattern

from gaitfix.compensation.identify import identify
from gaitfix.compensation.options import Options
from gaitfix.compensation.pipeline import compensate, output_pattern
from gaitfix.compensation.rest import cut_ends
from gaitfix.compensation.run import run_stages
from gaitfix.compensation.steps import Setup
from gaitfix.dynamics.centroidal import PER_SAMPLE, evaluate
from gaitfix.errors import DivergenceError, InputError
from gaitfix.io import read_pattern, write_pattern
from gaitfix.model import load_robot
from gaitfix.reporting import report


@pytest.fixture(scope="module")
def input_report(biped130, walk_pattern):
    return report(walk_pattern, biped130).summary


@pytest.fixture(scope="module")
def paper(biped130, walk_pattern):
    """FF-3 + FB without the knee stage, no refine (issue 3's pipeline)."""
    return compensate(walk_pattern, biped130, knee=False)


@pytest.fixture(scope="module")
def refined(biped130, walk_pattern):
    return compensate(walk_pattern, biped130, refine=True, knee=False)


@pytest.fixture(scope="module")
def with_knee(biped130, walk_pattern):
    """The default pipeline: knee + FF-3 + FB."""
    return compensate(walk_pattern, biped130)


def measured(result, robot, tmp_path, name="out.csv"):
    """What `gaitfix report` says of the written output (read back from disk)."""
    path = tmp_path / name
    write_pattern(output_pattern(result, robot), path)
    return report(read_pattern(path), robot).summary


def assert_limits_kept(summary):
    assert summary["friction"]["violations"] == 0
    assert summary["support"]["desired_outside"] == 0
    assert summary["support"]["real_outside"] == 0


@pytest.mark.slow
def test_paper_pipeline_reaches_the_targets(paper, biped130, input_report, tmp_path):
    out = measured(paper, biped130, tmp_path)
    assert out["zmp_error"]["max_mm"] <= 10.0
    assert out["zmp_error"]["rms_mm"] <= 2.0
    assert out["zmp_shift"]["rms_mm"] < input_report["zmp_error"]["rms_mm"]
    assert out["considered_samples"] == out["samples"]  # the whole pattern, start and end included
    assert_limits_kept(out)
    assert list(paper.stages) == ["input", "ff", "fb"]
    # FF removes most of the error, FB most of what is left.
    errors = [paper.stages[s].report.max_error_mm for s in ("input", "ff", "fb")]
    assert errors[0] > 5 * errors[1] > 0 and errors[1] > errors[2]


@pytest.mark.slow
def test_knee_stage_then_ff_fb_reach_the_targets(with_knee, biped130, input_report, tmp_path):
    """Issue 4: the knee stage alone lowers the max error (the paper: 110 → 90 mm), knee + FF-3 + FB
    reaches max ≤ 10 mm and RMS ≤ 2 mm with less ZMP shift than the input's RMS error."""
    assert list(with_knee.stages) == ["input", "knee", "ff", "fb"]
    knee = with_knee.stages["knee"].report.summary
    assert knee["zmp_error"]["max_mm"] < 0.8 * input_report["zmp_error"]["max_mm"]
    assert knee["zmp_shift"]["max_mm"] == 0.0  # the knee stage moves the body, not the ZMP
    out = measured(with_knee, biped130, tmp_path)
    assert out["zmp_error"]["max_mm"] <= 10.0 and out["zmp_error"]["rms_mm"] <= 2.0
    assert out["zmp_shift"]["rms_mm"] < input_report["zmp_error"]["rms_mm"]
    assert_limits_kept(out)


@pytest.mark.slow
def test_knee_with_refine_reaches_the_offline_targets(biped130, walk_pattern, input_report, tmp_path):
    out = measured(compensate(walk_pattern, biped130, refine=True), biped130, tmp_path)
    assert out["zmp_error"]["max_mm"] <= 2.0
    assert out["zmp_shift"]["rms_mm"] <= 0.25 * input_report["zmp_error"]["rms_mm"]
    assert_limits_kept(out)


@pytest.mark.slow
def test_refine_reaches_the_offline_targets(refined, biped130, input_report, tmp_path):
    out = measured(refined, biped130, tmp_path)
    assert out["zmp_error"]["max_mm"] <= 2.0
    assert out["zmp_error"]["rms_mm"] <= 0.5
    assert out["zmp_shift"]["rms_mm"] <= 0.25 * input_report["zmp_error"]["rms_mm"]
    assert_limits_kept(out)
    assert "refine" in refined.stages


def test_output_starts_and_ends_at_rest(paper, walk_pattern):
    out = paper.pattern
    assert len(out) >= len(walk_pattern)
    assert len(out) - len(walk_pattern) == round(paper.padded_s / walk_pattern.dt)
    for name in ("pend_x", "pend_y", "wheel_pitch", "wheel_roll"):
        values = out.columns[name]
        assert values[0] == 0.0
        assert abs(values[-1]) < 1e-4 and abs(values[-1] - values[-2]) / out.dt < 1e-4


@pytest.mark.slow
def test_output_columns_and_round_trip(paper, biped130, tmp_path):
    out = output_pattern(paper, biped130, joints=True)
    for name in ("zmp0_x", "zmp0_y", "mdfd_mx", "mdfd_my", "mdfd_fx", "mdfd_fy", "pend_x", "pend_y",
                 "wheel_pitch", "wheel_roll"):
        assert name in out.columns
    assert {f"q_{j}" for j in biped130.actuated_joints} <= set(out.columns)
    path = tmp_path / "out.mcap"
    write_pattern(out, path)
    back = read_pattern(path)
    assert list(back.columns) == list(out.columns)
    # zmp0 is the input's desired ZMP; zmp the modified one, p − M_mdfd / F_z.
    zmp0 = back.stack("zmp0_x", "zmp0_y")
    fz = paper.output.dynamics.force[:, 2]
    expected = zmp0 + np.stack([-back.columns["mdfd_my"], back.columns["mdfd_mx"]], axis=1) / fz[:, None]
    assert np.abs(back.zmp[:, :2] - expected).max() < 1e-12


@pytest.mark.slow
def test_low_friction_is_kept(tmp_path, walk_pattern, input_report):
    """μ = 0.9 × the input's worst friction ratio: the input violates friction, the output must not."""
    mu = 0.9 * input_report["friction"]["worst_ratio"]
    config = copy_biped130(tmp_path)
    config.write_text(config.read_text().replace("friction = 0.7", f"friction = {mu!r}"))
    robot = load_robot(config)
    assert report(walk_pattern, robot).summary["friction"]["violations"] > 0
    result = compensate(walk_pattern, robot, knee=False)
    out = measured(result, robot, tmp_path)
    assert_limits_kept(out)
    assert out["zmp_error"]["max_mm"] <= 10.0 and out["zmp_error"]["rms_mm"] <= 2.0
    assert out["zmp_shift"]["rms_mm"] < input_report["zmp_error"]["rms_mm"]
    pendulum, flywheel = result.final.excursion()
    assert pendulum < 0.05 and flywheel < 0.1


@pytest.mark.slow
def test_rotating_and_shifting_the_input_rotates_and_shifts_the_output(biped130, walk_pattern, paper):
    angle, shift = np.deg2rad(35.0), np.array([1.5, -2.0])
    moved = compensate(moved_pattern(walk_pattern, angle, shift), biped130, knee=False)
    expected = moved_pattern(paper.pattern, angle, shift)
    out = moved.pattern
    assert len(out) == len(expected)
    for x, y in (("zmp_x", "zmp_y"), ("zmp0_x", "zmp0_y"), ("body_x", "body_y"), ("pend_x", "pend_y"),
                 ("mdfd_mx", "mdfd_my")):
        a, b = out.stack(x, y), expected.stack(x, y)
        scale = 1e-6 if x != "mdfd_mx" else 1e-3  # [m], [N·m]
        assert np.abs(a - b).max() < scale, x
    for name in ("body_roll", "body_pitch", "body_yaw", "wheel_pitch", "wheel_roll"):
        assert np.abs(out.columns[name] - expected.columns[name]).max() < 1e-6, name


@pytest.mark.slow
@pytest.mark.parametrize("variant", ["ff1", "ff2", "off"])
def test_other_variants_run_and_fb_cleans_up(biped130, walk_pattern, variant):
    result = compensate(walk_pattern, biped130, ff=variant, knee=False)
    assert result.output.max_error_mm <= 10.0
    assert list(result.stages)[-1] == "fb"


def test_already_compensated_input_is_refused(biped130, paper):
    with pytest.raises(InputError, match="already compensated"):
        compensate(paper.pattern, biped130)


@pytest.mark.slow
def test_divergence_names_time_stage_and_quantity(tmp_path, walk_pattern):
    config = copy_biped130(tmp_path)
    config.write_text(config.read_text() + "\n[compensation]\nmax_pendulum = 0.002\n")
    robot = load_robot(config)
    with pytest.raises(DivergenceError) as info:
        compensate(walk_pattern, robot, knee=False)
    error = info.value
    assert error.stage == "ff" and "pendulum" in error.quantity and error.exit_code == 3
    assert "max_pendulum" in str(error)
    summary = error.summary
    assert summary["diverged"]["t_s"] == error.t
    assert summary["output"]["duration_s"] <= error.t + 1e-9  # reported up to that time
    assert "input" in summary["stages"]


@pytest.mark.slow
@pytest.mark.parametrize("turn_deg", [8.0, -8.0])
def test_turning_walk_reaches_the_targets(biped130, turn_deg):
    from gaitfix.generate.walk import generate_walk

    pattern = generate_walk(biped130, speed_kmh=3.0, steps=10, turn=np.deg2rad(turn_deg))
    input_rms = report(pattern, biped130).summary["zmp_error"]["rms_mm"]
    for refine, (max_mm, rms_mm, shift) in ((False, (10.0, 2.0, 1.0)), (True, (2.0, 0.5, 0.25))):
        out = compensate(pattern, biped130, refine=refine, knee=False).output.summary
        assert out["zmp_error"]["max_mm"] <= max_mm and out["zmp_error"]["rms_mm"] <= rms_mm
        assert out["zmp_shift"]["rms_mm"] <= shift * input_rms
        assert_limits_kept(out)


@pytest.mark.parametrize("samples", [2, 3])
def test_the_shortest_standing_patterns_compensate(biped130, walk_pattern, samples):
    """Two or three samples at rest need no rest added; their last samples are re-measured from fewer than four."""
    standing = walk_pattern.head(samples)  # the walk stands still before its first step
    result = compensate(standing, biped130)
    assert result.padded_s == 0.0 and len(result.pattern) == samples
    assert result.output.max_error_mm < 1.0


@pytest.mark.slow
def test_the_stages_end_rows_are_evaluated_as_each_stage_alone(biped130, walk_pattern):
    """cut_ends (one batched evaluation of all the stages' end rows) gives, to the bit, what evaluate() of
    each stage's cut end rows gives: the trimmed stages are those of a per-stage re-evaluation."""
    stages, _ = run_stages(Setup(biped130, identify(biped130), Options()), walk_pattern.padded(1.0), knee=True)
    count = len(walk_pattern) + 150
    low = count - 4
    for stage, end in zip(stages.values(), cut_ends(biped130, list(stages.values()), low, count)):
        alone = evaluate(biped130, stage.pattern.head(count).rows(low, count), stage.dynamics.q[low:count])
        for name in PER_SAMPLE:
            assert np.array_equal(getattr(end, name), getattr(alone, name), equal_nan=True), name
