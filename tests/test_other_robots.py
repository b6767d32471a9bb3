"""gaitfix on published humanoid URDFs: PAL Talos and Unitree G1 from example-robot-data.

The configs are written at test time (the URDFs live in the venv, so no path
in them is portable) exactly per robot-config.md. Between them they cover:

- Talos: absolute ``urdf`` path, no ``[standard]`` (defaults: 92 % of the
  straight-leg height, the hips' spacing), knee named on the left leg and
  found from the chain on the right; the URDF's own ``left_sole_link`` /
  ``right_sole_link`` frames (no offset); the sole rectangle is the foot
  collision box of ``talos_reduced_box.urdf`` (0.21 x 0.13 m, centred under
  the ankle).
- G1: ``package://`` URDF resolved through ``package_dirs``, legs ordered
  hip pitch–roll–yaw (so the first joint is not a yaw joint), both knees found
  from the chain, sole 35 mm below ``*_ankle_roll_link`` (the four contact
  spheres of radius 5 mm at z = -0.03), explicit ``[standard]`` and
  ``[posture]``.

The whole file skips when example-robot-data is not installed.
"""

from __future__ import annotations

import importlib.metadata
import json
import math
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from robots import moved_pattern, standing_pattern_of

from gaitfix.kinematics.standard_posture import standard_posture

pytestmark = pytest.mark.slow  # Talos and G1: large models, MuJoCo replays

SPEED_KMH = 1.5
STEPS = 6
GRAVITY = 9.81
ROTATION = math.radians(30.0)

TALOS_URDF = "talos_data/robots/talos_reduced.urdf"
TALOS_BOX_URDF = "talos_data/robots/talos_reduced_box.urdf"
G1_URDF = "g1_description/urdf/g1_29dof_rev_1_0.urdf"


# -- finding example-robot-data ------------------------------------------------
def example_robot_data_dir() -> Path | None:
    """The ``.../share/example-robot-data/robots`` folder of the installed package, or None.

    The cmeel wheel installs it under ``<site-packages>/cmeel.prefix/share``;
    the distribution's file list finds it wherever that is. Fallbacks: the
    same relative folder on ``sys.path``, then a ROS/robotpkg install.
    """
    marker = f"example-robot-data/robots/{TALOS_URDF}"
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        dist = None
    if dist is not None:
        for file in dist.files or ():
            if str(file).replace("\\", "/").endswith(marker):
                urdf = Path(dist.locate_file(file))
                if urdf.is_file():
                    return urdf.parents[2]
    candidates = [Path(p) / "cmeel.prefix" / "share" / "example-robot-data" / "robots" for p in sys.path if p]
    candidates += [Path("/opt/openrobots/share/example-robot-data/robots")]
    return next((c for c in candidates if (c / TALOS_URDF).is_file() and (c / G1_URDF).is_file()), None)


@pytest.fixture(scope="session")
def robots_dir() -> Path:
    found = example_robot_data_dir()
    if found is None or not (found / G1_URDF).is_file():
        pytest.skip("example-robot-data is not installed (pip install example-robot-data): no Talos/G1 URDFs")
    return found


def _toml_string(value) -> str:
    """A TOML basic string (JSON string escapes are valid TOML)."""
    return json.dumps(str(value))


# -- the configs ---------------------------------------------------------------
TALOS_SOLE_RECT = (-0.105, 0.105, -0.065, 0.065)
G1_SOLE_OFFSET_Z = -0.035
G1_SOLE_RECT = (-0.05, 0.12, -0.025, 0.025)
G1_BODY_HEIGHT = 0.72
G1_FOOT_SPACING = 0.237


def talos_toml(robots: Path) -> str:
    share = robots.parents[1]  # package://example-robot-data/robots/... resolves from here
    return f"""\
# PAL Robotics Talos (example-robot-data talos_reduced.urdf). No [standard]: defaults apply.
[robot]
name = "talos"
urdf = {_toml_string(robots / TALOS_URDF)}
package_dirs = [{_toml_string(share)}]
root_joint = "free-flyer"

[legs.left]
joints = ["leg_left_1_joint", "leg_left_2_joint", "leg_left_3_joint", "leg_left_4_joint", "leg_left_5_joint", "leg_left_6_joint"]
knee = "leg_left_4_joint"
sole_link = "left_sole_link"            # the URDF's sole frame, 0.107 m below the ankle
sole_rect = [-0.105, 0.105, -0.065, 0.065]   # collision box 0.21 x 0.13 m of talos_reduced_box.urdf

[legs.right]
joints = ["leg_right_1_joint", "leg_right_2_joint", "leg_right_3_joint", "leg_right_4_joint", "leg_right_5_joint", "leg_right_6_joint"]
sole_link = "right_sole_link"           # knee: found from the chain
sole_rect = [-0.105, 0.105, -0.065, 0.065]

[contact]
friction = 0.8
"""


def g1_toml(robots: Path) -> str:
    share = robots.parents[1]
    return f"""\
# Unitree G1 29-DoF (example-robot-data g1_29dof_rev_1_0.urdf). Knees found from the chain.
[robot]
urdf = "package://example-robot-data/robots/{G1_URDF}"
package_dirs = [{_toml_string(share)}]

[legs.left]
joints = ["left_hip_pitch_joint", "left_hip_roll_joint", "left_hip_yaw_joint", "left_knee_joint", "left_ankle_pitch_joint", "left_ankle_roll_joint"]
sole_link = "left_ankle_roll_link"
sole_offset = [0.0, 0.0, -0.035]          # contact spheres r = 5 mm at z = -0.03
sole_rpy = [0.0, 0.0, 0.0]
sole_rect = [-0.05, 0.12, -0.025, 0.025]  # sphere centres x -0.05 / 0.12, y +-0.025 (heel) / +-0.03 (toe)

[legs.right]
joints = ["right_hip_pitch_joint", "right_hip_roll_joint", "right_hip_yaw_joint", "right_knee_joint", "right_ankle_pitch_joint", "right_ankle_roll_joint"]
sole_link = "right_ankle_roll_link"
sole_offset = [0.0, 0.0, -0.035]
sole_rect = [-0.05, 0.12, -0.025, 0.025]

[posture]
left_shoulder_roll_joint = 0.2
right_shoulder_roll_joint = -0.2
left_elbow_joint = 0.3
right_elbow_joint = 0.3

[standard]
body_height = 0.72
foot_spacing = 0.237    # the ankles' spacing at q = 0 (the hip pitch joints are only 0.129 m apart)
"""


ROBOTS = {
    # name: (config text, URDF, knee per side, expected foot spacing [m] or None: the hips')
    "talos": (talos_toml, TALOS_URDF, {"left": "leg_left_4_joint", "right": "leg_right_4_joint"}, None),
    "g1": (g1_toml, G1_URDF, {"left": "left_knee_joint", "right": "right_knee_joint"}, G1_FOOT_SPACING),
}


class Case:
    """One robot with its config, walk and report, computed once per module."""

    def __init__(self, name: str, robots: Path, folder: Path):
        import gaitfix

        make_toml, urdf, self.knees, self.spacing = ROBOTS[name]
        self.name, self.urdf = name, robots / urdf
        self.config_path = folder / f"{name}.toml"
        self.config_path.write_text(make_toml(robots))
        self.robot = gaitfix.load_robot(self.config_path)
        self.pattern = gaitfix.generate_walk(self.robot, speed_kmh=SPEED_KMH, steps=STEPS)
        self.report = gaitfix.report(self.pattern, self.robot)


@pytest.fixture(scope="module", params=sorted(ROBOTS))
def case(request, robots_dir, tmp_path_factory) -> Case:
    return Case(request.param, robots_dir, tmp_path_factory.mktemp(request.param))


def _urdf_masses(urdf: Path) -> float:
    return sum(float(m.get("value")) for m in ET.parse(urdf).getroot().iter("mass"))


# -- the configs match the URDFs' geometry ----------------------------------------
def test_talos_sole_rect_is_the_urdf_collision_box(robots_dir):
    """The sole rectangle is the foot collision box of talos_reduced_box.urdf, its bottom at the sole frame."""
    root = ET.parse(robots_dir / TALOS_BOX_URDF).getroot()
    for side in ("left", "right"):
        link = root.find(f"link[@name='leg_{side}_6_link']")
        boxes = [c for c in link.iter("collision") if c.find("geometry/box") is not None]
        assert len(boxes) == 1
        size = np.array(boxes[0].find("geometry/box").get("size").split(), float)
        centre = np.array(boxes[0].find("origin").get("xyz").split(), float)
        rect = (centre[0] - size[0] / 2, centre[0] + size[0] / 2, centre[1] - size[1] / 2, centre[1] + size[1] / 2)
        np.testing.assert_allclose(rect, TALOS_SOLE_RECT, atol=1e-12)
        sole_joint = root.find(f"joint[@name='leg_{side}_sole_fix_joint']")
        sole_z = float(sole_joint.find("origin").get("xyz").split()[2])
        # The box's bottom (-0.110) lies 3 mm below the URDF's sole frame (-0.107, also the collision mesh's bottom).
        assert (centre[2] - size[2] / 2) - sole_z == pytest.approx(-0.003, abs=1e-9)


def test_g1_sole_matches_the_contact_spheres(robots_dir):
    """The sole plane touches the bottom of G1's four foot spheres; the rectangle lies within their hull."""
    root = ET.parse(robots_dir / G1_URDF).getroot()
    for side in ("left", "right"):
        link = root.find(f"link[@name='{side}_ankle_roll_link']")
        spheres = [(np.array(c.find("origin").get("xyz").split(), float), float(c.find("geometry/sphere").get("radius")))
                   for c in link.iter("collision")]
        assert len(spheres) == 4
        for centre, radius in spheres:
            assert centre[2] - radius == pytest.approx(G1_SOLE_OFFSET_Z, abs=1e-12)
        xs = [c[0] for c, _ in spheres]
        assert (min(xs), max(xs)) == pytest.approx(G1_SOLE_RECT[:2], abs=1e-12)
        heel = [abs(c[1]) for c, _ in spheres if c[0] == min(xs)]
        assert min(heel) == pytest.approx(G1_SOLE_RECT[3], abs=1e-12)  # the narrower (heel) pair bounds y
        assert all(abs(c[1]) >= G1_SOLE_RECT[3] - 1e-12 for c, _ in spheres)


def test_package_dirs_resolve_every_mesh(case):
    """package_dirs point where every package:// mesh URI of the URDF resolves."""
    from gaitfix.model.config import resolve_package_uri

    uris = {m.get("filename") for m in ET.parse(case.urdf).getroot().iter("mesh")}
    assert uris and all(u.startswith("package://") for u in uris)
    for uri in sorted(uris):
        assert resolve_package_uri(uri, case.robot.config.package_dirs, str(case.config_path)).is_file()


# -- model -------------------------------------------------------------------------
def test_model_has_exactly_one_free_flyer(case):
    model = case.robot.model
    kinds = [model.joints[j].shortname() for j in range(1, model.njoints)]
    assert kinds[0] == "JointModelFreeFlyer"
    assert kinds.count("JointModelFreeFlyer") == 1
    assert all(k != "JointModelPlanar" for k in kinds)
    assert model.nq == 7 + len(case.robot.actuated_joints) and model.nv == 6 + len(case.robot.actuated_joints)
    assert case.robot.mass == pytest.approx(_urdf_masses(case.urdf), rel=1e-12)


def test_knee_is_named_or_found(case):
    for side, leg in case.robot.legs.items():
        assert leg.knee == case.knees[side]
        assert leg.joint_names[leg.knee_index] == leg.knee
    named = {side: leg.knee for side, leg in case.robot.config.legs.items()}
    assert None in named.values()  # at least one knee was found from the chain, not named


def test_standard_posture_soles_flat_at_spacing_knees_bent(case):
    robot, standard = case.robot, standard_posture(case.robot)
    model, data = robot.model, robot.model.createData()
    pin.forwardKinematics(model, data, standard.q)
    pin.updateFramePlacements(model, data)
    root = data.oMi[1]
    np.testing.assert_allclose(root.rotation, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(root.translation, standard.body_position, atol=1e-12)
    if case.spacing is None:  # the defaults: hips' spacing, 92 % of the straight-leg height
        hips = {side: robot.hip_position(side) for side in robot.legs}
        spacing = hips["left"][1] - hips["right"][1]
        assert standard.body_position[2] == pytest.approx(0.92 * robot.straight_leg_height, abs=1e-12)
    else:
        spacing = case.spacing
        assert standard.body_position[2] == pytest.approx(G1_BODY_HEIGHT, abs=1e-12)
    soles = {side: data.oMf[leg.sole_frame] for side, leg in robot.legs.items()}
    for side, sole in soles.items():
        np.testing.assert_allclose(sole.rotation, np.eye(3), atol=1e-8)  # flat
        assert abs(sole.translation[2]) < 1e-8  # on the ground
        np.testing.assert_allclose(sole.translation, standard.feet[side], atol=1e-8)
        leg = robot.legs[side]
        knee = standard.q[leg.idx_q[leg.knee_index]]
        assert knee * standard.knee_sign[side] > 0.3, f"{side} knee {knee:.3f} rad is not bent"
        lower, upper = (lim[leg.idx_q] for lim in (model.lowerPositionLimit, model.upperPositionLimit))
        assert np.all((standard.q[leg.idx_q] >= lower) & (standard.q[leg.idx_q] <= upper))
    assert soles["left"].translation[1] - soles["right"].translation[1] == pytest.approx(spacing, abs=1e-8)
    assert soles["left"].translation[0] == pytest.approx(soles["right"].translation[0], abs=1e-8)


# -- the walk ------------------------------------------------------------------------
def test_walk_is_generated(case):
    pattern = case.pattern
    assert len(pattern) > 2 * STEPS
    left, right = pattern.foot("left"), pattern.foot("right")
    assert left.position[-1, 0] - left.position[0, 0] > 0.1  # it walks forward
    assert left.position[-1, 0] == pytest.approx(right.position[-1, 0], abs=1e-12)  # and ends feet together
    swings = np.sum(np.diff(left.contact.astype(int)) == -1) + np.sum(np.diff(right.contact.astype(int)) == -1)
    assert swings == STEPS


def test_ik_round_trip_over_the_walk(case):
    """FK of the IK solution puts both soles on the pattern's foot poses (1e-8)."""
    from references import poses_to_se3

    robot, pattern, q = case.robot, case.pattern, case.report.dynamics.q
    model, data = robot.model, robot.model.createData()
    feet = {side: poses_to_se3(pattern.foot(side).position, pattern.foot(side).rpy) for side in robot.legs}
    bodies = poses_to_se3(pattern.body_position, pattern.body_rpy)
    worst = 0.0
    for k in range(len(pattern)):
        pin.framesForwardKinematics(model, data, q[k])
        assert data.oMi[1].isApprox(bodies[k], 1e-12)
        for side, leg in robot.legs.items():
            error = pin.log6(data.oMf[leg.sole_frame].actInv(feet[side][k])).vector
            worst = max(worst, float(np.max(np.abs(error))))
    assert worst < 1e-8, worst


def test_standing_still_has_no_dynamics_error(case):
    from gaitfix import evaluate

    dynamics = evaluate(case.robot, standing_pattern_of(case.robot, duration=0.2))
    np.testing.assert_allclose(dynamics.force[:, 2], case.robot.mass * GRAVITY, rtol=1e-12)
    np.testing.assert_allclose(dynamics.force[:, :2], 0.0, atol=1e-9)
    assert np.max(np.linalg.norm(dynamics.zmp_error, axis=1)) < 1e-6


def test_report_of_the_walk(case):
    summary = case.report.summary
    error = summary["zmp_error"]
    assert math.isfinite(error["max_mm"]) and math.isfinite(error["rms_mm"])
    assert 0.0 < error["rms_mm"] <= error["max_mm"]
    assert summary["considered_samples"] == len(case.pattern)
    assert summary["support"]["desired_outside"] == 0
    assert summary["support"]["min_margin_mm"] > 0
    assert summary["flight"]["samples"] == 0
    assert summary["joint_limits"]["position_violations"] == 0
    assert summary["friction"]["violations"] == 0


def test_zmp_error_is_rotation_invariant(case):
    import gaitfix

    rotated = gaitfix.report(moved_pattern(case.pattern, ROTATION), case.robot)
    before, after = case.report.dynamics.zmp_error, rotated.dynamics.zmp_error
    np.testing.assert_allclose(np.linalg.norm(after, axis=1), np.linalg.norm(before, axis=1), rtol=0, atol=1e-6)
    c, s = math.cos(ROTATION), math.sin(ROTATION)
    np.testing.assert_allclose(after, before @ np.array([[c, s], [-s, c]]), rtol=0, atol=1e-6)  # the vector turns too
    for key in ("max_mm", "rms_mm"):
        assert rotated.summary["zmp_error"][key] == pytest.approx(case.report.summary["zmp_error"][key], abs=1e-3)
    assert rotated.summary["support"]["desired_outside"] == 0


def test_cli_generate_and_report(case, tmp_path):
    """`gaitfix generate walk` writes the API's walk bit for bit; `gaitfix report` on it exits 0."""
    from click.testing import CliRunner

    import gaitfix
    from gaitfix.cli import cli

    runner, config = CliRunner(), str(case.config_path)
    pattern_path = tmp_path / f"{case.name}_walk.csv"
    args = ["generate", "walk", "--robot", config, "--speed", str(SPEED_KMH), "--steps", str(STEPS), "-o", str(pattern_path)]
    result = runner.invoke(cli, args)
    assert result.exit_code == 0, result.output
    written = gaitfix.read_pattern(pattern_path)
    assert list(written.columns) == list(case.pattern.columns)
    for name, values in case.pattern.columns.items():
        assert written.columns[name].tobytes() == values.tobytes(), name

    out = tmp_path / "report.json"
    result = runner.invoke(cli, ["report", str(pattern_path), "--robot", config, "--json", str(out)])
    assert result.exit_code == 0, result.output
    summary = json.loads(out.read_text())
    assert summary["robot"] == case.robot.name
    assert summary["pattern"] == pattern_path.name
    assert summary["zmp_error"] == case.report.summary["zmp_error"]
    assert summary["support"]["desired_outside"] == 0


def test_reach_check_uses_a_hip_centre_fixed_in_the_body(case):
    """G1's hip is pitch-roll-yaw: the yaw joint sits mid-thigh, yet 0.25 m steps are reachable."""
    import gaitfix
    from gaitfix.kinematics.trajectory import joint_trajectory

    if case.name != "g1":
        pytest.skip("the pitch-roll-yaw hip is G1's")
    pattern = gaitfix.generate_walk(case.robot, speed_kmh=3.0, steps=8, step_time=0.3)
    joint_trajectory(case.robot, pattern)  # every sample reachable by IK


@pytest.mark.parametrize("refine", [False, True], ids=["ff3+fb", "refine"])
def test_compensation_reaches_the_targets(case, refine):
    """Issue 3's targets on real published humanoids: FF-3 + FB, and with --refine."""
    from gaitfix.compensation.pipeline import compensate

    result = compensate(case.pattern, case.robot, refine=refine)  # knee + FF-3 + FB (+ refine)
    out = result.output.summary
    input_rms = case.report.summary["zmp_error"]["rms_mm"]
    assert out["zmp_error"]["max_mm"] <= (2.0 if refine else 10.0)
    assert out["zmp_error"]["rms_mm"] <= (0.5 if refine else 2.0)
    assert out["zmp_shift"]["rms_mm"] <= (0.25 if refine else 1.0) * input_rms
    assert out["friction"]["violations"] == 0
    assert out["support"]["desired_outside"] == 0 and out["support"]["real_outside"] == 0


def test_replay_in_mujoco_walks_and_compensation_tracks_better(case):
    """Issue 5 on published humanoids: the scene builds from their URDF, the compensated walk stays up and
    does not slip in the default (open-loop) setup, and its measured CoP is closer to its desired ZMP."""
    from gaitfix.compensation.pipeline import compensate, output_pattern
    from gaitfix.replay import replay

    compensated = output_pattern(compensate(case.pattern, case.robot), case.robot, joints=False)
    summaries = {name: replay(pattern, case.robot).summary
                 for name, pattern in (("raw", case.pattern), ("compensated", compensated))}
    for name, summary in summaries.items():
        print(f"{case.name} {name}: fell {summary['fell']}, ZMP RMS {summary['zmp_tracking']['rms_mm']:.1f} mm, "
              f"slip {summary['slip']['max_mm']:.2f} mm, {summary['realtime_factor']:.1f}x real time")
    good, raw = summaries["compensated"], summaries["raw"]
    assert not good["fell"] and good["slip"]["max_mm"] < 5.0
    assert good["zmp_tracking"]["rms_mm"] < 0.5 * raw["zmp_tracking"]["rms_mm"]


def test_a_talos_walk_longer_than_10_m_is_generated_and_compensated(robots_dir, tmp_path):
    """60 straight steps at 1.5 km/h (issue 14: once exit 2 at zmp_x = 10.004 m, "millimetres?"): generated,
    compensated (window by window) to within a millimetre, its ZMP 12 m ahead."""
    from click.testing import CliRunner

    import gaitfix
    from gaitfix.cli import cli

    config = tmp_path / "talos.toml"
    config.write_text(talos_toml(robots_dir))
    walk, out = tmp_path / "talos_60.csv", tmp_path / "out.csv"
    runner = CliRunner()
    result = runner.invoke(cli, ["generate", "walk", "--robot", str(config), "--speed", "1.5", "--steps", "60",
                                 "-o", str(walk)])
    assert result.exit_code == 0, result.output
    assert gaitfix.read_pattern(walk).columns["zmp_x"].max() > 12.0
    result = runner.invoke(cli, ["compensate", str(walk), "--robot", str(config), "-o", str(out),
                                 "--report", str(tmp_path / "report.json")])
    assert result.exit_code == 0, result.output
    summary = json.loads((tmp_path / "report.json").read_text())["output"]
    assert summary["zmp_error"]["max_mm"] < 1.0 and summary["support"]["desired_outside"] == 0
