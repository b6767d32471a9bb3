"""The report's joint_limits section: torques against the URDF effort, velocities, joints without a limit, --fail-on."""

import json

import numpy as np
import pytest
from click.testing import CliRunner
from robots import BIPED130, WALK_4KMH, copy_biped130

from gaitfix.cli import cli
from gaitfix.dynamics.joint_torques import contact_flags, joint_torques
from gaitfix.kinematics.trajectory import joint_trajectory
from gaitfix.model import load_robot
from gaitfix.reporting import report


def set_limit(values: dict[str, str], attribute: str = "effort"):
    """A URDF edit setting ``attribute`` of the ``<limit>`` of the joints named in ``values``."""
    def edit(tree) -> None:
        for joint in tree.getroot().iter("joint"):
            if joint.get("name") in values:
                joint.find("limit").set(attribute, values[joint.get("name")])
    return edit


def test_the_walk_stays_within_biped130s_efforts_and_reports_each_joint(biped130, walk_pattern):
    summary = report(walk_pattern, biped130).summary["joint_limits"]
    assert summary["effort_violations"] == 0 and 0.5 < summary["worst_effort_ratio"] < 1.0
    assert summary["no_effort_limit"] == [] and summary["no_velocity_limit"] == []
    joints = {entry["joint"]: entry for entry in summary["joints"]}
    assert list(joints) == list(biped130.actuated_joints)
    worst = joints[summary["worst_effort_joint"]]
    assert worst["effort_ratio"] == summary["worst_effort_ratio"] and worst["t_max_torque_s"] == summary["t_worst_effort_s"]
    # the numbers are the torques' own: peak |τ| of the batched inverse dynamics
    tau = joint_torques(biped130, joint_trajectory(biped130, walk_pattern), contact_flags(walk_pattern), walk_pattern.dt)
    iv = biped130.model.idx_vs[biped130.model.getJointId(summary["worst_effort_joint"])]
    assert worst["max_torque_nm"] == pytest.approx(np.abs(tau[:, iv]).max(), abs=1e-4)
    assert worst["effort_nm"] == biped130.model.effortLimit[iv]


def test_lowered_efforts_are_counted_and_a_joint_without_one_is_listed_not_counted(tmp_path, walk_pattern):
    config = copy_biped130(tmp_path, set_limit({"l_knee": "40", "r_knee": "40", "l_hip_pitch": "0"}))
    robot = load_robot(config)
    summary = report(walk_pattern, robot).summary["joint_limits"]
    assert summary["no_effort_limit"] == ["l_hip_pitch"]
    joints = {entry["joint"]: entry for entry in summary["joints"]}
    assert joints["l_hip_pitch"]["effort_nm"] is None and joints["l_hip_pitch"]["effort_ratio"] is None
    assert joints["l_hip_pitch"]["max_torque_nm"] > 0
    knees = [w for w in summary["worst"] if w["kind"] == "effort"]
    assert {w["joint"] for w in knees} == {"l_knee", "r_knee"}
    assert summary["worst_effort_joint"] in ("l_knee", "r_knee") and summary["worst_effort_ratio"] > 1.0
    tau = joint_torques(robot, joint_trajectory(robot, walk_pattern), contact_flags(walk_pattern), walk_pattern.dt)
    knee_columns = [robot.model.idx_vs[robot.model.getJointId(name)] for name in ("l_knee", "r_knee")]
    assert summary["effort_violations"] == int(np.count_nonzero(np.abs(tau[:, knee_columns]) > 40.0))


@pytest.mark.slow
def test_fail_on_effort_exits_1_naming_the_joint_time_and_ratio(tmp_path):
    config = copy_biped130(tmp_path, set_limit({"l_knee": "40", "r_knee": "40"}))
    runner = CliRunner()
    passed = runner.invoke(cli, ["report", str(WALK_4KMH), "--robot", str(config), "--json", str(tmp_path / "r.json")])
    assert passed.exit_code == 0, passed.output
    limits = json.loads((tmp_path / "r.json").read_text())["joint_limits"]
    failed = runner.invoke(cli, ["report", str(WALK_4KMH), "--robot", str(config), "--fail-on", "effort"])
    assert failed.exit_code == 1
    assert f"worst {limits['worst_effort_joint']} at t={limits['t_worst_effort_s']:.3f} s" in failed.output
    assert f"{limits['worst_effort_ratio']:.3f} × its effort" in failed.output
    sample = runner.invoke(cli, ["report", str(WALK_4KMH), "--robot", str(BIPED130), "--fail-on", "effort"])
    assert sample.exit_code == 0, sample.output  # the sample walk is within biped130's efforts


def test_a_peak_below_the_reports_resolution_keeps_the_earliest_time():
    """Rounding noise (a joint at rest: |q̇| ~ 1e-16) does not choose the peak's time; a real peak does, and ties
    at the printed resolution keep the earliest sample, whichever block they come in."""
    from gaitfix.reporting.joint_limits import VELOCITY_DIGITS, Peak

    t = np.arange(6) * 0.005
    noise = np.array([1e-17, -3e-16, 2e-16, 0.0, -1e-15, 4e-17])
    peak = Peak(0, 20.0, VELOCITY_DIGITS)
    peak.add(t[:3], noise[:3])
    peak.add(t[3:], noise[3:])
    assert (peak.largest.value, peak.largest.t, peak.ratio) == (0.0, 0.0, 0.0)
    peak.add(t + 1.0, np.array([0.0, 2.0, -2.0000000001, 1.0, 0.0, 0.0]))
    assert (peak.largest.value, peak.largest.t) == (2.0, 1.005)
