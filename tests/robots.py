"""Robots and patterns shared by the tests (imported by conftest.py)."""

from __future__ import annotations

import shutil
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
BIPED130_DIR = ROOT / "samples" / "robots" / "biped130"
BIPED130 = BIPED130_DIR / "biped130.toml"
PATTERNS = ROOT / "samples" / "patterns"
WALK_4KMH = PATTERNS / "biped130_walk_4kmh.csv"

LEG_LINK_PREFIXES = ("l_hip", "r_hip", "l_thigh", "r_thigh", "l_shin", "r_shin", "l_ankle", "r_ankle", "l_foot", "r_foot")


def copy_biped130(folder: Path, urdf_edit=None, config_text: str | None = None) -> Path:
    """A copy of biped130 in ``folder``; ``urdf_edit(tree)`` may change the URDF first.

    Returns the path of the copied config.
    """
    tree = ET.parse(BIPED130_DIR / "biped130.urdf")
    if urdf_edit is not None:
        urdf_edit(tree)
    tree.write(folder / "biped130.urdf")
    config = folder / "biped130.toml"
    if config_text is None:
        shutil.copy(BIPED130, config)
    else:
        config.write_text(config_text)
    return config


def scale_leg_masses(factor: float):
    """A URDF edit multiplying every leg link's mass and inertia by ``factor``."""

    def edit(tree: ET.ElementTree) -> None:
        for link in tree.getroot().iter("link"):
            if not link.get("name", "").startswith(LEG_LINK_PREFIXES):
                continue
            inertial = link.find("inertial")
            if inertial is None:
                continue
            mass = inertial.find("mass")
            mass.set("value", repr(float(mass.get("value")) * factor))
            inertia = inertial.find("inertia")
            for key, value in inertia.attrib.items():
                inertia.set(key, repr(float(value) * factor))

    return edit


def add_thigh_pad(tree) -> None:
    """A URDF edit: a 0.9 kg pad on a revolute joint of its own (skewed axis) hanging from the left thigh,
    a branch of the leg chain."""
    root = tree.getroot()
    link = ET.SubElement(root, "link", name="l_thigh_pad")
    inertial = ET.SubElement(link, "inertial")
    ET.SubElement(inertial, "origin", xyz="0.02 0.03 -0.05", rpy="0 0 0")
    ET.SubElement(inertial, "mass", value="0.9")
    ET.SubElement(inertial, "inertia", ixx="0.001", ixy="0", ixz="0", iyy="0.002", iyz="0", izz="0.0015")
    joint = ET.SubElement(root, "joint", name="l_thigh_pad_joint", type="revolute")
    ET.SubElement(joint, "parent", link="l_thigh")
    ET.SubElement(joint, "child", link="l_thigh_pad")
    ET.SubElement(joint, "origin", xyz="0.05 0.04 -0.12", rpy="0.3 -0.2 0.5")
    ET.SubElement(joint, "axis", xyz="0 0.6 0.8")
    ET.SubElement(joint, "limit", lower="-1", upper="1", effort="10", velocity="10")


def turn_root_frame(rotation: np.ndarray):
    """A URDF edit turning the root link's frame by ``rotation`` (3, 3), the new axes in the old ones,
    with everything the root link carries (inertial, shapes, child joints) re-expressed in it: the same
    robot, drawn with other root axes."""
    import pinocchio as pin

    def origin_of(element: ET.Element) -> pin.SE3:
        origin = element.find("origin")
        if origin is None:
            return pin.SE3.Identity()
        rpy = np.array([float(v) for v in origin.get("rpy", "0 0 0").split()])
        xyz = np.array([float(v) for v in origin.get("xyz", "0 0 0").split()])
        return pin.SE3(pin.rpy.rpyToMatrix(rpy), xyz)

    def set_origin(element: ET.Element, placement: pin.SE3) -> None:
        origin = element.find("origin")
        if origin is None:
            origin = ET.SubElement(element, "origin")
        origin.set("xyz", " ".join(repr(float(v)) for v in placement.translation))
        origin.set("rpy", " ".join(repr(float(v)) for v in pin.rpy.matrixToRpy(placement.rotation)))

    def edit(tree: ET.ElementTree) -> None:
        robot = tree.getroot()
        children = {j.find("child").get("link") for j in robot.iter("joint")}
        root = next(link for link in robot.iter("link") if link.get("name") not in children)
        new_in_old = pin.SE3(np.asarray(rotation, float), np.zeros(3))
        carried = [e for e in root if e.tag in ("inertial", "visual", "collision")]
        carried += [j for j in robot.iter("joint") if j.find("parent").get("link") == root.get("name")]
        for element in carried:
            set_origin(element, new_in_old.actInv(origin_of(element)))

    return edit


def moved_pattern(pattern, angle: float, shift=(0.0, 0.0)):
    """The whole pattern rotated by ``angle`` [rad] about z through the origin, then shifted by ``shift`` (2,) [m].

    Points (ZMP, body, feet) are rotated and shifted, vectors (pendulum, declared force and moment)
    only rotated, yaws turned by ``angle``.
    """
    c, s = np.cos(angle), np.sin(angle)
    columns = dict(pattern.columns)
    points = ("zmp", "zmp0", "body", "lfoot", "rfoot")
    vectors = {"pend": ("pend_x", "pend_y"), "mdfd_f": ("mdfd_fx", "mdfd_fy"), "mdfd_m": ("mdfd_mx", "mdfd_my")}
    for prefix in (*points, *vectors):
        nx, ny = vectors.get(prefix, (f"{prefix}_x", f"{prefix}_y"))
        if nx not in columns:
            continue
        offset = shift if prefix in points else (0.0, 0.0)
        x, y = columns[nx], columns[ny]
        columns[nx], columns[ny] = c * x - s * y + offset[0], s * x + c * y + offset[1]
        if f"{prefix}_yaw" in columns:
            columns[f"{prefix}_yaw"] = columns[f"{prefix}_yaw"] + angle
    return pattern.from_columns(columns, pattern.source)


# -- fixtures (re-exported by conftest.py) ------------------------------------
import pytest  # noqa: E402

from gaitfix.kinematics.standard_posture import standard_posture


@pytest.fixture(scope="session")
def biped130():
    """The sample robot."""
    from gaitfix.model import load_robot

    return load_robot(BIPED130)


@pytest.fixture(scope="session")
def massless_legs_robot(tmp_path_factory):
    """biped130 with every leg link's mass and inertia scaled by 1e-6."""
    from gaitfix.model import load_robot

    folder = tmp_path_factory.mktemp("massless")
    return load_robot(copy_biped130(folder, scale_leg_masses(1e-6)))


def standing_pattern_of(robot, duration: float = 0.5, dt: float = 0.005):
    """The robot standing still at its standard posture, ZMP under the CoM."""
    from gaitfix.pattern.columns import FOOT_PREFIX, POSE_SUFFIXES
    from gaitfix.pattern.gait_pattern import GaitPattern

    standard = standard_posture(robot)
    n = int(round(duration / dt)) + 1
    cols = {"t": np.arange(n) * dt, "zmp_x": np.full(n, standard.com[0]), "zmp_y": np.full(n, standard.com[1])}
    pose = dict(zip(POSE_SUFFIXES, [*standard.body_position, 0.0, 0.0, 0.0]))
    cols.update({f"body_{k}": np.full(n, v) for k, v in pose.items()})
    for side, prefix in FOOT_PREFIX.items():
        pose = dict(zip(POSE_SUFFIXES, [*standard.feet[side], 0.0, 0.0, 0.0]))
        cols.update({f"{prefix}_{k}": np.full(n, v) for k, v in pose.items()})
    cols["lfoot_contact"] = np.ones(n)
    cols["rfoot_contact"] = np.ones(n)
    return GaitPattern.from_columns(cols, source="standing")


@pytest.fixture
def standing_pattern(biped130):
    """biped130 standing still for 0.5 s at 200 Hz."""
    return standing_pattern_of(biped130)


@pytest.fixture(scope="session")
def walk_pattern():
    """The shipped 4 km/h sample walk."""
    from gaitfix.io import read_pattern

    return read_pattern(WALK_4KMH)


@pytest.fixture(scope="session")
def knee_walk(biped130, walk_pattern):
    """The shipped 4 km/h sample walk, knee-compensated."""
    from gaitfix.compensation.knee.stage import compensate_knee

    return compensate_knee(biped130, walk_pattern)


def sha256(path) -> str:
    """The SHA-256 of a file's bytes, in hex (computed here, independently of gaitfix's own hashing)."""
    import hashlib

    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


ROMEO_URDF = "romeo_description/urdf/romeo_small.urdf"
ALEXANDER_URDF = "alexander_description/urdf/alexander_v1.lowerBodyOnly.urdf"
PLACO = ROOT / "tests" / "data" / "placo"


def init_robot_config(folder: Path, urdf: Path) -> Path:
    """The config ``gaitfix init-robot URDF`` writes, unedited, in ``folder`` (Romeo and Alexander of
    example-robot-data need no edit: their URDFs are x forward, z up, with 6-joint legs)."""
    from gaitfix.init_robot.config_writer import write_config

    config = folder / f"{urdf.stem}.toml"
    write_config(urdf, config)
    return config


def knee_inputs(folder: Path, robots_dir: Path | None) -> dict[str, tuple[Path, Path]]:
    """Walking patterns of every robot and generator the knee stage's default is judged on (issue 14):
    name to (pattern, config). gaitfix's own walks (biped130's samples; Talos, G1, Romeo, Alexander at
    1.5 km/h, 6 steps, written into ``folder``) and PlaCo's (CoM input and whole-body IK,
    ``tests/data/placo``); without example-robot-data (``robots_dir`` None) biped130's only."""
    from gaitfix import generate_walk, load_robot
    from gaitfix.io import write_pattern

    inputs = {f"biped130 {path.stem.removeprefix('biped130_')}": (path, BIPED130)
              for path in sorted(PATTERNS.glob("biped130_walk_*.csv"))}
    configs = {"biped130": BIPED130}
    if robots_dir is not None:
        from test_other_robots import g1_toml, talos_toml

        for name, text in (("talos", talos_toml), ("g1", g1_toml)):
            configs[name] = folder / f"{name}.toml"
            configs[name].write_text(text(robots_dir))
        configs["romeo"] = init_robot_config(folder, robots_dir / ROMEO_URDF)
        configs["alexander"] = init_robot_config(folder, robots_dir / ALEXANDER_URDF)
        for name in ("talos", "g1", "romeo", "alexander"):
            path = folder / f"{name}_walk.csv"
            write_pattern(generate_walk(load_robot(configs[name]), speed_kmh=1.5, steps=6), path)
            inputs[f"{name} walk"] = (path, configs[name])
    for path in sorted(PLACO.glob("*.csv")):
        robot = path.stem.split("_")[0]
        if robot in configs:
            inputs[f"placo {path.stem}"] = (path, configs[robot])
    return inputs


@pytest.fixture(scope="session")
def long_walk(biped130, tmp_path_factory):
    """A 200-step walk of biped130 at 3 km/h (70 s, 14 000 samples) alone in a folder: seconds of compensate or
    report, for interrupting them mid-run."""
    from gaitfix.generate.walk import generate_walk
    from gaitfix.io import write_pattern

    path = tmp_path_factory.mktemp("long") / "long.csv"
    write_pattern(generate_walk(biped130, speed_kmh=3.0, steps=200), path)
    return path


def stair_climb(pattern, rise: float):
    """``pattern`` (a flat walk) made into a stair climb: each footstep after the first stance one stair of
    ``rise`` [m] above the one before it (in time order, either foot), the swinging foot rising from its stair to
    the one it lands on with a smoothstep over its swing, the body with it from the swinging foot's stair to the
    stance foot's (no jump, no kink); no ``zmp_z`` (the surface under the ZMP,
    :func:`gaitfix.pattern.surfaces.zmp_height`). The pattern's cart-table planner knew nothing of the climb:
    the hard case of issue 17."""
    from gaitfix.pattern.contract import contact_phase_starts

    t, n = pattern.t, len(pattern)
    prefixes = ("lfoot", "rfoot")
    touchdowns = sorted((int(k), prefix) for prefix in prefixes
                        for k in np.unique(contact_phase_starts(pattern.columns[f"{prefix}_contact"])) if k > 0)
    level = {prefix: np.zeros(n) for prefix in prefixes}  # the stair each foot last stood on or lands on next
    for stair, (k, prefix) in enumerate(touchdowns, start=1):
        level[prefix][k:] = stair * rise
    offset = {prefix: level[prefix].copy() for prefix in prefixes}
    body = np.zeros(n)
    swings = []
    for prefix in prefixes:
        contact = pattern.columns[f"{prefix}_contact"] > 0.5
        lift = np.flatnonzero(~contact & np.concatenate([[False], contact[:-1]]))
        for k in lift.tolist():
            stop = k + int(np.argmax(contact[k:])) if contact[k:].any() else n
            swings.append((k, stop, prefix))
    body_level = 0.0
    for k, stop, prefix in sorted(swings):
        other = prefixes[1 - prefixes.index(prefix)]
        before, after, stance = level[prefix][k - 1], level[prefix][min(stop, n - 1)], level[other][k]
        s = (t[k:stop] - t[k - 1]) / (t[min(stop, n - 1)] - t[k - 1])
        smooth = s * s * (3 - 2 * s)
        offset[prefix][k:stop] = before + (after - before) * smooth
        body[k:stop] = body_level + (stance - body_level) * smooth
        body[stop:] = body_level = stance
    return pattern.with_columns(lfoot_z=pattern.columns["lfoot_z"] + offset["lfoot"],
                                rfoot_z=pattern.columns["rfoot_z"] + offset["rfoot"],
                                body_z=pattern.columns["body_z"] + body)


def slope_climb(pattern, degrees: float):
    """``pattern`` (a straight flat walk along x) made into a walk up a slope of ``degrees`` rising along x: every
    height (soles, body) plus ``x tan α``, the soles pitched by −α (toes up) in contact and in the air, the body
    upright; no ``zmp_z`` (the surface under the ZMP)."""
    rise = np.tan(np.radians(degrees))
    updates = {f"{prefix}_z": pattern.columns[f"{prefix}_z"] + rise * pattern.columns[f"{prefix}_x"]
               for prefix in ("body", "lfoot", "rfoot")}
    updates.update({f"{prefix}_pitch": pattern.columns[f"{prefix}_pitch"] - np.radians(degrees)
                    for prefix in ("lfoot", "rfoot")})
    return pattern.with_columns(**updates)
