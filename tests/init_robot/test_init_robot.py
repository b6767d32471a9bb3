"""``gaitfix init-robot``: configs guessed from URDFs match the hand-written ones.

biped130 (shipped config), Talos and G1 (the configs of test_other_robots.py,
skipped without example-robot-data), then edited copies of biped130 for the
mesh, fallback, side and error paths, and the pieces (names, rectangles).
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest
from click.testing import CliRunner
from robots import BIPED130, BIPED130_DIR, copy_biped130, standing_pattern_of

from gaitfix.cli import cli
from gaitfix.errors import ConfigError, InputError
from gaitfix.init_robot.config_writer import guess_config, write_config
from gaitfix.init_robot.legs import name_side
from gaitfix.init_robot.soles import inscribed_rectangle
from gaitfix.kinematics.standard_posture import standard_posture
from gaitfix.model import load_config, load_robot

URDF = BIPED130_DIR / "biped130.urdf"
MM = 1e-3


def sole_placement(config, side: str) -> pin.SE3:
    """The sole frame in its link's frame."""
    leg = config.legs[side]
    return pin.SE3(pin.rpy.rpyToMatrix(np.array(leg.sole_rpy)), np.array(leg.sole_offset))


def assert_same_legs(guessed, expected, rect_tolerance: float = MM) -> None:
    """Same leg joints, knees, sole links, sole frames (1e-6) and sole rectangles (``rect_tolerance`` [m])."""
    for side in ("left", "right"):
        got, want = guessed.config.legs[side], expected.config.legs[side]
        assert got.joints == want.joints
        assert guessed.legs[side].knee == expected.legs[side].knee
        assert got.sole_link == want.sole_link
        assert sole_placement(guessed.config, side).isApprox(sole_placement(expected.config, side), 1e-6)
        np.testing.assert_allclose(got.sole_rect, want.sole_rect, atol=rect_tolerance)


def unwrapped(text: str) -> str:
    """The TOML with wrapped comments joined."""
    return re.sub(r"\n# ", " ", text)


def write_edited(folder, edit_text) -> str:
    """biped130's URDF with ``edit_text(text)`` applied, in ``folder``."""
    path = folder / "robot.urdf"
    path.write_text(edit_text(URDF.read_text()))
    return path


# -- biped130 ------------------------------------------------------------------------
@pytest.mark.slow
def test_biped130_reproduces_the_shipped_config(tmp_path):
    out = tmp_path / "cfg" / "biped130.toml"
    result = CliRunner().invoke(cli, ["init-robot", str(URDF), "-o", str(out)])
    assert result.exit_code == 0, result.output
    assert "knee l_knee" in result.output
    guessed, shipped = load_robot(out), load_robot(BIPED130)
    assert_same_legs(guessed, shipped)
    assert guessed.config.urdf == shipped.config.urdf  # written relative to the TOML, resolved back
    assert guessed.config.foot_spacing == pytest.approx(shipped.config.foot_spacing, abs=1e-9)
    assert guessed.config.root_joint == "free-flyer" and guessed.config.posture == {}
    assert guessed.config.body_rpy == (0.0, 0.0, 0.0)  # x forward, z up: the URDF as it is


def test_every_value_has_a_comment_above_it(tmp_path):
    text = guess_config(URDF, tmp_path / "b.toml").text
    lines = text.splitlines()
    keys = [i for i, line in enumerate(lines) if re.match(r"^\w+ = ", line)]
    assert len(keys) == 5 + 2 * 6 + 1 + 2  # [robot], two legs, friction, [standard]
    for i in keys:
        assert lines[i - 1].startswith("# "), f"no comment above {lines[i]!r}"
    assert "CHECK:" not in text  # nothing doubtful on biped130


def test_existing_output_is_kept_without_force(tmp_path):
    out = tmp_path / "b.toml"
    out.write_text("mine\n")
    runner = CliRunner()
    result = runner.invoke(cli, ["init-robot", str(URDF), "-o", str(out)])
    assert result.exit_code == 2 and "--force" in result.output
    assert out.read_text() == "mine\n"
    assert runner.invoke(cli, ["init-robot", str(URDF), "-o", str(out), "--force"]).exit_code == 0
    assert load_config(out).legs["left"].sole_link == "l_foot"


# -- published humanoids (example-robot-data) ------------------------------------------
@pytest.fixture(scope="module")
def published(tmp_path_factory):
    """``(robots folder, folder for configs, test_other_robots module)``, skipped without example-robot-data."""
    import test_other_robots as other

    robots = other.example_robot_data_dir()
    if robots is None:
        pytest.skip("example-robot-data is not installed (pip install example-robot-data): no Talos/G1 URDFs")
    return robots, tmp_path_factory.mktemp("published"), other


def hand_written(published, name: str):
    robots, folder, other = published
    path = folder / f"{name}_hand.toml"
    path.write_text(getattr(other, f"{name}_toml")(robots))
    return load_robot(path)


@pytest.mark.slow
@pytest.mark.parametrize("urdf, rect_tolerance", [("TALOS_URDF", 8 * MM), ("TALOS_BOX_URDF", MM)],
                         ids=["mesh", "box"])
def test_talos_matches_the_hand_written_config(published, urdf, rect_tolerance):
    """Legs, knees and sole frames exactly; the rectangle exactly from the box URDF, within 8 mm from the mesh."""
    robots, folder, other = published
    out = folder / f"talos_{urdf}.toml"
    assert write_config(robots / getattr(other, urdf), out).warnings == ()
    guessed = load_robot(out)
    assert_same_legs(guessed, hand_written(published, "talos"), rect_tolerance)
    assert guessed.config.body_rpy == (0.0, 0.0, 0.0)
    assert guessed.config.package_dirs[0] == robots.parents[1]  # package://example-robot-data/... resolves


@pytest.mark.slow
def test_talos_guess_works_with_the_rest(published):
    """load_robot, the standard posture (soles flat, knees bent), standing still, a short walk's report."""
    import gaitfix

    robots, folder, other = published
    out = folder / "talos.toml"
    write_config(robots / other.TALOS_URDF, out)
    robot = load_robot(out)
    standard = standard_posture(robot)
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, standard.q)
    for side, leg in robot.legs.items():
        sole = data.oMf[leg.sole_frame]
        np.testing.assert_allclose(sole.rotation, np.eye(3), atol=1e-8)
        np.testing.assert_allclose(sole.translation, standard.feet[side], atol=1e-8)
        assert standard.q[leg.idx_q[leg.knee_index]] * standard.knee_sign[side] > 0.3
    dynamics = gaitfix.evaluate(robot, standing_pattern_of(robot, duration=0.1))
    assert np.max(np.linalg.norm(dynamics.zmp_error, axis=1)) < 1e-6
    summary = gaitfix.report(gaitfix.generate_walk(robot, speed_kmh=2.0, steps=2), robot).summary
    assert summary["support"]["desired_outside"] == 0
    assert summary["joint_limits"]["position_violations"] == 0


@pytest.mark.slow
def test_g1_matches_the_hand_written_config(published):
    """The contact spheres give the hand-written sole (35 mm below the ankle link, the heel-wide rectangle)."""
    robots, folder, other = published
    out = folder / "g1.toml"
    write_config(robots / other.G1_URDF, out)
    guessed, hand = load_robot(out), hand_written(published, "g1")
    assert_same_legs(guessed, hand)
    assert guessed.config.foot_spacing == pytest.approx(other.G1_FOOT_SPACING, abs=MM)
    assert guessed.config.body_rpy == (0.0, 0.0, 0.0)


ICUB_URDF = "icub_description/robots/icub_reduced.urdf"
"""iCub: root link x backward, y right; Collada (Y_UP) feet; sole frames x forward."""


@pytest.mark.slow
def test_icub_unedited_walks_and_compensates(published, tmp_path):
    """A newcomer's init-robot, generate walk, report, compensate on iCub, the config unedited: the body
    frame turned 180° about z, the feet 0.136 m apart with the left one on +y, soles long forward."""
    import json

    from gaitfix.model.body_frame import body_rotation

    robots, _, _ = published
    config, walk, output = tmp_path / "icub.toml", tmp_path / "walk.csv", tmp_path / "walk_fixed.csv"
    runner = CliRunner()
    result = runner.invoke(cli, ["init-robot", str(robots / ICUB_URDF), "-o", str(config)])
    assert result.exit_code == 0, result.output
    assert "# CHECK:" not in config.read_text()
    robot = load_robot(config)
    np.testing.assert_allclose(body_rotation(robot.config.body_rpy), pin.rpy.rpyToMatrix(0.0, 0.0, np.pi), atol=1e-15)
    assert robot.config.foot_spacing == pytest.approx(0.1362, abs=1e-4)
    for side in ("left", "right"):
        x0, x1, y0, y1 = robot.config.legs[side].sole_rect
        assert x1 - x0 > 0.1 and 0.04 < y1 - y0 < 0.06  # long axis forward
        assert x1 > 2 * -x0  # the toes ahead, the heel short behind the sole frame
    standard = standard_posture(robot)
    assert standard.feet["left"][1] - standard.feet["right"][1] == pytest.approx(robot.config.foot_spacing)
    result = runner.invoke(cli, ["generate", "walk", "--robot", str(config), "--speed", "1", "--steps", "8",
                                 "-o", str(walk)])
    assert result.exit_code == 0, result.output
    result = runner.invoke(cli, ["report", str(walk), "--robot", str(config), "--json", str(tmp_path / "walk.json")])
    assert result.exit_code == 0, result.output
    before = json.loads((tmp_path / "walk.json").read_text())
    assert before["joint_limits"]["position_violations"] == 0 and before["support"]["desired_outside"] == 0
    assert 10.0 < before["zmp_error"]["max_mm"] < 100.0  # a real dynamics error to compensate
    result = runner.invoke(cli, ["compensate", str(walk), "--robot", str(config), "-o", str(output),
                                 "--report", str(tmp_path / "fixed.json")])
    # issue 18: the compensated walk asks iCub's right knee for 1.26 × its URDF effort (the input 0.94 ×),
    # which the pipeline does not yet bound: the output and its report are written, and the command says so
    assert result.exit_code == 1, result.output
    assert "asks the actuators for more than its input: r_knee at t=" in result.output
    after = json.loads((tmp_path / "fixed.json").read_text())["output"]
    assert after["joint_limits"]["worst_effort_joint"] == "r_knee" and after["joint_limits"]["worst_effort_ratio"] > 1.0
    assert after["zmp_error"]["max_mm"] <= 1.0
    assert after["friction"]["violations"] == 0 and after["support"]["desired_outside"] == 0
    from gaitfix.replay.scene import build_scene  # MuJoCo takes its point masses (bounded inertia)
    from gaitfix.replay.settings import replay_settings

    assert build_scene(robot, replay_settings(robot)).model.body_mass.sum() == pytest.approx(robot.mass)


# -- geometry paths --------------------------------------------------------------------
def test_package_mesh_feet_and_the_visual_fallback(tmp_path):
    """A package:// STL foot gives the box's sole; a missing mesh falls back to the visual box, with a CHECK."""
    import trimesh

    package = tmp_path / "share" / "mypkg"
    (package / "meshes").mkdir(parents=True)
    (package / "urdf").mkdir()
    trimesh.creation.box(extents=(0.22, 0.12, 0.03)).export(package / "meshes" / "foot.stl")

    def edit(tree: ET.ElementTree) -> None:
        for side, uri in (("l", "package://mypkg/meshes/foot.stl"), ("r", "package://mypkg/meshes/missing.stl")):
            geometry = tree.getroot().find(f"link[@name='{side}_foot']/collision/geometry")
            geometry.remove(geometry.find("box"))
            ET.SubElement(geometry, "mesh", filename=uri)

    copy_biped130(package / "urdf", edit)
    out = tmp_path / "robot.toml"
    guess = write_config(package / "urdf" / "biped130.urdf", out)
    assert_same_legs(load_robot(out), load_robot(BIPED130))
    assert load_config(out).package_dirs == ((tmp_path / "share").resolve(),)
    assert "collision mesh foot.stl of l_foot" in unwrapped(guess.text)
    assert any("missing.stl not found" in w for w in guess.warnings)
    assert any("the visual ones were used" in w for w in guess.warnings)
    assert guess.text.count("# CHECK: right foot") == 2


def test_feet_without_geometry_get_a_placeholder_and_a_check(tmp_path):
    def strip(text: str) -> str:
        return re.sub(r'(<link name="[lr]_foot">.*?</inertial>).*?(</link>)', r"\1\2", text, flags=re.S)

    guess = guess_config(write_edited(tmp_path, strip), tmp_path / "robot.toml")
    leg = guess.robot.config.legs["left"]
    assert leg.sole_offset == (0.0, 0.0, 0.0) and leg.sole_rect == (-0.1, 0.1, -0.05, 0.05)
    assert sum("placeholder" in w for w in guess.warnings) == 2


def test_a_point_footprint_is_widened_with_a_check(tmp_path):
    """A foot touching the ground with one sphere: the sole frame at its bottom, a 10 mm square, a CHECK."""
    def sphere(tree: ET.ElementTree) -> None:
        for side in "lr":
            collision = tree.getroot().find(f"link[@name='{side}_foot']/collision")
            collision.find("origin").set("xyz", "0.02 0 -0.05")
            geometry = collision.find("geometry")
            geometry.remove(geometry.find("box"))
            ET.SubElement(geometry, "sphere", radius="0.01")

    guess = guess_config(copy_biped130(tmp_path, sphere).with_suffix(".urdf"), tmp_path / "robot.toml")
    leg = guess.robot.config.legs["left"]
    assert leg.sole_offset == pytest.approx((0.0, 0.0, -0.06), abs=1e-12)
    assert leg.sole_rect == pytest.approx((0.015, 0.025, -0.005, 0.005), abs=1e-12)
    assert sum("a line or a point" in w for w in guess.warnings) == 2


def test_sides_from_y_when_the_names_do_not_tell(tmp_path):
    """Renamed l_ -> b_, r_ -> a_: the leg at +y is still the left one."""
    urdf = write_edited(tmp_path, lambda t: t.replace('"l_', '"b_').replace('"r_', '"a_'))
    guess = guess_config(urdf, tmp_path / "robot.toml")
    assert guess.robot.config.legs["left"].joints[0] == "b_hip_yaw"
    assert guess.robot.legs["left"].knee == "b_knee"
    assert "the names do not tell, its foot is at y = +0.080 m" in unwrapped(guess.text)


def test_forward_from_the_toes_when_the_names_do_not_tell_and_the_root_is_turned(tmp_path):
    """Renamed sides and a root link drawn x backward: forward from the feet (0.14 m ahead of the ankles,
    0.08 m behind), left = up × forward, so the +y leg of the original is still the left one."""
    from robots import turn_root_frame

    from gaitfix.model.body_frame import body_rotation

    turn = pin.rpy.rpyToMatrix(0.0, 0.0, np.pi)
    tree = ET.parse(URDF)
    turn_root_frame(turn)(tree)
    text = ET.tostring(tree.getroot(), encoding="unicode").replace('"l_', '"b_').replace('"r_', '"a_')
    (tmp_path / "robot.urdf").write_text(text)
    guess = guess_config(tmp_path / "robot.urdf", tmp_path / "robot.toml")
    assert guess.warnings == ()
    assert guess.robot.config.legs["left"].joints[0] == "b_hip_yaw"
    np.testing.assert_allclose(body_rotation(guess.robot.config.body_rpy), turn.T, atol=1e-15)
    assert guess.robot.config.foot_spacing == pytest.approx(0.16, abs=1e-4)
    assert guess.robot.config.legs["left"].sole_rect == pytest.approx((-0.08, 0.14, -0.06, 0.06), abs=1e-4)
    assert "forward along the feet; the feet reach 0.140 m ahead of the ankles and 0.080 m behind" in unwrapped(
        guess.text)


@pytest.mark.parametrize("up_axis, expected", [("Z_UP", (0.3, 0.1, 0.02)), ("Y_UP", (0.3, 0.02, 0.1)),
                                               ("X_UP", (0.02, 0.1, 0.3)), (None, (0.3, 0.02, 0.1))])
def test_a_collada_mesh_is_read_with_its_up_axis(tmp_path, up_axis, expected):
    """A box 0.3 x 0.1 x 0.02 m in the file's axes: its y (Y_UP, the Collada default) or x (X_UP) is up."""
    import trimesh

    from gaitfix.init_robot.soles import MeshResolver, geometry_points

    text = trimesh.exchange.dae.export_collada(trimesh.creation.box(extents=[0.3, 0.1, 0.02])).decode()
    text = re.sub(r"<up_axis>.*?</up_axis>", f"<up_axis>{up_axis}</up_axis>" if up_axis else "", text)
    (tmp_path / "box.dae").write_text(text)

    class Mesh:
        filename, scale = "box.dae", None

    class Geometry:
        box = cylinder = sphere = None
        mesh = Mesh

    points, what = geometry_points(Geometry, np.eye(4), MeshResolver(tmp_path / "robot.urdf"))
    np.testing.assert_allclose(points.max(axis=0) - points.min(axis=0), expected, atol=1e-9)


def test_a_joint_whose_range_excludes_zero_gets_its_nearest_limit(tmp_path):
    def limit(text: str) -> str:
        return re.sub(r'(<joint name="head_yaw".*?<limit )lower="[^"]*" upper="[^"]*"', r'\1lower="0.2" upper="1.0"',
                      text, flags=re.S)

    guess = guess_config(write_edited(tmp_path, limit), tmp_path / "robot.toml")
    assert guess.robot.config.posture == {"head_yaw": pytest.approx(0.2)}
    assert "head_yaw = 0.2" in guess.text


def test_a_floating_root_in_the_urdf_is_kept(tmp_path):
    def add_floating(text: str) -> str:
        i = text.index("<link ")
        joint = '<joint name="float" type="floating"><parent link="world"/><child link="pelvis"/></joint>'
        return f'{text[:i]}<link name="world"/>{joint}{text[i:]}'

    out = tmp_path / "robot.toml"
    write_config(write_edited(tmp_path, add_floating), out)
    robot = load_robot(out)
    assert robot.config.root_joint == "urdf" and robot.config.posture == {}
    assert robot.model.nq == load_robot(BIPED130).model.nq  # one free-flyer, not two
    assert_same_legs(robot, load_robot(BIPED130))


# -- errors ----------------------------------------------------------------------------
def test_missing_urdf_is_an_input_error(tmp_path):
    with pytest.raises(InputError, match="URDF not found"):
        guess_config(tmp_path / "none.urdf", tmp_path / "robot.toml")
    result = CliRunner().invoke(cli, ["init-robot", str(tmp_path / "none.urdf"), "-o", str(tmp_path / "r.toml")])
    assert result.exit_code == 2 and not (tmp_path / "r.toml").exists()


def test_unreadable_urdf_is_a_config_error(tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'>")
    with pytest.raises(ConfigError, match="cannot read the URDF"):
        guess_config(bad, tmp_path / "robot.toml")


def test_a_five_joint_leg_is_named_in_the_error(tmp_path):
    urdf = write_edited(tmp_path, lambda t: t.replace('<joint name="l_ankle_roll" type="revolute">',
                                                      '<joint name="l_ankle_roll" type="fixed">'))
    with pytest.raises(ConfigError, match=r"found 1 leg\(s\).*l_hip_yaw \.\. l_ankle_pitch \(5 joints\)"):
        guess_config(urdf, tmp_path / "robot.toml")


# -- the pieces ------------------------------------------------------------------------
@pytest.mark.parametrize("names, side", [
    (["leg_left_1_joint", "left_sole_link"], 1), (["LHipYaw", "LKneePitch"], 1), (["RHipYaw"], -1),
    (["l_knee", "l_foot"], 1), (["knee_r"], -1), (["LLEG_HIP_R", "LLEG_KNEE", "LLEG_ANKLE_R"], 1),
    (["hip", "knee", "leftover_r"], 0), (["Lhip"], 0),
])
def test_name_side(names, side):
    assert name_side(names) == side


def test_inscribed_rectangle():
    box = np.array([[-0.08, -0.06], [0.14, -0.06], [0.14, 0.06], [-0.08, 0.06], [0.03, 0.0]])
    assert inscribed_rectangle(box) == pytest.approx((-0.08, 0.14, -0.06, 0.06), abs=1e-12)
    # G1's contact points: the heel narrower than the toe; the rectangle keeps the length, the heel's width
    trapezoid = np.array([[-0.05, -0.025], [-0.05, 0.025], [0.12, -0.03], [0.12, 0.03]])
    assert inscribed_rectangle(trapezoid) == pytest.approx((-0.05, 0.12, -0.025, 0.025), abs=1e-12)
    # a disc of radius 0.05: the largest inscribed rectangle is the square of side 0.05 √2 (grid: within 1 mm)
    angles = np.linspace(0, 2 * np.pi, 64, endpoint=False)
    x0, x1, y0, y1 = inscribed_rectangle(0.05 * np.column_stack([np.cos(angles), np.sin(angles)]))
    assert (x1 - x0, y1 - y0) == pytest.approx((0.05 * np.sqrt(2),) * 2, abs=MM)
    assert inscribed_rectangle(np.array([[0.0, 0.0], [0.1, 0.0]])) == (0.0, 0.1, 0.0, 0.0)  # a line: its bounds
