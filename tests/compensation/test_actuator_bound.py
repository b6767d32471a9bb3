"""The compensation's bound on the actuators: no worse than max(1, the input's) effort ratio, no new velocity violations."""

import pytest
from click.testing import CliRunner
from robots import WALK_4KMH, copy_biped130

from gaitfix.cli import cli
from gaitfix.compensation.actuator_bound import actuator_regressions, check_actuators
from gaitfix.errors import CheckFailed


def limits(ratio: float, joint: str = "l_knee", t: float = 1.0, velocity: int = 0, worst=()) -> dict:
    return {"joint_limits": {"worst_effort_ratio": ratio, "worst_effort_joint": joint, "t_worst_effort_s": t,
                             "velocity_violations": velocity, "worst": list(worst)}}


def compensation(*stages: dict) -> dict:
    named = dict(zip(("input", "knee", "ff", "fb"), stages))
    return {"stages": named, "output": list(named.values())[-1]}


def test_the_bound_is_the_larger_of_1_and_the_inputs_ratio():
    assert actuator_regressions(compensation(limits(0.7), limits(0.8), limits(0.99))) == []
    assert actuator_regressions(compensation(limits(1.3), limits(1.3), limits(1.29))) == []
    [problem] = actuator_regressions(compensation(limits(0.7), limits(0.9), limits(1.2), limits(1.01, "r_hip", 2.5)))
    assert problem.startswith("r_hip at t=2.500 s needs 1.010 × its URDF effort, above 1.000")
    assert problem.endswith("first above it: stage ff")
    [problem] = actuator_regressions(compensation(limits(1.3), limits(1.31)))
    assert "above 1.300" in problem and "stage knee" in problem


def test_no_velocity_violation_may_be_added():
    fast = {"joint": "l_knee", "kind": "velocity", "value": -17.0, "limit": -16.0, "t_s": 3.0}
    assert actuator_regressions(compensation(limits(0.5, velocity=4), limits(0.5, velocity=4))) == []
    [problem] = actuator_regressions(compensation(limits(0.5, velocity=4), limits(0.5, velocity=5, worst=[fast])))
    assert problem == ("5 velocity violations against the input's 4; worst l_knee at t=3.000 s, 17.000 rad/s "
                       "against 16.000; first above: stage knee")
    with pytest.raises(CheckFailed, match="more than its input"):
        check_actuators(compensation(limits(0.5), limits(0.5, velocity=1)))


def set_knee_effort(newton_metres: str):
    def edit(tree) -> None:
        for joint in tree.getroot().iter("joint"):
            if joint.get("name") in ("l_knee", "r_knee"):
                joint.find("limit").set("effort", newton_metres)
    return edit


@pytest.mark.slow
def test_compensate_exits_1_where_the_knees_cannot_carry_the_compensated_walk(tmp_path):
    """Knees of 110 N·m: the input walk needs 0.82 of them, the compensated one 1.16 (the body's motion that keeps
    the ZMP in the polygon, from stage ff on): exit 1 naming the knee, the time and the ratio."""
    config = copy_biped130(tmp_path, set_knee_effort("110"))
    result = CliRunner().invoke(cli, ["compensate", str(WALK_4KMH), "--robot", str(config), "-o", str(tmp_path / "o.csv")])
    assert result.exit_code == 1, result.output
    assert "l_knee at t=2.530 s needs 1.155 × its URDF effort, above 1.000" in result.output
    assert "first above it: stage ff" in result.output


@pytest.mark.slow
@pytest.mark.parametrize("name", ["talos walk", "g1 walk", "placo talos_straight_com", "placo g1_turning_com"])
def test_talos_and_g1_walks_keep_the_bound(tmp_path_factory, name):
    """Issue 18's numbers: on Talos and G1 (gaitfix's 1.5 km/h walks, PlaCo's) the compensated output's worst
    |τ|/effort is at most max(1, the input's) and it adds no velocity violation (compensate exits 0)."""
    from robots import knee_inputs
    from test_other_robots import example_robot_data_dir

    robots_dir = example_robot_data_dir()
    if robots_dir is None:
        pytest.skip("example-robot-data is not installed: no Talos/G1 URDFs")
    pattern, config = knee_inputs(tmp_path_factory.mktemp("inputs"), robots_dir)[name]
    out = tmp_path_factory.mktemp("out")
    result = CliRunner().invoke(cli, ["compensate", str(pattern), "--robot", str(config), "-o", str(out / "o.csv"),
                                      "--report", str(out / "r.json")])
    assert result.exit_code == 0, result.output
    import json

    summary = json.loads((out / "r.json").read_text())
    given, output = summary["stages"]["input"]["joint_limits"], summary["output"]["joint_limits"]
    assert output["worst_effort_ratio"] <= max(1.0, given["worst_effort_ratio"])
    assert output["velocity_violations"] <= given["velocity_violations"]


@pytest.mark.slow
def test_a_batch_file_breaking_the_bound_is_check_failed(tmp_path):
    """In an ``--out-dir`` batch the same bound makes the file's record exit 1, "check failed", with its message."""
    from gaitfix.cli.batch import Job, run_job
    from gaitfix.compensation.options import Options

    config = copy_biped130(tmp_path, set_knee_effort("110"))
    result = run_job(Job(str(WALK_4KMH), str(tmp_path / "o.csv"), str(config), Options()))
    assert (result.exit_code, result.status) == (1, "check failed")
    assert "l_knee at t=2.530 s needs 1.155 × its URDF effort" in result.message
    assert result.before is not None and result.after is not None
