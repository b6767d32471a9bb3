"""The PlaCo walks of tests/data/placo (made by tests/placo/make_placo_patterns.py; placo not needed here).

Two parts:

- the files are what their README says: gaitfix reads them (``gaitfix report`` exits 0), 200 Hz,
  8–10 s, soles flat, turning walks ≥ 10° per step, a foot in contact at every sample, the
  whole-body-IK variants' detailed-model CoM is PlaCo's CoM, versions recorded;
- ``test_issue14_item1_acceptance``: **issue 14, item 1's acceptance check** (the limiter's least
  move), measured by tests/placo_acceptance.py. On main's code it fails on every pattern (the
  limiter throws the ZMP to a far corner of the polygon: 93–161 mm more than needed; G1's turning
  walk diverges). With the 2-D limiter (nearest point of the polygon) biped130's and Talos's walks
  pass (11–24 mm); G1's (86.3 and 95.0 mm: right after each lift-off PlaCo's ZMP is 92–105 mm outside
  G1's 50 mm-wide sole for 35–45 ms, and the pendulum that absorbed the limited moment gave it back
  where the input is inside the hull) pass since the flywheel takes what the polygon cuts
  (:func:`gaitfix.compensation.loop.limiter.limit_support`).
"""

from __future__ import annotations

import json
import math

import numpy as np
import placo_acceptance as acceptance
import pytest
from click.testing import CliRunner

from gaitfix.cli import cli

pytestmark = pytest.mark.slow  # ten PlaCo walks compensated

PATTERNS = acceptance.pattern_files()
NAMES = [p.stem for p in PATTERNS]
ROBOT_NAMES = ("biped130", "talos", "g1")


def test_the_committed_set():
    """Each robot walks straight and turning with CoM input; Talos and biped130 with whole-body IK too."""
    expected = {f"{robot}_{walk}_com" for robot in ROBOT_NAMES for walk in ("straight", "turning")}
    expected |= {f"{robot}_{walk}_wbik" for robot in ("biped130", "talos") for walk in ("straight", "turning")}
    assert set(NAMES) == expected


def test_versions_are_recorded():
    meta = json.loads((acceptance.DATA / "placo_patterns.json").read_text())
    assert meta["placo"].startswith("0.10.") and meta["pin"] == "3.8.0"
    assert set(meta["patterns"]) == set(NAMES)
    assert meta["dt_s"] == 0.005


@pytest.fixture(scope="module")
def configs(tmp_path_factory):
    try:
        return acceptance.write_configs(tmp_path_factory.mktemp("placo_configs"))
    except LookupError as error:
        pytest.skip(str(error))


@pytest.fixture(scope="module")
def robots(configs):
    import gaitfix

    return {name: gaitfix.load_robot(path) for name, path in configs.items()}


@pytest.mark.parametrize("path", PATTERNS, ids=NAMES)
def test_pattern_is_a_placo_walk(path, robots):
    import gaitfix

    robot = robots[acceptance.robot_of(path)]
    pattern = gaitfix.read_pattern(path, robot)
    assert pattern.dt == pytest.approx(0.005, abs=1e-12)
    assert 8.0 <= pattern.duration <= 10.1
    contact = np.stack([pattern.foot(side).contact for side in ("left", "right")], axis=1)
    assert contact.any(axis=1).all()  # no flight
    lift_offs = int(np.sum(contact[:-1] & ~contact[1:]))
    assert lift_offs >= 10
    for side in ("left", "right"):
        foot = pattern.foot(side)
        np.testing.assert_allclose(foot.rpy[:, :2], 0.0, atol=1e-12)  # soles flat
        np.testing.assert_allclose(foot.position[foot.contact, 2], 0.0, atol=1e-9)
    yaw = np.unwrap(pattern.foot("left").rpy[:, 2])
    if "turning" in path.stem:
        assert abs(yaw[-1] - yaw[0]) / lift_offs >= math.radians(10.0)  # per step (the last one closes the feet)
    else:
        np.testing.assert_allclose(yaw, 0.0, atol=1e-12)


@pytest.mark.parametrize("path", [p for p in PATTERNS if p.stem.endswith("_wbik")], ids=lambda p: p.stem)
def test_whole_body_variant_has_placo_com(path, robots):
    """The detailed model on gaitfix's IK legs has PlaCo's CoM (``x_placo_com_*``) to 1e-8 m."""
    import pinocchio as pin

    import gaitfix
    from gaitfix.kinematics.trajectory import joint_trajectory

    robot = robots[acceptance.robot_of(path)]
    pattern = gaitfix.read_pattern(path, robot)
    q = joint_trajectory(robot, pattern)
    data = robot.model.createData()
    placo_com = pattern.stack("x_placo_com_x", "x_placo_com_y", "x_placo_com_z")
    rows = range(0, len(pattern), 7)
    worst = max(np.linalg.norm(pin.centerOfMass(robot.model, data, q[k]) - placo_com[k]) for k in rows)
    assert worst < 1e-8, worst


@pytest.mark.parametrize("path", PATTERNS, ids=NAMES)
def test_gaitfix_report_reads_it(path, configs, tmp_path):
    """`gaitfix report` exits 0; dynamics errors in the tens of mm; the desired ZMP mostly inside the soles."""
    out = tmp_path / "report.json"
    config = configs[acceptance.robot_of(path)]
    result = CliRunner().invoke(cli, ["report", str(path), "--robot", str(config), "--json", str(out)])
    assert result.exit_code == 0, result.output
    summary = json.loads(out.read_text())
    assert 10.0 < summary["zmp_error"]["max_mm"] < 100.0
    assert 0 < summary["support"]["desired_outside"] < 0.1 * summary["samples"]


def test_zmp_moves_closed_form(biped130):
    """Standing biped130 (hull x in [−0.08, 0.14], y in [−0.14, 0.14] m), input ZMP 30 mm left of the
    hull: moved to the nearest point the excess is 0; to the rear corner it is |(0.08, 0.03)| − 0.03."""
    from robots import standing_pattern_of

    standing = standing_pattern_of(biped130, duration=0.01)
    n = len(standing)
    asked = {"zmp0_x": np.zeros(n), "zmp0_y": np.full(n, 0.17)}
    for target, excess in (((0.0, 0.14), 0.0), ((-0.08, 0.14), math.hypot(0.08, 0.03) - 0.03)):
        output = standing.with_columns(zmp_x=np.full(n, target[0]), zmp_y=np.full(n, target[1]), **asked)
        moved, outside = acceptance.zmp_moves(output, biped130)
        np.testing.assert_allclose(outside, 0.03, atol=1e-12)
        np.testing.assert_allclose(moved - outside, excess, atol=1e-12)


def test_the_acceptance_measure_passes_on_gaitfix_own_walk(biped130, tmp_path):
    """The check can pass: on the shipped 4 km/h walk (ZMP always inside) the ZMP moves at most 38 mm."""
    from robots import BIPED130, WALK_4KMH

    output, report = tmp_path / "out.csv", tmp_path / "report.json"
    result = CliRunner().invoke(cli, ["compensate", str(WALK_4KMH), "--robot", str(BIPED130), "-o", str(output),
                                      "--report", str(report)])
    assert result.exit_code == 0, result.output
    measure = acceptance.measure(WALK_4KMH, output, json.loads(report.read_text()), biped130)
    assert measure.failures() == []
    assert measure.max_outside_mm == 0.0 and 10.0 < measure.max_excess_mm < 50.0


def acceptance_cases():
    return [pytest.param(path, id=path.stem) for path in PATTERNS]


@pytest.mark.acceptance
@pytest.mark.parametrize("path", acceptance_cases())
def test_issue14_item1_acceptance(path, configs, robots, tmp_path):
    """Issue 14, item 1: ``gaitfix compensate`` (defaults) on a PlaCo walk moves the desired ZMP at most
    50 mm more than its distance to the soles' hull, at every sample; max ZMP error ≤ 1 mm; no
    friction or support violation (tests/placo_acceptance.py)."""
    name = acceptance.robot_of(path)
    output, report = tmp_path / "out.csv", tmp_path / "report.json"
    args = ["compensate", str(path), "--robot", str(configs[name]), "-o", str(output), "--report", str(report)]
    result = CliRunner().invoke(cli, args)
    if result.exit_code == 3:
        measure = acceptance.diverged(path, result.output)
    else:
        assert result.exit_code == 0, result.output
        measure = acceptance.measure(path, output, json.loads(report.read_text()), robots[name])
    assert not measure.failures(), f"{path.stem}: {'; '.join(measure.failures())}"
