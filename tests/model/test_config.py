"""Robot config and model: defaults, name checks, package://, floating roots, knee finding."""

import re
import shutil

import pinocchio as pin
import pytest
from robots import BIPED130_DIR, copy_biped130

from gaitfix.errors import ConfigError, NameNotFound
from gaitfix.kinematics.standard_posture import standard_posture
from gaitfix.model import load_config, load_robot

MINIMAL = """
[robot]
urdf = "biped130.urdf"

[legs.left]
joints = ["l_hip_yaw", "l_hip_roll", "l_hip_pitch", "l_knee", "l_ankle_pitch", "l_ankle_roll"]
sole_link = "l_foot"
sole_rect = [-0.08, 0.14, -0.06, 0.06]

[legs.right]
joints = ["r_hip_yaw", "r_hip_roll", "r_hip_pitch", "r_knee", "r_ankle_pitch", "r_ankle_roll"]
sole_link = "r_foot"
sole_rect = [-0.08, 0.14, -0.06, 0.06]
"""


def write_config(tmp_path, text: str):
    return copy_biped130(tmp_path, config_text=text)


def test_biped130_loads_with_one_free_flyer(biped130):
    model = biped130.model
    assert model.joints[1].shortname() == "JointModelFreeFlyer"
    assert sum(j.shortname() == "JointModelFreeFlyer" for j in model.joints) == 1
    assert model.nq == 7 + len(biped130.actuated_joints)
    assert 49.0 < biped130.mass < 51.0
    assert biped130.name == "biped130"


def test_minimal_config_gets_the_documented_defaults(tmp_path):
    robot = load_robot(write_config(tmp_path, MINIMAL))
    config = robot.config
    assert config.friction == 0.7
    assert config.root_joint == "free-flyer"
    assert config.legs["left"].sole_offset == (0.0, 0.0, 0.0)
    assert robot.legs["left"].knee == "l_knee"  # found from the chain
    assert robot.name == "biped130"  # the URDF's name
    standard = standard_posture(robot)
    assert standard.body_position[2] == pytest.approx(0.92 * robot.straight_leg_height)
    spacing = standard.feet["left"][1] - standard.feet["right"][1]
    assert spacing == pytest.approx(robot.hip_position("left")[1] - robot.hip_position("right")[1])


def test_standard_posture_has_flat_soles_under_the_hips_and_bent_knees(biped130):
    standard = standard_posture(biped130)
    for side, leg in biped130.legs.items():
        sole = biped130.sole_in_body(standard.q, side)
        assert sole.translation + standard.body_position == pytest.approx(standard.feet[side], abs=1e-9)
        assert sole.rotation == pytest.approx(pin.SE3.Identity().rotation, abs=1e-9)
        assert standard.q[leg.idx_q[leg.knee_index]] > 0.3
    assert standard.body_position[2] == 0.62


@pytest.mark.parametrize(
    "edit, key",
    [
        (lambda t: t + "\n[contact]\nfriction = 0.7\ngrip = 1\n", "contact.grip"),
        (lambda t: t + "\n[extra]\nx = 1\n", "extra"),
        (lambda t: t.replace('sole_link = "l_foot"\n', ""), "legs.left.sole_link"),
        (lambda t: t.replace('sole_rect = [-0.08, 0.14, -0.06, 0.06]', 'sole_rect = [1, 2]', 1), "legs.left.sole_rect"),
    ],
)
def test_schema_errors_name_the_key(tmp_path, edit, key):
    with pytest.raises(ConfigError) as info:
        load_config(write_config(tmp_path, edit(MINIMAL)))
    assert info.value.key == key
    assert key in str(info.value)


@pytest.mark.parametrize("value", ["nan", "inf", "-inf"])
@pytest.mark.parametrize(
    "edit, key",
    [
        (lambda t, v: t.replace('sole_rect = [-0.08, 0.14, -0.06, 0.06]', f'sole_rect = [-0.08, {v}, -0.06, 0.06]', 1),
         "legs.left.sole_rect.1"),
        (lambda t, v: t + f"\n[contact]\nfriction = {v}\n", "contact.friction"),
        (lambda t, v: t + f"\n[compensation]\nmax_pendulum = {v}\n", "compensation.max_pendulum"),
    ],
)
def test_non_finite_numbers_name_the_key(tmp_path, edit, key, value):
    """TOML's nan and inf are numbers to the schema (which bounds only some keys); no key takes one, and
    the error names the key and the value."""
    with pytest.raises(ConfigError, match=value) as info:
        load_config(write_config(tmp_path, edit(MINIMAL, value)))
    assert info.value.key == key


@pytest.mark.parametrize("key, value, bound", [("pendulum_frequency", "1e300", 1000), ("flywheel_frequency", "1e160", 1000),
                                               ("pendulum_integral", "1001", 1000), ("pendulum_damping", "1e300", 100),
                                               ("flywheel_damping", "101", 100)])
def test_stabiliser_gains_beyond_any_use_name_the_key(tmp_path, key, value, bound):
    """pendulum_frequency = 1e300 (main: gains overflowed to NaN, exit 4): one ConfigError naming the key."""
    with pytest.raises(ConfigError, match=rf"is greater than the maximum of {bound}$") as info:
        load_config(write_config(tmp_path, MINIMAL + f"\n[compensation]\n{key} = {value}\n"))
    assert info.value.key == f"compensation.{key}"


def test_unknown_key_lists_the_valid_ones(tmp_path):
    with pytest.raises(ConfigError, match="valid keys here: friction"):
        load_config(write_config(tmp_path, MINIMAL + "\n[contact]\nfrictoin = 0.5\n"))


def test_bad_toml_is_a_config_error(tmp_path):
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_config(write_config(tmp_path, "[robot\nurdf="))


@pytest.mark.parametrize(
    "old, new, kind, name",
    [
        ('"l_knee"', '"l_kneee"', "joint", "l_kneee"),
        ('sole_link = "l_foot"', 'sole_link = "l_toe"', "link", "l_toe"),
    ],
)
def test_missing_names_list_the_valid_ones(tmp_path, old, new, kind, name):
    with pytest.raises(NameNotFound) as info:
        load_robot(write_config(tmp_path, MINIMAL.replace(old, new, 1)))
    assert info.value.kind == kind and info.value.name == name
    assert "l_knee" in info.value.valid or "l_foot" in info.value.valid
    assert f"valid {kind}s:" in str(info.value)


def test_posture_joint_must_exist(tmp_path):
    with pytest.raises(NameNotFound, match="l_elbw"):
        load_robot(write_config(tmp_path, MINIMAL + "\n[posture]\nl_elbw = 0.1\n"))


def test_leg_joints_out_of_chain_order_are_rejected(tmp_path):
    text = MINIMAL.replace('"l_hip_roll", "l_hip_pitch"', '"l_hip_pitch", "l_hip_roll"')
    with pytest.raises(ConfigError, match="chain order"):
        load_robot(write_config(tmp_path, text))


def test_unreadable_urdf_is_a_config_error(tmp_path):
    config = write_config(tmp_path, MINIMAL)
    (tmp_path / "biped130.urdf").write_text("<robot name='x'><link name='a'>")
    with pytest.raises(ConfigError, match="cannot read the URDF"):
        load_robot(config)


def test_missing_urdf_is_a_config_error(tmp_path):
    config = write_config(tmp_path, MINIMAL.replace("biped130.urdf", "nothere.urdf"))
    with pytest.raises(ConfigError, match="not found"):
        load_robot(config)


def test_package_uri_from_package_dirs(tmp_path):
    package = tmp_path / "pkgs" / "biped_description" / "urdf"
    package.mkdir(parents=True)
    shutil.copy(BIPED130_DIR / "biped130.urdf", package / "biped130.urdf")
    text = MINIMAL.replace('urdf = "biped130.urdf"', 'urdf = "package://biped_description/urdf/biped130.urdf"\npackage_dirs = ["pkgs"]')
    (tmp_path / "robot.toml").write_text(text)
    assert load_config(tmp_path / "robot.toml").urdf == (package / "biped130.urdf").resolve()


def test_package_uri_from_ros_package_path(tmp_path, monkeypatch):
    package = tmp_path / "ros" / "biped_description"
    package.mkdir(parents=True)
    shutil.copy(BIPED130_DIR / "biped130.urdf", package / "biped130.urdf")
    monkeypatch.setenv("ROS_PACKAGE_PATH", str(tmp_path / "ros"))
    text = MINIMAL.replace('urdf = "biped130.urdf"', 'urdf = "package://biped_description/biped130.urdf"')
    (tmp_path / "robot.toml").write_text(text)
    assert load_robot(tmp_path / "robot.toml").mass > 49


def test_unresolvable_package_uri_says_where_it_looked(tmp_path, monkeypatch):
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    text = MINIMAL.replace('urdf = "biped130.urdf"', 'urdf = "package://nowhere/robot.urdf"')
    (tmp_path / "robot.toml").write_text(text)
    with pytest.raises(ConfigError, match="ROS_PACKAGE_PATH"):
        load_config(tmp_path / "robot.toml")


def _floating_root(tree):
    root = tree.getroot()
    import xml.etree.ElementTree as ET

    ET.SubElement(root, "link", name="world")
    joint = ET.SubElement(root, "joint", name="root_joint", type="floating")
    ET.SubElement(joint, "parent", link="world")
    ET.SubElement(joint, "child", link="pelvis")


@pytest.mark.parametrize("root_joint", ["free-flyer", "urdf"])
def test_urdf_with_its_own_floating_root_never_gets_two(tmp_path, root_joint):
    text = MINIMAL.replace('urdf = "biped130.urdf"', f'urdf = "biped130.urdf"\nroot_joint = "{root_joint}"')
    robot = load_robot(copy_biped130(tmp_path, _floating_root, text))
    assert sum(j.shortname() == "JointModelFreeFlyer" for j in robot.model.joints) == 1
    assert robot.model.nq == 7 + 19


def test_root_joint_urdf_without_floating_root_is_an_error(tmp_path):
    text = MINIMAL.replace('urdf = "biped130.urdf"', 'urdf = "biped130.urdf"\nroot_joint = "urdf"')
    with pytest.raises(ConfigError, match="no floating root"):
        load_robot(write_config(tmp_path, text))


def test_sole_offset_and_rotation_define_the_sole_frame(tmp_path):
    text = MINIMAL.replace(
        'sole_link = "l_foot"', 'sole_link = "l_foot"\nsole_offset = [0.01, 0.0, -0.06]\nsole_rpy = [0.0, 0.0, 0.1]'
    )
    robot = load_robot(write_config(tmp_path, text))
    q = robot.nominal_q
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    link = data.oMf[robot.model.getFrameId("l_foot")]
    sole = data.oMf[robot.legs["left"].sole_frame]
    relative = link.actInv(sole)
    assert relative.translation == pytest.approx([0.01, 0.0, -0.06])
    assert relative.rotation == pytest.approx(pin.rpy.rpyToMatrix(0.0, 0.0, 0.1))
    assert re.match("gaitfix_left_sole", robot.model.frames[robot.legs["left"].sole_frame].name)
