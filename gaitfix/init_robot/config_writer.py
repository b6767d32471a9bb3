"""``gaitfix init-robot``: a robot config guessed from a URDF alone, every guess commented.

The legs come from :mod:`gaitfix.init_robot.legs`, the robot's forward and up
(``body_rpy``) from :mod:`gaitfix.init_robot.axes`, the soles from
:mod:`gaitfix.init_robot.soles`. When the root link is not x forward, z up,
the legs and soles are searched again in the body frame, so that the sole
frames, rectangles and foot spacing are the body frame's. The guess is then loaded as a
:class:`~gaitfix.model.robot.Robot` before anything is written: that checks
every name the same way ``load_robot`` will, finds the knees by the rule of
docs/robot-config.md (so the knee written is the one gaitfix would find), and
solves the standard posture (its knee bend goes into a comment; if it fails,
a warning says so).

Standard posture values: ``body_height`` is the default (92 % of the
straight-leg height), ``foot_spacing`` the soles' lateral distance at q = 0
(the legs hang as the URDF draws them; for G1 that is 0.237 m where the hip
joints are 0.129 m apart). Non-leg joints stay at 0 unless 0 is outside
their limits, then they take the nearest limit.
"""

from __future__ import annotations

import json
import os
import textwrap
from dataclasses import dataclass
from pathlib import Path

import pinocchio as pin

from gaitfix import __version__
from gaitfix.errors import ConfigError, InputError
from gaitfix.init_robot.axes import find_axes
from gaitfix.init_robot.legs import find_legs
from gaitfix.init_robot.soles import MeshResolver, find_sole, foot_points
from gaitfix.io.atomic import atomic_write
from gaitfix.io.inputs import check_regular, not_regular_message
from gaitfix.kinematics.standard_posture import standard_posture
from gaitfix.model.body_frame import build_model, is_identity
from gaitfix.model.config import DEFAULT_FRICTION, SIDES, LegConfig, RobotConfig
from gaitfix.model.robot import STRAIGHT_LEG_HEIGHT_FRACTION, Robot, joint_axis

WIDTH = 100
"""Comment lines are wrapped at this many characters."""


@dataclass(frozen=True)
class RobotGuess:
    """A guessed robot config.

    Attributes:
        text: The TOML file's content.
        robot: The guess loaded as a Robot (its ``config.source`` is the TOML's path).
        warnings: What the user must check, also written as ``# CHECK:`` lines.
    """

    text: str
    robot: Robot
    warnings: tuple[str, ...]

    def summary(self) -> str:
        """A few lines naming what was found."""
        lines = [f"robot {self.robot.name}: {self.robot.mass:.2f} kg"]
        for side, leg in self.robot.legs.items():
            config = self.robot.config.legs[side]
            x0, x1, y0, y1 = config.sole_rect
            lines.append(f"{side:5s} leg {leg.joint_names[0]} .. {leg.joint_names[-1]}, knee {leg.knee}, "
                         f"sole {config.sole_link} {x1 - x0:.3f} x {y1 - y0:.3f} m")
        return "\n".join(lines)


def _read_urdf(urdf: Path, body_rpy=(0.0, 0.0, 0.0)):
    """The URDF parsed by yourdfpy (no meshes) and as a fixed-base Pinocchio model (with the body frame
    of ``body_rpy`` above its root link when not zero: :mod:`gaitfix.model.body_frame`)."""
    import yourdfpy

    source = str(urdf)
    check_regular(urdf, lambda kind: InputError(f"{urdf}: {not_regular_message(kind)}"))
    if not urdf.is_file():
        raise InputError(f"{urdf}: URDF not found")
    model = build_model(urdf, body_rpy)  # first: the URDF checked (gaitfix.model.urdf_check) before yourdfpy reads it
    try:
        parsed = yourdfpy.URDF.load(source, build_scene_graph=False, load_meshes=False, load_collision_meshes=False)
    except Exception as exc:  # lxml and yourdfpy raise their own types on bad files
        raise ConfigError(f"cannot read the URDF: {type(exc).__name__}: {exc}", source) from None
    return parsed, model


def guess_config(urdf: str | os.PathLike, out: str | os.PathLike) -> RobotGuess:
    """Guess the robot config of ``urdf``, to be written at ``out`` (paths in it are relative to ``out``).

    Raises:
        InputError: no such URDF.
        ConfigError: unreadable URDF; no two 6-joint legs.
    """
    urdf, out = Path(urdf), Path(out)
    parsed, model = _read_urdf(urdf)
    child_link = {j.name: j.child for j in parsed.robot.joints}
    legs = find_legs(model, child_link, str(urdf))
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    ros = tuple(Path(d) for d in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if d)
    resolver = MeshResolver(urdf, ros)
    uris = {s.geometry.mesh.filename for link in parsed.robot.links for s in (*link.collisions, *link.visuals)
            if s.geometry.mesh is not None}
    unresolved = sorted(u for u in uris if resolver.resolve(u) is None)
    axes = find_axes(
        {side: data.oMi[model.getJointId(legs[side].joints[0])].translation for side in SIDES},
        {side: legs[side].foot_position for side in SIDES},
        {side: foot_points(parsed.link_map, model, data, legs[side].ankle_id, resolver)[0] for side in SIDES},
        legs["left"].named,
    )
    if not is_identity(axes.rpy):  # the legs and soles again, in the body frame
        model = build_model(urdf, axes.rpy)  # read once already: only the body frame is new
        legs = find_legs(model, child_link, str(urdf))
        data = model.createData()
        pin.framesForwardKinematics(model, data, pin.neutral(model))
    soles = {side: find_sole(legs[side], parsed.link_map, model, data, resolver) for side in SIDES}
    leg_joints = {name for leg in legs.values() for name in leg.joints}
    posture = {name: _nearest_to_zero(model, name) for name in model.names[1:]
               if name not in leg_joints and model.joints[model.getJointId(name)].nq == 1}
    config = RobotConfig(
        source=out,
        name=parsed.robot.name or urdf.stem,
        urdf=urdf.resolve(),
        package_dirs=tuple(resolver.used_dirs),
        root_joint="urdf" if model.joints[1].shortname() == "JointModelFreeFlyer" else "free-flyer",
        legs={side: LegConfig(legs[side].joints, None, s.sole_link, s.sole_offset, s.sole_rpy, s.sole_rect)
              for side, s in soles.items()},
        body_rpy=axes.rpy,
        friction=DEFAULT_FRICTION,
        posture={name: angle for name, angle in posture.items() if angle != 0.0},
        foot_spacing=float(soles["left"].position[1] - soles["right"].position[1]),
    )
    robot = Robot(config)
    writer = _Writer(robot, urdf, out)
    writer.header(_root_link(parsed), model, data, soles, unresolved, len(uris))
    writer.robot_section(parsed.robot.name, len(uris) - len(unresolved), axes)
    for side in SIDES:
        writer.leg_section(side, legs[side], soles[side])
    writer.rest(sorted(set(posture) - set(config.posture)))
    return RobotGuess("\n".join(writer.lines) + "\n", robot, tuple(writer.warnings))


def write_config(urdf: str | os.PathLike, out: str | os.PathLike, force: bool = False) -> RobotGuess:
    """:func:`guess_config`, then write the TOML to ``out`` (atomically, creating its folder).

    Raises:
        InputError: ``out`` exists and ``force`` is false, or cannot be written.
    """
    out = Path(out)
    if out.exists() and not force:
        raise InputError(f"{out}: exists; remove it or pass --force to replace it")
    guess = guess_config(urdf, out)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        with atomic_write(out) as f:
            f.write(guess.text)
    except OSError as error:
        raise InputError(f"{out}: cannot write: {error.strerror or error}") from None
    return guess


def _root_link(parsed) -> str:
    children = {j.child for j in parsed.robot.joints}
    return next(link.name for link in parsed.robot.links if link.name not in children)


def _nearest_to_zero(model: pin.Model, name: str) -> float:
    """0, or the nearest limit of a 1-DoF joint whose range excludes 0 [rad or m]."""
    joint = model.joints[model.getJointId(name)]
    lower, upper = model.lowerPositionLimit[joint.idx_q], model.upperPositionLimit[joint.idx_q]
    return float(min(max(0.0, lower), upper)) if lower <= upper else 0.0


def _number(value: float, digits: int = 5) -> str:
    text = repr(round(float(value), digits))
    return "0.0" if text == "-0.0" else text


def _array(values, digits: int = 5) -> str:
    return "[" + ", ".join(_number(v, digits) for v in values) + "]"


class _Writer:
    """Collects the TOML lines and the warnings."""

    def __init__(self, robot: Robot, urdf: Path, out: Path):
        self.robot, self.urdf, self.base = robot, urdf, out.resolve().parent
        self.lines: list[str] = []
        self.warnings: list[str] = []
        try:
            self.standard, self.standard_error = standard_posture(robot), None
        except ConfigError as error:
            self.standard, self.standard_error = None, error.message

    def comment(self, text: str, check: bool = False) -> None:
        if check:
            self.warnings.append(text)
            text = "CHECK: " + text
        self.lines += textwrap.wrap(text, WIDTH, initial_indent="# ", subsequent_indent="#   " if check else "# ")

    def key(self, name: str, value: str, comment: str | None = None) -> None:
        if comment:
            self.comment(comment)
        self.lines.append(f"{name} = {value}")

    def path(self, path: Path) -> str:
        """``path`` relative to the config, or absolute when they share only the root."""
        path = path.resolve()
        shared = os.path.commonpath([path, self.base]) != path.anchor
        return os.path.relpath(path, self.base) if shared else str(path)

    def header(self, root: str, model: pin.Model, data: pin.Data, soles: dict, unresolved: list[str],
               meshes: int) -> None:
        robot = self.robot
        self.comment(f"Robot config for {robot.name}, written by `gaitfix init-robot {self.urdf.name}` (gaitfix "
                     f"{__version__}) from the URDF alone. Every value is a guess; the comment above it says how it "
                     "was found. Check them, the CHECK lines first, and edit what is wrong (keys: robot-config.md).")
        self.lines.append("#")
        ground = min(s.position[2] for s in soles.values())
        links = [f for f in range(len(model.frames)) if model.frames[f].type == pin.FrameType.BODY]
        top = max(links, key=lambda f: data.oMf[f].translation[2])
        self.comment(f"The URDF: {robot.mass:.2f} kg, {model.njoints - 1} moving joints. At q = 0 (legs straight) "
                     f"the root link {root} is {-ground:.3f} m above the soles and the highest frame "
                     f"({model.frames[top].name}) {data.oMf[top].translation[2] - ground:.3f} m.")
        if not 1.0 <= robot.mass <= 500.0:
            self.comment(f"a total mass of {robot.mass:.3g} kg is unusual for a humanoid: are the URDF's units "
                         "kg and m?", True)
        if ground > -0.1:
            self.comment("the soles are not below the root link at q = 0: is the root link the pelvis?", True)
        if unresolved:
            self.comment(f"{len(unresolved)} of {meshes} mesh files not found (e.g. {unresolved[0]}); add their "
                         "package folders to package_dirs or ROS_PACKAGE_PATH", True)

    def robot_section(self, urdf_name: str | None, resolved: int, axes) -> None:
        config = self.robot.config
        self.lines += ["", "[robot]"]
        self.key("name", json.dumps(config.name), "the URDF's robot name" if urdf_name else "the URDF's file name")
        urdf = self.path(config.urdf)
        self.key("urdf", json.dumps(urdf), "absolute: no folder in common with this file" if os.path.isabs(urdf)
                 else "relative to this file")
        dirs = ", ".join(json.dumps(self.path(d)) for d in config.package_dirs)
        self.key("package_dirs", f"[{dirs}]", f"the folders where the URDF's {resolved} package:// mesh files were "
                 "found" if dirs else "the URDF needs no package folder")
        self.key("root_joint", json.dumps(config.root_joint), "the URDF has its own floating root joint"
                 if config.root_joint == "urdf" else "the URDF's root link has no floating joint: gaitfix adds one")
        self.key("body_rpy", _array(config.body_rpy, 15), "the body frame (x forward, y left, z up: the pattern's) "
                 f"in the root link's frame [rad], {axes.describe()}: {axes.note}")
        for warning in axes.warnings:
            self.comment(warning, True)

    def leg_section(self, side: str, found, sole) -> None:
        robot, leg, config = self.robot, self.robot.legs[side], self.robot.config.legs[side]
        self.lines += ["", f"[legs.{side}]"]
        self.key("joints", "[" + ", ".join(json.dumps(j) for j in leg.joint_names) + "]",
                 f"{leg.joint_names[0]} .. {leg.joint_names[-1]} (to {found.foot_link}): an unbranched chain of "
                 f"6 joints ending in a leaf; {found.side_reason}")
        if found.side_check:
            self.comment(found.side_check, True)
        data = robot.model.createData()
        pin.forwardKinematics(robot.model, data, pin.neutral(robot.model))
        knee_id = leg.joint_ids[leg.knee_index]
        axis = data.oMi[knee_id].rotation @ joint_axis(robot.model, knee_id)
        bend = ""
        if self.standard is not None:
            bend = f"; bent {self.standard.q[leg.idx_q[leg.knee_index]]:+.2f} rad at the standard posture"
        self.key("knee", json.dumps(leg.knee), f"joint {leg.knee_index + 1} of 6, axis ({axis[0]:+.2f}, "
                 f"{axis[1]:+.2f}, {axis[2]:+.2f}) at q = 0: the middle joint whose axis is closest to lateral "
                 f"(robot-config.md){bend}")
        if abs(axis[1]) < 0.7:
            self.comment(f"the {side} knee's axis is not lateral at q = 0: name the joint that bends the leg", True)
        self.key("sole_link", json.dumps(config.sole_link), sole.frame_note)
        self.key("sole_offset", _array(config.sole_offset), "sole frame origin in sole_link's frame [m]")
        self.key("sole_rpy", _array(config.sole_rpy), "makes the sole frame's axes the body frame's at q = 0 "
                 "(level, x forward: the URDF's zero is taken as feet flat) [rad]")
        self.key("sole_rect", _array(config.sole_rect, 4),
                 f"x_min, x_max, y_min, y_max in the sole frame [m]: {sole.rect_note}")
        for warning in sole.warnings:
            self.comment(f"{side} foot: {warning}", True)

    def rest(self, zero_joints: list[str]) -> None:
        robot, config = self.robot, self.robot.config
        self.lines += ["", "[contact]"]
        self.key("friction", _number(config.friction),
                 "Coulomb coefficient sole/ground (gaitfix's default): set your floor's")
        self.lines += ["", "[posture]"]
        self.comment("nominal angles [rad] of the non-leg joints. Not listed, at 0 (arms straight down may touch "
                     f"the body): {', '.join(zero_joints) or 'none'}")
        for name, angle in config.posture.items():
            self.key(name, repr(angle), "0 is outside its limits: the nearest limit (all its digits, so as not "
                     "to be rounded beyond it)")
        self.lines += ["", "[standard]"]
        if self.standard_error is not None:
            self.comment(f"the standard posture cannot be solved ({self.standard_error}): lower body_height", True)
        height = STRAIGHT_LEG_HEIGHT_FRACTION * robot.straight_leg_height
        hips = abs(robot.hip_position("left")[1] - robot.hip_position("right")[1])
        self.key("body_height", _number(height, 4), "body frame (root link) origin height at the standard posture "
                 "[m]: "
                 f"{STRAIGHT_LEG_HEIGHT_FRACTION:.0%} of the straight-leg height {robot.straight_leg_height:.4f} m "
                 "(gaitfix's default); lower it for a more crouched gait")
        self.key("foot_spacing", _number(config.foot_spacing, 4), "lateral distance of the sole frames [m]: theirs "
                 f"at q = 0, the legs hanging as the URDF draws them (the hips are {hips:.4f} m apart)")
