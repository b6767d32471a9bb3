"""A broken URDF is one ConfigError (exit 2) naming the file, the link or joint, the attribute and the value;
never another robot with exit 0 (issue 15, item 1), and never urdfdom's or MuJoCo's own lines on stderr
(item 7). The broken URDFs are biped130's, one text edit each."""

from __future__ import annotations

import math
import re
import subprocess
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from robots import BIPED130, BIPED130_DIR, WALK_4KMH

from gaitfix.errors import ConfigError
from gaitfix.model import load_robot
from gaitfix.model.body_frame import build_model
from gaitfix.model.urdf_check import check_model, check_urdf

URDF_TEXT = (BIPED130_DIR / "biped130.urdf").read_text()
THIGH_MASS = '<mass value="2.8" />'
THIGH_INERTIA = 'ixx="0.0096775" ixy="0" ixz="0" iyy="0.0096775" iyz="0" izz="0.004235"'
THIGH_COM = '<origin xyz="0.01 0 -0.112" rpy="0 0 0" />\n      <mass value="2.8" />'
KNEE_ORIGIN = '<origin xyz="0 0 -0.28" rpy="0 0 0" />'
HIP_PITCH_AXIS_LIMIT = '<axis xyz="0 1 0" />\n    <limit lower="-2" upper="0.6" effort="150" velocity="20" />'
EXTRA = "</robot>"

# (id, text in biped130.urdf, its replacement, fragments the one line must hold)
CASES = [
    ("mass with a comma", THIGH_MASS, '<mass value="2,8" />', ["link 'l_thigh'", '<mass value="2,8">', "not a number"]),
    ("mass nan", THIGH_MASS, '<mass value="nan" />', ["link 'l_thigh'", '<mass value="nan">']),
    ("mass inf", THIGH_MASS, '<mass value="inf" />', ["link 'l_thigh'", '<mass value="inf">']),
    ("mass overflowing", THIGH_MASS, '<mass value="1e999" />', ["link 'l_thigh'", '<mass value="1e999">', "not finite"]),
    ("mass negative", THIGH_MASS, '<mass value="-2.8" />', ["link 'l_thigh'", '<mass value="-2.8">', "negative"]),
    ("mass without value", THIGH_MASS, "<mass />", ["link 'l_thigh'", "<mass> has no value attribute"]),
    ("mass with a unit", THIGH_MASS, '<mass value="2.8kg" />', ["link 'l_thigh'", '<mass value="2.8kg">']),
    ("inertial without mass", THIGH_MASS, "", ["link 'l_thigh'", "<inertial> has no <mass>"]),
    ("inertia nan", THIGH_INERTIA, THIGH_INERTIA.replace('ixx="0.0096775"', 'ixx="nan"'),
     ["link 'l_thigh'", '<inertia ixx="nan">']),
    ("inertia moment missing", THIGH_INERTIA, THIGH_INERTIA.replace('ixx="0.0096775" ', ""),
     ["link 'l_thigh'", "<inertia> has no ixx attribute"]),
    ("inertia missing", f"<inertia {THIGH_INERTIA} />", "", ["link 'l_thigh'", "<inertial> has no <inertia>"]),
    ("inertia negative moment", THIGH_INERTIA, THIGH_INERTIA.replace('ixx="0.0096775"', 'ixx="-0.0096775"'),
     ["link 'l_thigh'", 'ixx="-0.0096775"', "not positive semi-definite"]),
    ("inertia product too large", THIGH_INERTIA, THIGH_INERTIA.replace('ixy="0"', 'ixy="0.02"'),
     ["link 'l_thigh'", 'ixy="0.02"', "not positive semi-definite"]),
    ("centre of mass with a comma", THIGH_COM, THIGH_COM.replace("-0.112", "-0,112"),
     ["link 'l_thigh'", '<inertial><origin xyz="0.01 0 -0,112">', "'-0,112' is not a number"]),
    ("joint origin nan", KNEE_ORIGIN, '<origin xyz="0 0 nan" rpy="0 0 0" />',
     ["joint 'l_knee'", '<origin xyz="0 0 nan">', "'nan'"]),
    ("joint origin of two numbers", KNEE_ORIGIN, '<origin xyz="0 -0.28" rpy="0 0 0" />',
     ["joint 'l_knee'", '<origin xyz="0 -0.28">', "2 numbers, not 3"]),
    ("joint rpy inf", KNEE_ORIGIN, '<origin xyz="0 0 -0.28" rpy="0 inf 0" />', ["joint 'l_knee'", '<origin rpy="0 inf 0">']),
    ("axis nan", HIP_PITCH_AXIS_LIMIT, HIP_PITCH_AXIS_LIMIT.replace('xyz="0 1 0"', 'xyz="0 nan 0"'),
     ["joint 'l_hip_pitch'", '<axis xyz="0 nan 0">']),
    ("axis zero", HIP_PITCH_AXIS_LIMIT, HIP_PITCH_AXIS_LIMIT.replace('xyz="0 1 0"', 'xyz="0 0 0"'),
     ["joint 'l_hip_pitch'", '<axis xyz="0 0 0">', "zero"]),
    ("limit nan", HIP_PITCH_AXIS_LIMIT, HIP_PITCH_AXIS_LIMIT.replace('lower="-2"', 'lower="nan"'),
     ["joint 'l_hip_pitch'", '<limit lower="nan">']),
    ("limit with a comma", HIP_PITCH_AXIS_LIMIT, HIP_PITCH_AXIS_LIMIT.replace('upper="0.6"', 'upper="0,6"'),
     ["joint 'l_hip_pitch'", '<limit upper="0,6">']),
    ("effort inf", HIP_PITCH_AXIS_LIMIT, HIP_PITCH_AXIS_LIMIT.replace('effort="150"', 'effort="inf"'),
     ["joint 'l_hip_pitch'", '<limit effort="inf">']),
    ("revolute without limit", HIP_PITCH_AXIS_LIMIT, '<axis xyz="0 1 0" />', ["joint 'l_hip_pitch'", "<limit>"]),
    ("unknown joint type", '<joint name="l_knee" type="revolute">', '<joint name="l_knee" type="hinge">',
     ["joint 'l_knee'", '<joint type="hinge">']),
    ("box of two numbers", '<box size="0.16 0.26 0.12" />', '<box size="0.16 0.26" />',
     ["link 'pelvis'", '<visual><geometry><box size="0.16 0.26">']),
    ("link child of two joints", EXTRA,
     '<joint name="extra" type="fixed"><parent link="torso"/><child link="l_thigh"/></joint></robot>',
     ["link 'l_thigh'", "child of two joints", "'l_hip_pitch'", "'extra'"]),
    ("links in a detached cycle", EXTRA,
     '<link name="a"><inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/>'
     '</inertial></link><link name="b"/><joint name="ab" type="fixed"><parent link="a"/><child link="b"/>'
     '</joint><joint name="ba" type="fixed"><parent link="b"/><child link="a"/></joint></robot>',
     ["link 'a'", "not in the tree", "'ab'", "'ba'", "cycle"]),
    ("detached link", EXTRA, '<link name="a"><inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0"'
     ' ixz="0" iyz="0"/></inertial></link></robot>', ["link 'a'", "not in the tree", "second root"]),
    ("missing child link", '<child link="l_thigh" />', '<child link="l_thighx" />',
     ["joint 'l_hip_pitch'", '<child link="l_thighx">', "no such link"]),
    ("missing parent link", '<parent link="l_thigh" />', '<parent link="l_thighx" />',
     ["joint 'l_knee'", '<parent link="l_thighx">', "no such link"]),
    ("link defined twice", '<link name="torso">', '<link name="pelvis">', ["link 'pelvis'", "defined twice"]),
    # Faults only urdfdom reports: its messages, captured, are the line (gaitfix.native_stderr).
    ("robot without name", '<robot name="biped130">', "<robot>", ["Pinocchio cannot read the URDF", "No name given"]),
    ("colour not a number", '<color rgba="0.7 0.7 0.75 1" />', '<color rgba="0.7 0.7 x 1" />',
     ["Pinocchio cannot read the URDF", "Material [body]", "[x]"]),
]


def zero_masses(text: str) -> str:
    return re.sub(r'<mass value="[^"]*"', '<mass value="0"', text)


def broken_config(folder, old: str, new: str) -> tuple:
    """biped130's config and URDF in ``folder``, the URDF with ``old`` replaced by ``new`` (once)."""
    assert old in URDF_TEXT, old
    urdf = folder / "biped130.urdf"
    urdf.write_text(URDF_TEXT.replace(old, new, 1))
    config = folder / "biped130.toml"
    config.write_text(BIPED130.read_text())
    return config, urdf


@pytest.mark.parametrize("old, new, fragments", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_a_broken_urdf_is_one_config_error_naming_what_and_where(tmp_path, old, new, fragments):
    config, urdf = broken_config(tmp_path, old, new)
    with pytest.raises(ConfigError) as raised:
        load_robot(config)
    message = str(raised.value)
    assert message.startswith(f"{urdf}: ") and "\n" not in message
    for fragment in fragments:
        assert fragment in message


def test_an_all_zero_mass_urdf_is_a_config_error(tmp_path):
    (tmp_path / "biped130.urdf").write_text(zero_masses(URDF_TEXT))
    (tmp_path / "biped130.toml").write_text(BIPED130.read_text())
    with pytest.raises(ConfigError, match="all 21 links have zero mass"):
        load_robot(tmp_path / "biped130.toml")


def test_massless_links_without_inertial_and_zero_inertias_are_legal(tmp_path):
    """Dummy links (no ``<inertial>``, or mass 0 and inertia 0) and point masses load as they are."""
    text = URDF_TEXT.replace(f"<inertia {THIGH_INERTIA} />",
                             '<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0" />')  # a point mass
    text = text.replace(EXTRA, '<link name="dummy"/><joint name="dummy_joint" type="fixed"><parent link="head"/>'
                               '<child link="dummy"/></joint></robot>')
    (tmp_path / "biped130.urdf").write_text(text)
    (tmp_path / "biped130.toml").write_text(BIPED130.read_text())
    assert math.isclose(load_robot(tmp_path / "biped130.toml").mass, 49.9)


# -- random numbers -----------------------------------------------------------------------------
NOT_NUMBERS = st.one_of(
    st.sampled_from(["nan", "NaN", "-nan", "inf", "-inf", "+inf", "Infinity", "1e999", "-1e400", "", " ", "1_0",
                     "0x10", "2.8.1", "--1", "1e", "e3", "2.8kg", "١٢"]),
    st.from_regex(r"\A-?[0-9]{1,3},[0-9]{1,3}\Z"),
    st.text(st.characters(blacklist_categories=["Cs"], blacklist_characters='"<>&\x00'), min_size=1, max_size=6)
    .filter(lambda s: not re.fullmatch(r"\s*[+-]?([0-9]+\.?[0-9]*|\.[0-9]+)([eE][+-]?[0-9]+)?\s*", s)),
)
PLACES = {  # where a bad number goes: (element path from the l_thigh link, attribute, component of a vector)
    "mass": ("inertial/mass", "value", None),
    "ixx": ("inertial/inertia", "ixx", None),
    "iyz": ("inertial/inertia", "iyz", None),
    "com": ("inertial/origin", "xyz", 1),
    "com rpy": ("inertial/origin", "rpy", 2),
}


def thigh_tree() -> tuple[ET.Element, ET.Element]:
    root = ET.fromstring(URDF_TEXT)
    return root, next(link for link in root.findall("link") if link.get("name") == "l_thigh")


@pytest.mark.slow
@settings(max_examples=150, deadline=None)
@given(bad=NOT_NUMBERS, place=st.sampled_from(sorted(PLACES)))
def test_any_non_number_or_non_finite_value_is_named(bad, place):
    root, thigh = thigh_tree()
    path, key, component = PLACES[place]
    element = thigh.find(path)
    if component is None:
        value = bad
    else:
        parts = element.get(key).split()
        parts[component] = bad
        value = " ".join(parts)
    element.set(key, value)
    with pytest.raises(ConfigError) as raised:
        check_urdf(root, "robot.urdf")
    message = str(raised.value)
    assert message.startswith("robot.urdf: link 'l_thigh': ") and f'{key}="{value}"' in message


principal = st.floats(0.0, 10.0, allow_subnormal=False)
angle = st.floats(-math.pi, math.pi)
coordinate = st.floats(-1.0, 1.0, allow_subnormal=False)


@pytest.mark.slow
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(mass=st.floats(0.0, 50.0, allow_subnormal=False), moments=st.tuples(principal, principal, principal),
       turn=st.tuples(angle, angle, angle), com=st.tuples(coordinate, coordinate, coordinate),
       com_rpy=st.tuples(angle, angle, angle), body_rpy=st.sampled_from([(0.0, 0.0, 0.0), (0.1, -0.2, 0.3)]))
def test_any_valid_inertial_loads_and_the_model_carries_it(tmp_path, mass, moments, turn, com, com_rpy, body_rpy):
    """No false fault: a positive semi-definite inertia, turned anyhow, at any centre of mass, passes both
    checks, and the model's total mass is the URDF's (also with a body frame)."""
    rotation = pin.rpy.rpyToMatrix(np.array(turn))
    tensor = rotation @ np.diag(moments) @ rotation.T
    root, thigh = thigh_tree()
    inertial = thigh.find("inertial")
    inertial.find("mass").set("value", repr(mass))
    inertial.find("origin").set("xyz", " ".join(map(repr, com)))
    inertial.find("origin").set("rpy", " ".join(map(repr, com_rpy)))
    for key, (i, j) in zip(("ixx", "ixy", "ixz", "iyy", "iyz", "izz"), [(0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)]):
        inertial.find("inertia").set(key, repr(float(tensor[i, j])))
    urdf = tmp_path / "robot.urdf"
    urdf.write_text(ET.tostring(root, encoding="unicode"))
    model = build_model(urdf, body_rpy, pin.JointModelFreeFlyer())
    assert math.isclose(sum(i.mass for i in model.inertias), 47.1 + mass, rel_tol=1e-12)


def test_a_model_that_is_not_the_urdfs_is_a_config_error():
    """check_model compares every joint's inertia with its links' (here a model urdfdom built with the
    thigh massless, as it does for mass="2,8", against the XML's 2.8 kg)."""
    root = ET.fromstring(URDF_TEXT)
    inertias = check_urdf(root, "biped130.urdf")
    model = pin.buildModelFromXML(URDF_TEXT.replace(THIGH_MASS, '<mass value="0" />'), pin.JointModelFreeFlyer())
    with pytest.raises(ConfigError, match=r"joint 'l_hip_pitch': Pinocchio's model carries 0 kg, .*'l_thigh'.* 2\.8 kg"):
        check_model(model, inertias, "biped130.urdf")
    model = pin.buildModelFromXML(URDF_TEXT, pin.JointModelFreeFlyer())
    check_model(model, inertias, "biped130.urdf")  # the same URDF: no fault
    model.inertias[3] = pin.Inertia(2.8, np.array([0.01, 0.0, -0.112]), np.diag([0.0096775, 0.0096775, 0.005]))
    with pytest.raises(ConfigError, match="another inertia"):
        check_model(model, inertias, "biped130.urdf")
    reduced = pin.buildModelFromXML(URDF_TEXT.replace("</robot>", '<link name="x"/><joint name="x" type="fixed">'
                                                                  '<parent link="head"/><child link="x"/></joint></robot>'))
    inertias["missing"] = inertias["head"]
    with pytest.raises(ConfigError, match="link 'missing': not in Pinocchio's model"):
        check_model(reduced, inertias, "biped130.urdf")


# -- the command line: exit 2, one line, nothing of urdfdom's or MuJoCo's ----------------------------
CLI_CASES = [c for c in CASES if c[0] in ("mass with a comma", "mass nan", "inertia negative moment", "joint origin nan",
                                           "link child of two joints", "links in a detached cycle",
                                           "missing parent link", "box of two numbers", "robot without name")]
NATIVE_TEXT = ("Error:", "at line", ".cpp", "urdf_parser", "Traceback")


def gaitfix(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "gaitfix.cli", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, timeout=300)


def assert_one_line(result, *fragments):
    lines = result.stderr.splitlines()
    assert result.returncode == 2, result.stderr
    assert len(lines) == 1, result.stderr
    for fragment in fragments:
        assert fragment in lines[0]
    assert not any(text in result.stderr for text in NATIVE_TEXT), result.stderr


@pytest.mark.slow
@pytest.mark.parametrize("old, new, fragments", [c[1:] for c in CLI_CASES], ids=[c[0] for c in CLI_CASES])
def test_compensate_with_a_broken_urdf_exits_2_with_one_line(tmp_path, old, new, fragments):
    config, urdf = broken_config(tmp_path, old, new)
    result = gaitfix("compensate", WALK_4KMH, "--robot", config, "-o", tmp_path / "out.csv")
    assert_one_line(result, str(urdf), *fragments)
    assert not (tmp_path / "out.csv").exists()


@pytest.mark.slow
def test_report_with_an_all_zero_mass_urdf_exits_2(tmp_path):
    (tmp_path / "biped130.urdf").write_text(zero_masses(URDF_TEXT))
    (tmp_path / "biped130.toml").write_text(BIPED130.read_text())
    result = gaitfix("report", WALK_4KMH, "--robot", tmp_path / "biped130.toml")
    assert_one_line(result, str(tmp_path / "biped130.urdf"), "zero mass")


@pytest.mark.slow
def test_init_robot_with_a_broken_urdf_exits_2_with_one_line(tmp_path):
    config, urdf = broken_config(tmp_path, THIGH_MASS, '<mass value="2,8" />')
    result = gaitfix("init-robot", urdf, "-o", tmp_path / "guess.toml")
    assert_one_line(result, str(urdf), "link 'l_thigh'", '<mass value="2,8">')


@pytest.mark.slow
def test_replay_quotes_mujoco_in_one_line(tmp_path):
    """MuJoCo rejects an inertia breaking the triangle inequality (which Pinocchio takes): its message,
    two lines of its own, is the one line."""
    triangle = THIGH_INERTIA.replace('izz="0.004235"', 'izz="0.04"')
    config, urdf = broken_config(tmp_path, THIGH_INERTIA, triangle)
    result = gaitfix("replay", WALK_4KMH, "--robot", config)
    assert_one_line(result, str(urdf), "MuJoCo cannot compile the URDF", "A + B >= C", "l_thigh")


# -- URDFs in the wild --------------------------------------------------------------------------
KNOWN_BROKEN = {  # example-robot-data URDFs gaitfix rejects, and why
    "romeo_laas_small.urdf": "link 'body': <inertia",  # principal moments -0.0213, 0.0521, 0.099 kg·m²
    "ur3.urdf": "no <link>",  # a xacro wrapper, no robot name: urdfdom rejects it too
}


def published_urdfs():
    import test_other_robots

    robots = test_other_robots.example_robot_data_dir()
    return sorted(robots.rglob("*.urdf")) if robots is not None else []


@pytest.mark.slow
@pytest.mark.skipif(not published_urdfs(), reason="example-robot-data is not installed")
@pytest.mark.parametrize("body_rpy", [(0.0, 0.0, 0.0), (0.0, 0.0, math.pi)], ids=["as drawn", "body frame turned"])
def test_every_published_urdf_loads_unless_it_is_broken(capfd, body_rpy):
    """All example-robot-data URDFs (Talos, iCub, Romeo, G1, …: dummy links, missing ``<inertial>``,
    tiny and degenerate inertias, transmissions) load as they are, with a body frame too, and print
    nothing; the known broken ones are one line."""
    for urdf in published_urdfs():
        if urdf.name in KNOWN_BROKEN:
            with pytest.raises(ConfigError, match=re.escape(KNOWN_BROKEN[urdf.name])):
                build_model(urdf, body_rpy, pin.JointModelFreeFlyer())
            continue
        model = build_model(urdf, body_rpy, pin.JointModelFreeFlyer())
        direct = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
        assert math.isclose(sum(i.mass for i in model.inertias), sum(i.mass for i in direct.inertias), rel_tol=1e-12)
    assert capfd.readouterr().err == ""
