"""The body frame (``robot.body_rpy``): one robot, whatever axes its URDF draws the root link with.

biped130 is redrawn with its root link's frame turned (yaw 180° as iCub's,
yaw 90°, y up, x up): the same robot, other URDF. ``init-robot`` must find
the rotation, and the config it writes must give the original's numbers
everywhere — Pinocchio frames, standard posture, generated walk, report,
compensation, MuJoCo scene — which only holds if every consumer applies it.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from robots import BIPED130_DIR, copy_biped130, turn_root_frame

import gaitfix
from gaitfix.errors import ConfigError
from gaitfix.init_robot.config_writer import write_config
from gaitfix.kinematics.standard_posture import standard_posture
from gaitfix.model import load_robot
from gaitfix.model.body_frame import BODY_LINK, body_rotation, moving_link

TURNS = {
    "yaw 180": pin.rpy.rpyToMatrix(0.0, 0.0, math.pi),
    "yaw 90": pin.rpy.rpyToMatrix(0.0, 0.0, math.pi / 2),
    "y up": pin.rpy.rpyToMatrix(math.pi / 2, 0.0, 0.0),  # the new y is the old z
    "x up": pin.rpy.rpyToMatrix(0.0, -math.pi / 2, 0.0) @ pin.rpy.rpyToMatrix(0.0, 0.0, math.pi / 2),
}
SAME = 1e-9
"""[m, rad] The turned robot's numbers equal the original's to this (rounding of the turned URDF's text)."""


@pytest.fixture(scope="module")
def original(tmp_path_factory):
    """biped130 through init-robot (the shipped config's values, body_rpy zero)."""
    folder = tmp_path_factory.mktemp("original")
    write_config(BIPED130_DIR / "biped130.urdf", folder / "robot.toml")
    return load_robot(folder / "robot.toml")


@pytest.fixture(scope="module", params=sorted(TURNS))
def turned(request, tmp_path_factory):
    """``(turn, robot)``: biped130's URDF with the root link frame turned, through init-robot."""
    folder = tmp_path_factory.mktemp("turned")
    copy_biped130(folder, turn_root_frame(TURNS[request.param]))
    guess = write_config(folder / "biped130.urdf", folder / "turned.toml")
    assert guess.warnings == ()
    return TURNS[request.param], load_robot(folder / "turned.toml")


@pytest.mark.slow
def test_the_original_has_no_body_rotation(original):
    assert original.config.body_rpy == (0.0, 0.0, 0.0)
    assert not original.model.existFrame(BODY_LINK)  # the URDF is read as it is


def test_init_robot_finds_the_body_frame(turned, original):
    """R_root_body is the turn's inverse (the body axes are the original root link's), exactly."""
    turn, robot = turned
    np.testing.assert_allclose(body_rotation(robot.config.body_rpy), turn.T, atol=1e-15)
    for side in ("left", "right"):
        got, want = robot.config.legs[side], original.config.legs[side]
        np.testing.assert_allclose(got.sole_rect, want.sole_rect, atol=1e-4)  # the written digits
        assert got.sole_link == want.sole_link
    assert robot.config.foot_spacing == pytest.approx(original.config.foot_spacing, abs=1e-4)


def test_frames_are_the_original_ones_for_the_same_body_pose(turned, original):
    """For any q, every link is where the original puts it; the root link at body · R_root_body⁻¹."""
    turn, robot = turned
    rng = np.random.default_rng(3)
    q = pin.randomConfiguration(original.model, -np.ones(original.model.nq), np.ones(original.model.nq))
    q[3:7] = pin.Quaternion(pin.exp3(rng.normal(size=3))).coeffs()
    data, reference = robot.model.createData(), original.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    pin.framesForwardKinematics(original.model, reference, q)
    body = pin.XYZQUATToSE3(q[:7])
    pelvis = data.oMf[robot.model.getFrameId("pelvis", pin.FrameType.BODY)]
    assert pelvis.isApprox(body * pin.SE3(turn, np.zeros(3)), 1e-12)
    for frame in original.model.frames[1:]:
        if frame.type == pin.FrameType.BODY and frame.name != "pelvis":
            placement = data.oMf[robot.model.getFrameId(frame.name, pin.FrameType.BODY)]
            assert placement.isApprox(reference.oMf[original.model.getFrameId(frame.name)], SAME), frame.name
    for side in ("left", "right"):
        assert data.oMf[robot.legs[side].sole_frame].isApprox(reference.oMf[original.legs[side].sole_frame], 1e-6)
    assert robot.mass == pytest.approx(original.mass, rel=1e-12)
    np.testing.assert_allclose(pin.centerOfMass(robot.model, data, q), pin.centerOfMass(original.model, reference, q),
                               atol=SAME)


@pytest.mark.slow
def test_walk_report_and_compensation_are_the_original_ones(turned, original):
    """Same standard posture, generated walk, report and compensated pattern (1e-6: sole_rpy's 5 digits)."""
    _, robot = turned
    np.testing.assert_allclose(standard_posture(robot).q, standard_posture(original).q, atol=1e-6)
    walks = [gaitfix.generate_walk(r, speed_kmh=2.0, steps=4) for r in (robot, original)]
    for name in walks[1].columns:
        np.testing.assert_allclose(walks[0].columns[name], walks[1].columns[name], atol=1e-6, err_msg=name)
    reports = [gaitfix.report(walks[1], r).summary for r in (robot, original)]
    for key in ("max_mm", "rms_mm"):
        assert reports[0]["zmp_error"][key] == pytest.approx(reports[1]["zmp_error"][key], abs=1e-3)
    outputs = [gaitfix.compensate(walks[1], r) for r in (robot, original)]
    for name in ("zmp_x", "zmp_y", "body_x", "body_y", "body_z", "body_roll", "body_pitch"):
        np.testing.assert_allclose(outputs[0].pattern.columns[name], outputs[1].pattern.columns[name], atol=1e-6,
                                   err_msg=name)
    finals = [o.output.summary["zmp_error"] for o in outputs]
    assert finals[0]["max_mm"] == pytest.approx(finals[1]["max_mm"], abs=1e-3)
    assert finals[1]["max_mm"] < 1.0


@pytest.mark.slow
def test_the_mujoco_scene_is_the_original_one(turned, original):
    """The free joint sits on the body frame: the same qpos puts the soles where the original does."""
    mujoco = pytest.importorskip("mujoco")
    from gaitfix.replay.scene import build_scene
    from gaitfix.replay.settings import replay_settings

    _, robot = turned
    scenes = [build_scene(r, replay_settings(r)) for r in (robot, original)]
    assert mujoco.mj_id2name(scenes[0].model, mujoco.mjtObj.mjOBJ_BODY, scenes[0].root_body) == BODY_LINK
    q = standard_posture(original).q
    sites = []
    for scene in scenes:
        data = mujoco.MjData(scene.model)
        data.qpos[:] = scene.qpos(q)
        mujoco.mj_kinematics(scene.model, data)
        sites.append(np.array([data.site_xpos[scene.sole_sites[s]] for s in ("left", "right")]))
        assert scene.model.body_mass.sum() == pytest.approx(original.mass, rel=1e-9)
    np.testing.assert_allclose(sites[0], sites[1], atol=1e-6)
    np.testing.assert_allclose(sites[1], [standard_posture(original).feet[s] for s in ("left", "right")], atol=1e-9)


@pytest.mark.slow
def test_a_replay_is_the_original_one(tmp_path, original):
    """MuJoCo's dynamics too: the compensated walk replayed on biped130 drawn x backward measures what it
    measures on the original, to 0.01 mm (the contacts amplify the last bits of the turned URDF's text:
    0.005 mm on the median, 0.001 mm on the max; a wrong body frame would fall or be centimetres off)."""
    pytest.importorskip("mujoco")
    from gaitfix.compensation.pipeline import output_pattern
    from gaitfix.replay import replay

    copy_biped130(tmp_path, turn_root_frame(TURNS["yaw 180"]))
    robot = load_robot(write_config(tmp_path / "biped130.urdf", tmp_path / "turned.toml").robot.config)
    walk = gaitfix.generate_walk(original, speed_kmh=2.0, steps=2)
    pattern = output_pattern(gaitfix.compensate(walk, original), original, joints=False)
    summaries = [replay(pattern, r).summary for r in (robot, original)]
    assert not summaries[1]["fell"]
    for key in ("median_mm", "rms_mm", "max_mm"):
        assert summaries[0]["zmp_tracking"][key] == pytest.approx(summaries[1]["zmp_tracking"][key], abs=0.01)
    assert summaries[0]["slip"]["max_mm"] == pytest.approx(summaries[1]["slip"]["max_mm"], abs=0.01)


def test_a_floating_root_in_the_urdf_carries_the_body_frame(tmp_path):
    """The body link goes between the URDF's floating joint and its child: still one free-flyer."""
    import xml.etree.ElementTree as ET

    def floating_and_turned(tree):
        turn_root_frame(TURNS["yaw 180"])(tree)
        root = tree.getroot()
        ET.SubElement(root, "link", name="world")
        joint = ET.SubElement(root, "joint", name="float", type="floating")
        ET.SubElement(joint, "parent", link="world")
        ET.SubElement(joint, "child", link="pelvis")

    copy_biped130(tmp_path, floating_and_turned)
    assert moving_link(ET.parse(tmp_path / "biped130.urdf").getroot()) == "pelvis"
    robot = load_robot(write_config(tmp_path / "biped130.urdf", tmp_path / "robot.toml").robot.config)
    assert robot.config.root_joint == "urdf"
    assert sum(j.shortname() == "JointModelFreeFlyer" for j in robot.model.joints) == 1
    np.testing.assert_allclose(body_rotation(robot.config.body_rpy), TURNS["yaw 180"].T, atol=1e-15)
    assert robot.config.foot_spacing == pytest.approx(0.16, abs=1e-4)


def test_a_bad_body_rpy_names_the_key(tmp_path):
    from robots import BIPED130

    text = BIPED130.read_text().replace('root_joint = "free-flyer"', 'root_joint = "free-flyer"\nbody_rpy = [0, 0]')
    config = copy_biped130(tmp_path, config_text=text)
    with pytest.raises(ConfigError) as info:
        load_robot(config)
    assert info.value.key == "robot.body_rpy"
