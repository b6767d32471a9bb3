"""MuJoCo replay: the scene matches Pinocchio, the measurements are calibrated, falls are caught, the CLI."""

from __future__ import annotations

import json
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import pytest
from click.testing import CliRunner
from robots import BIPED130, WALK_4KMH, standing_pattern_of

from gaitfix.cli import cli
from gaitfix.dynamics.centroidal import GRAVITY
from gaitfix.dynamics.joint_torques import contact_flags, joint_torques
from gaitfix.errors import InputError
from gaitfix.io import write_pattern
from gaitfix.io.schema import validate
from gaitfix.kinematics.standard_posture import standard_posture
from gaitfix.kinematics.trajectory import joint_trajectory
from gaitfix.replay import replay, replay_settings
from gaitfix.replay.checks import Check, failures, parse_checks
from gaitfix.replay.contact import ContactLog, contact_forces_reference
from gaitfix.replay.scene import build_scene, mj_to_pin_quaternion, pin_to_mj_quaternion
from gaitfix.replay.simulate import _place_on_ground, actuator_targets, in_actuator_order

pytestmark = pytest.mark.slow  # MuJoCo simulations and a video


def smootherstep(u: np.ndarray) -> np.ndarray:
    """0 → 1 with zero velocity and acceleration at both ends."""
    u = np.clip(u, 0.0, 1.0)
    return u**3 * (10.0 - 15.0 * u + 6.0 * u * u)


def sway_pattern(robot, amplitude=0.02, frequency=0.3, duration=5.0, ramp=1.0):
    """Standing, the body swaying sideways ±amplitude [m] at frequency [Hz], faded in and out over ramp [s]."""
    base = standing_pattern_of(robot, duration)
    t = base.t
    fade = smootherstep(np.minimum(t, t[-1] - t) / ramp)
    shift = amplitude * np.sin(2 * np.pi * frequency * t) * fade
    return base.with_columns(body_y=base.columns["body_y"] + shift, zmp_y=base.columns["zmp_y"] + shift)


def falling_pattern(robot, push=0.15, duration=3.0):
    """Standing, the body pushed forward by push [m] over 1.5 s: the CoM ends beyond the toes (14 cm)."""
    base = standing_pattern_of(robot, duration)
    return base.with_columns(body_x=base.columns["body_x"] + push * smootherstep(base.t / 1.5))


@pytest.fixture(scope="module")
def scene(biped130):
    return build_scene(biped130, replay_settings(biped130))


# -- conventions -----------------------------------------------------------------
def test_quaternion_orders():
    rotation = pin.rpy.rpyToMatrix(np.array([0.3, -0.2, 1.1]))
    xyzw = pin.Quaternion(rotation).coeffs()
    wxyz = pin_to_mj_quaternion(xyzw)
    assert wxyz[0] == xyzw[3] and np.array_equal(wxyz[1:], xyzw[:3])
    matrix = np.zeros(9)
    mujoco.mju_quat2Mat(matrix, wxyz)
    np.testing.assert_allclose(matrix.reshape(3, 3), rotation, atol=1e-12)
    np.testing.assert_array_equal(mj_to_pin_quaternion(wxyz), xyzw)


def test_sole_frames_match_pinocchio_for_random_configurations(biped130, scene):
    """Joints matched by name and the free-flyer quaternion reordered: sole sites = Pinocchio's sole frames."""
    model, data = scene.model, mujoco.MjData(scene.model)
    pdata = biped130.model.createData()
    rng = np.random.default_rng(7)
    nq = biped130.model.nq
    assert list(scene.qpos_index) != sorted(scene.qpos_index)  # the orders differ: name matching matters
    for _ in range(20):
        q = pin.randomConfiguration(biped130.model, -np.ones(nq), np.ones(nq))
        q[:3] = rng.uniform(-1, 1, 3)
        data.qpos[:] = scene.qpos(q)
        mujoco.mj_kinematics(model, data)
        pin.framesForwardKinematics(biped130.model, pdata, q)
        for side, leg in biped130.legs.items():
            site = scene.sole_sites[side]
            np.testing.assert_allclose(data.site_xpos[site], pdata.oMf[leg.sole_frame].translation, atol=1e-6)
            np.testing.assert_allclose(data.site_xmat[site].reshape(3, 3), pdata.oMf[leg.sole_frame].rotation,
                                       atol=1e-9)


def test_inertia_matches_pinocchio(biped130, scene):
    """Same mass, CoM and joint-space inertia (armature aside): the URDF inertials arrive intact."""
    model, data = scene.model, mujoco.MjData(scene.model)
    q = pin.randomConfiguration(biped130.model, -np.ones(biped130.model.nq), np.ones(biped130.model.nq))
    data.qpos[:] = scene.qpos(q)
    mujoco.mj_forward(model, data)
    assert model.body_subtreemass[scene.root_body] == pytest.approx(biped130.mass, rel=1e-12)
    pdata = biped130.model.createData()
    np.testing.assert_allclose(data.subtree_com[scene.root_body], pin.centerOfMass(biped130.model, pdata, q),
                               atol=1e-12)
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full)
    full -= np.diag(model.dof_armature)
    crba = pin.crba(biped130.model, pdata, q)
    crba = np.triu(crba) + np.triu(crba, 1).T
    mj_dofs = scene.qpos_index - 1  # after the free joint, one dof per hinge, qpos = dof + 1
    pin_dofs = np.array([biped130.model.idx_vs[biped130.model.getJointId(n)] for n in scene.joint_names])
    np.testing.assert_allclose(full[np.ix_(mj_dofs, mj_dofs)], crba[np.ix_(pin_dofs, pin_dofs)], atol=1e-12)


@pytest.mark.parametrize("name", ["talos", "g1"])
def test_scene_of_published_urdfs_with_package_meshes(name, tmp_path):
    """Talos and G1 (example-robot-data, package:// meshes): their geoms are dropped, soles match Pinocchio."""
    try:
        from test_other_robots import ROBOTS, example_robot_data_dir
    except ImportError:
        pytest.skip("tests/test_other_robots.py's configs are not available")
    robots = example_robot_data_dir()
    if robots is None:
        pytest.skip("example-robot-data is not installed")
    from gaitfix.model import load_robot

    config = tmp_path / f"{name}.toml"
    config.write_text(ROBOTS[name][0](robots))
    robot = load_robot(config)
    scene = build_scene(robot, replay_settings(robot))
    model, data = scene.model, mujoco.MjData(scene.model)
    assert model.ngeom == 3 and model.nu == len(robot.actuated_joints)
    assert model.body_subtreemass[scene.root_body] == pytest.approx(robot.mass)
    q = pin.randomConfiguration(robot.model, -np.ones(robot.model.nq), np.ones(robot.model.nq))
    data.qpos[:] = scene.qpos(q)
    mujoco.mj_kinematics(model, data)
    pdata = robot.model.createData()
    pin.framesForwardKinematics(robot.model, pdata, q)
    for side, leg in robot.legs.items():
        np.testing.assert_allclose(data.site_xpos[scene.sole_sites[side]], pdata.oMf[leg.sole_frame].translation,
                                   atol=1e-6)


def test_scene_has_only_the_soles_and_the_ground(scene):
    geoms = {scene.model.geom(g).name for g in range(scene.model.ngeom)}
    assert geoms == {"gaitfix_ground", "gaitfix_left_sole", "gaitfix_right_sole"}
    assert scene.model.nu == len(scene.joint_names)


def test_contact_log_equals_mj_contact_force(biped130, scene, standing_pattern):
    model, data = scene.model, mujoco.MjData(scene.model)
    data.qpos[:] = scene.qpos(joint_trajectory(biped130, standing_pattern)[0])
    data.ctrl[:] = actuator_targets(scene, joint_trajectory(biped130, standing_pattern))[0]
    data.qpos[2] += 0.0005
    log = ContactLog(scene, 1)
    for _ in range(200):
        mujoco.mj_step(model, data)
    log.record(0, data)
    force, moment, foot_fz = log.evaluate()
    reference, positions = contact_forces_reference(scene, data)
    assert len(reference) == 8  # four corners per sole
    np.testing.assert_allclose(force[0], reference.sum(axis=0), atol=1e-9)
    np.testing.assert_allclose(moment[0], reference[:, 2] @ positions[:, :2], atol=1e-9)
    assert foot_fz[0].sum() == pytest.approx(reference[:, 2].sum())


# -- calibration -----------------------------------------------------------------
def test_standing_still_for_5_s(biped130):
    """No fall, no slip; CoP on the CoM projection within 2 mm; contact forces sum to m g within 1 %."""
    pattern = standing_pattern_of(biped130, 5.0)
    result = replay(pattern, biped130)
    summary, measured = result.summary, result.replay
    assert not summary["fell"] and summary["t_fall_s"] is None
    assert summary["slip"]["max_mm"] < 0.1
    com = standard_posture(biped130).com[:2]
    assert np.max(np.linalg.norm(measured.zmp - com, axis=1)) < 0.002
    np.testing.assert_allclose(measured.force[:, 2], biped130.mass * GRAVITY, rtol=0.01)
    assert np.max(np.abs(measured.force[:, :2])) < 0.01 * biped130.mass * GRAVITY


def test_slow_sway_measures_the_detailed_model_zmp(biped130):
    """±2 cm sideways at 0.3 Hz: measured CoP = detailed-model ZMP (pattern.zmp + zmp_error) within a few mm."""
    result = replay(sway_pattern(biped130), biped130)
    summary = result.summary
    assert not summary["fell"] and summary["slip"]["max_mm"] < 0.5
    error = np.linalg.norm(result.replay.zmp - result.model_zmp, axis=1)
    assert np.median(error) < 0.001 and np.max(error) < 0.004
    assert summary["model_zmp_tracking"]["rms_mm"] < 2.0
    # the ZMP really moves (the body's acceleration puts it ahead of the CoM): it is no standing test
    assert np.ptp(result.replay.zmp[:, 1]) > 0.04


def test_feedforward_torques_are_the_servo_torques_of_standing(biped130, scene, standing_pattern):
    """Symmetric standing: the detailed model's joint torques = what the servos settle to in MuJoCo."""
    q = joint_trajectory(biped130, standing_pattern)
    tau = joint_torques(biped130, q, contact_flags(standing_pattern), standing_pattern.dt)
    np.testing.assert_allclose(tau[:, :6], 0.0)
    joints = [biped130.model.idx_vs[biped130.model.getJointId(name)] for name in scene.joint_names]
    expected = in_actuator_order(scene, tau[:, joints])[0]
    model, data = scene.model, mujoco.MjData(scene.model)
    data.qpos[:] = scene.qpos(q[0])
    _place_on_ground(scene, data, ("left", "right"))
    data.ctrl[:] = actuator_targets(scene, q)[0]
    for _ in range(2000):
        mujoco.mj_step(model, data)
    assert np.max(np.abs(expected)) > 30  # the knees carry the robot
    np.testing.assert_allclose(data.actuator_force, expected, atol=0.1)


def test_standing_stays_calibrated_with_feedforward_and_stabilizer(biped130):
    from dataclasses import replace

    settings = replace(replay_settings(biped130), torque_feedforward=True, stabilizer=True)
    result = replay(standing_pattern_of(biped130, 2.0), biped130, settings)
    assert not result.summary["fell"] and result.summary["slip"]["max_mm"] < 0.1
    assert np.max(np.linalg.norm(result.replay.zmp - standard_posture(biped130).com[:2], axis=1)) < 0.002
    np.testing.assert_allclose(result.replay.force[:, 2], biped130.mass * GRAVITY, rtol=0.01)
    assert result.summary["stabilizer"]["max_offset_mrad"] < 1.0


# -- falls -----------------------------------------------------------------------
def test_body_pushed_over_the_toes_falls(biped130):
    result = replay(falling_pattern(biped130), biped130)
    assert result.summary["fell"]
    assert 1.0 < result.summary["t_fall_s"] < 3.0
    assert np.isnan(result.replay.zmp[-1]).all()  # nothing reported after the fall


def test_a_commanded_body_pitch_is_no_fall(biped130):
    """Tilt is measured against the pattern's body orientation: bowing 0.6 rad on purpose is not falling."""
    base = standing_pattern_of(biped130, 2.0)
    pattern = base.with_columns(body_pitch=0.6 * smootherstep(base.t / 1.5))
    result = replay(pattern, biped130)
    assert not result.summary["fell"] and result.summary["body"]["max_tilt_rad"] < 0.05


# -- what it must show: the 4 km/h walk, raw and compensated -------------------------
COMPENSATED_4KMH = Path(__file__).parents[1] / "golden" / "biped130_walk_4kmh_default" / "expected.csv"
"""The default compensation (knee + FF-3 + FB) of the sample walk: the golden file is that output."""


@pytest.fixture(scope="module")
def walk_replays(biped130):
    """Per name, ``(pattern, replay result)`` in the default (open-loop) setup."""
    from gaitfix.io import read_pattern

    patterns = {"raw": read_pattern(WALK_4KMH), "compensated": read_pattern(COMPENSATED_4KMH)}
    return {name: (pattern, replay(pattern, biped130)) for name, pattern in patterns.items()}


def test_compensated_walk_is_replayed_to_its_end_and_the_raw_one_falls(walk_replays):
    raw, compensated = (walk_replays[name][1].summary for name in ("raw", "compensated"))
    print(f"raw: fell at {raw['t_fall_s']} s; compensated: fell {compensated['fell']}, "
          f"slip max {compensated['slip']['max_mm']:.2f} mm, ZMP median {compensated['zmp_tracking']['median_mm']:.1f}"
          f" RMS {compensated['zmp_tracking']['rms_mm']:.1f} mm, {compensated['realtime_factor']:.1f}x real time")
    assert raw["fell"]
    assert not compensated["fell"]
    assert compensated["slip"]["max_mm"] < 5.0  # per contact phase (the real-time factor is printed, not asserted)


def test_the_servos_apply_the_patterns_torques_within_their_efforts(walk_replays, biped130):
    """Effort limits by default (MuJoCo clips each joint's actuator force at the URDF effort): the compensated
    walk's servo torques never pass them, and their median distance to the pattern's torques
    (:mod:`gaitfix.dynamics.joint_torques`) is within 5 % of each joint's effort."""
    pattern, result = walk_replays["compensated"]
    assert result.replay.settings.effort_limits
    torque = result.summary["torque"]
    assert torque["over_limit"] == [] and torque["max_ratio"] <= 1.0 + 1e-9
    joints = {entry["joint"]: entry for entry in torque["joints"]}
    assert set(joints) == {name for name, effort in result.replay.effort.items() if np.isfinite(effort)}
    for name, entry in joints.items():
        assert entry["median_difference_ratio"] < 0.05, name
    assert torque["median_difference_ratio"] == max(entry["median_difference_ratio"] for entry in joints.values())
    simulated = np.all(np.isfinite(result.replay.servo_torque), axis=1)
    a = list(result.replay.effort).index(torque["median_difference_joint"])
    effort = result.replay.effort[torque["median_difference_joint"]]
    difference = np.abs(result.replay.servo_torque[simulated, a] - result.replay.pattern_torque[simulated, a])
    assert torque["median_difference_ratio"] == pytest.approx(np.median(difference) / effort, abs=1e-6)


def test_no_effort_limits_lets_the_touchdowns_pass_them(biped130, tmp_path):
    """``--no-effort-limits``: ideal servos; the compensated walk's touchdowns then ask more than the efforts."""
    from dataclasses import replace

    from gaitfix.io import read_pattern

    pattern = read_pattern(COMPENSATED_4KMH).rows(0, 700)
    result = replay(pattern, biped130, replace(replay_settings(biped130), effort_limits=False))
    assert not result.replay.settings.effort_limits and result.summary["torque"]["max_ratio"] > 1.0
    out = tmp_path / "r.json"
    source = tmp_path / "p.csv"
    write_pattern(pattern, source)
    cli_result = CliRunner().invoke(cli, ["replay", str(source), "--robot", str(BIPED130), "--json", str(out),
                                          "--no-effort-limits"])
    assert cli_result.exit_code == 0, cli_result.output
    assert json.loads(out.read_text())["settings"]["effort_limits"] is False


def test_compensated_walk_tracks_the_desired_zmp_better(walk_replays):
    """Measured CoP vs each pattern's desired ZMP, over the samples both replays measured (raw: until it fell)."""
    errors = {name: np.linalg.norm(result.replay.zmp - pattern.zmp[:, :2], axis=1)
              for name, (pattern, result) in walk_replays.items()}
    n = min(len(e) for e in errors.values())  # the compensated pattern is the raw one plus rest padding
    both = np.isfinite(errors["raw"][:n]) & np.isfinite(errors["compensated"][:n])
    raw, compensated = errors["raw"][:n][both], errors["compensated"][:n][both]
    assert both.sum() > 300
    assert np.median(compensated) < 0.5 * np.median(raw)
    assert np.sqrt(np.mean(compensated**2)) < 0.5 * np.sqrt(np.mean(raw**2))


def test_force_difference_control_moves_the_load_between_the_feet(biped130):
    """Stabilizer on, double support: each foot's measured share of F_z follows the desired split."""
    from dataclasses import replace

    from gaitfix.io import read_pattern
    from gaitfix.replay.stabilizer import desired_split

    pattern = read_pattern(COMPENSATED_4KMH)
    result = replay(pattern, biped130, replace(replay_settings(biped130), stabilizer=True))
    _, shares = desired_split(pattern)
    left, right = (result.replay.foot_force[side] for side in ("left", "right"))
    double = pattern.foot("left").contact & pattern.foot("right").contact & (pattern.t > 1.5) & (pattern.t < 3.0)
    measured = left[double] / (left[double] + right[double])
    assert double.sum() > 30
    assert np.median(np.abs(measured - shares[double, 0])) < 0.05


# -- summary, checks, CLI -----------------------------------------------------------
def test_summary_follows_the_schema(biped130, standing_pattern):
    summary = replay(standing_pattern, biped130).summary
    validate(summary, "replay")
    assert summary["pattern"] == "standing" and summary["robot"] == "biped130"
    assert summary["settings"]["kp"] == pytest.approx(replay_settings(biped130).kp)


def test_fail_on_parsing():
    assert parse_checks(["fall", "slip,zmp:20"]) == [Check("fall"), Check("slip", 5.0), Check("zmp", 20.0)]
    for bad in ("falls", "zmp", "zmp:abc", "fall:3", "slip:-1"):
        with pytest.raises(InputError, match="--fail-on"):
            parse_checks([bad])
    summary = {"fell": True, "t_fall_s": 1.5, "slip": {"max_mm": 2.0}, "zmp_tracking": {"rms_mm": 30.0}}
    assert failures(summary, parse_checks(["fall", "slip:1", "zmp:40"])) == [
        "the robot fell at t=1.500 s", "slip 2.00 mm exceeds 1 mm"]


@pytest.fixture
def run():
    runner = CliRunner()
    return lambda *args: runner.invoke(cli, [str(a) for a in args], catch_exceptions=False)


def test_cli_replays_a_short_walk(run, biped130, tmp_path):
    from gaitfix.generate.walk import generate_walk

    source = tmp_path / "walk.csv"
    write_pattern(generate_walk(biped130, speed_kmh=2.0, steps=2, dt=0.005), source)
    out, plots = tmp_path / "replay.json", tmp_path / "plots"
    result = run("replay", source, "--robot", BIPED130, "--json", out, "--plots", plots, "--fail-on", "fall")
    assert result.exit_code == 0, result.output
    assert "ZMP tracking" in result.output
    summary = json.loads(out.read_text())
    validate(summary, "replay")
    assert summary["fell"] is False and summary["pattern"] == "walk.csv"
    assert {p.name for p in plots.iterdir()} == {"replay_zmp.png", "replay_contact.png"}
    assert "stabilizer" not in summary and summary["placement"]["max_mm"] < 20


def test_cli_stabilizer_and_feedforward_flags(run, tmp_path, biped130):
    source = tmp_path / "standing.csv"
    write_pattern(standing_pattern_of(biped130, 1.0), source)
    out = tmp_path / "replay.json"
    result = run("replay", source, "--robot", BIPED130, "--json", out, "--stabilizer", "--torque-feedforward")
    assert result.exit_code == 0, result.output
    summary = json.loads(out.read_text())
    assert summary["settings"]["stabilizer"] and summary["settings"]["torque_feedforward"]
    assert "stabilizer" in summary and "ankle offsets" in result.output


def test_cli_fail_on_fall_exits_1(run, biped130, tmp_path):
    source = tmp_path / "push.csv"
    write_pattern(falling_pattern(biped130), source)
    out = tmp_path / "replay.json"
    result = run("replay", source, "--robot", BIPED130, "--json", out, "--fail-on", "fall")
    assert result.exit_code == 1
    assert "fell" in result.output and json.loads(out.read_text())["fell"] is True


def test_cli_bad_fail_on_exits_2(run, tmp_path):
    result = run("replay", tmp_path / "missing.csv", "--robot", BIPED130, "--fail-on", "zmp")
    assert result.exit_code == 2 and "--fail-on" in result.output


# -- settings from the robot config ------------------------------------------------
def test_replay_section_of_the_config_overrides_the_defaults(tmp_path):
    from robots import BIPED130_DIR, copy_biped130

    from gaitfix.errors import ConfigError
    from gaitfix.model import load_robot
    from gaitfix.replay.settings import KV_PER_SQRT_KP

    shipped = (BIPED130_DIR / "biped130.toml").read_text()
    extra = "\n[replay]\nkp = 40000.0\ncontact_timeconst = 0.002\ntorque_feedforward = false\nfriction = 0.5\n"
    folders = {name: tmp_path / name for name in ("a", "replay_kp", "replay_servo_gain", "replay_torque_feedforward")}
    for folder in folders.values():
        folder.mkdir()
    robot = load_robot(copy_biped130(folders["a"], config_text=shipped + extra))
    settings = replay_settings(robot)
    assert settings.kp == 40000.0 and settings.kv == pytest.approx(KV_PER_SQRT_KP * 200.0)  # kv follows kp
    assert settings.contact_timeconst == 0.002 and settings.torque_feedforward is False
    assert settings.friction == 0.5 and settings.timestep == replay_settings(load_robot(BIPED130)).timestep
    assert replay_settings(robot, kp=1e5).kp == 1e5  # an explicit argument wins
    result = replay(standing_pattern_of(robot, 0.5), robot)
    assert result.summary["settings"]["kp"] == 40000.0 and not result.summary["settings"]["torque_feedforward"]
    for bad, key in (("kp = -1.0", "replay.kp"), ("servo_gain = 1.0", "replay.servo_gain"),
                     ("torque_feedforward = 1", "replay.torque_feedforward")):
        with pytest.raises(ConfigError) as info:
            load_robot(copy_biped130(folders[key.replace(".", "_")], config_text=shipped + f"\n[replay]\n{bad}\n"))
        assert info.value.key == key


# -- video ------------------------------------------------------------------------
def _replay_in_a_fresh_process(source, video, mujoco_gl: str | None):
    """``gaitfix replay SOURCE --video VIDEO`` in a new Python, so that MuJoCo picks its GL back-end anew."""
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"}
    if mujoco_gl is not None:
        env["MUJOCO_GL"] = mujoco_gl
    return subprocess.run([sys.executable, "-m", "gaitfix.cli", "replay", str(source), "--robot", str(BIPED130),
                           "--video", str(video)], capture_output=True, text=True, env=env, timeout=300)


def test_video_films_the_replay(biped130, tmp_path):
    """An MP4 at 30 frames/s of a stick figure, with the default back-end (EGL, headless)."""
    imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg", reason="imageio-ffmpeg (gaitfix[video]) not installed")
    source, video = tmp_path / "standing.csv", tmp_path / "standing.mp4"
    base = standing_pattern_of(biped130, 2.0)
    write_pattern(base.with_columns(body_y=base.columns["body_y"] + 0.02 * np.sin(np.pi * base.t)), source)
    done = _replay_in_a_fresh_process(source, video, None)
    if done.returncode != 0 and "cannot render offscreen" in done.stderr:
        pytest.skip(f"no offscreen OpenGL here: {done.stderr.strip()}")
    assert done.returncode == 0, done.stderr
    frames = imageio_ffmpeg.read_frames(str(video))
    meta = next(frames)
    images = [np.frombuffer(f, np.uint8).reshape(meta["size"][1], meta["size"][0], 3) for f in frames]
    assert meta["fps"] == 30 and len(images) == pytest.approx(2.0 * 30, abs=2)
    blue = [np.count_nonzero((im[..., 2] > im[..., 0] + 60)) for im in (images[0], images[-1])]  # the stick figure
    assert min(blue) > 500
    assert np.abs(images[0].astype(int) - images[len(images) // 2].astype(int)).sum() > 0  # it moves


def test_video_without_an_opengl_back_end_is_one_line(tmp_path, biped130):
    source = tmp_path / "standing.csv"
    write_pattern(standing_pattern_of(biped130, 0.2), source)
    done = _replay_in_a_fresh_process(source, tmp_path / "a.mp4", "no-such-back-end")
    assert done.returncode == 2, done.stderr
    assert done.stderr.count("\n") == 1 and "MUJOCO_GL=no-such-back-end" in done.stderr
    assert not (tmp_path / "a.mp4").exists()


def test_video_needs_an_mp4_name(run, tmp_path, biped130):
    source = tmp_path / "standing.csv"
    write_pattern(standing_pattern_of(biped130, 0.2), source)
    result = run("replay", source, "--robot", BIPED130, "--video", tmp_path / "a.gif")
    assert result.exit_code == 2 and ".mp4" in result.output
    assert not (tmp_path / "a.gif").exists()
