"""The robot: a Pinocchio model with a floating root, two legs and their sole frames.

:func:`load_robot` reads a robot config (``docs/robot-config.md``), builds the
URDF through Pinocchio with exactly one free-flyer root, checks every name
the config uses, adds one operational frame per sole, and solves the
standard posture (docs/method.md, "Words").

Configuration vectors follow Pinocchio: ``q = [x, y, z, qx, qy, qz, qw,
joints…]`` (nq), velocities ``v = [v_lin, ω, joint rates…]`` (nv), both in
the body frame's local frame for the free-flyer part. The body frame is the
root link's, turned by the config's ``body_rpy`` when the URDF's root link is
not x forward, z up (:mod:`gaitfix.model.body_frame`).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np
import pinocchio as pin

from gaitfix.errors import ConfigError, NameNotFound
from gaitfix.model.body_frame import read_urdf
from gaitfix.model.config import SIDES, LegConfig, RobotConfig, load_config

STRAIGHT_LEG_HEIGHT_FRACTION = 0.92
"""Default standard body height as a fraction of the straight-leg height."""


@dataclass(frozen=True)
class Leg:
    """One leg resolved against the Pinocchio model.

    Attributes:
        side: ``"left"`` or ``"right"``.
        joint_names: The six joints, hip first.
        joint_ids: Their Pinocchio joint indices.
        idx_q: Their indices in the configuration vector, shape (6,).
        idx_v: Their indices in the velocity vector, shape (6,).
        knee: Knee joint name; ``knee_index`` is its position in the chain (0–5).
        sole_frame: Pinocchio frame id of the sole frame.
        sole_rect: ``(x_min, x_max, y_min, y_max)`` in the sole frame [m].
    """

    side: str
    joint_names: tuple[str, ...]
    joint_ids: tuple[int, ...]
    idx_q: np.ndarray
    idx_v: np.ndarray
    knee: str
    knee_index: int
    sole_frame: int
    sole_rect: tuple[float, float, float, float]

    @property
    def sole_corners(self) -> np.ndarray:
        """Sole rectangle corners in the sole frame [m], shape (4, 3), counter-clockwise."""
        x0, x1, y0, y1 = self.sole_rect
        return np.array([[x0, y0, 0.0], [x1, y0, 0.0], [x1, y1, 0.0], [x0, y1, 0.0]])


def _build_model(config: RobotConfig) -> pin.Model:
    """Pinocchio model of the URDF with exactly one floating root, whose frame is the body frame
    (:mod:`gaitfix.model.body_frame`: the URDF as it is when ``body_rpy`` is zero)."""
    source = str(config.source)
    if not config.urdf.is_file():
        raise ConfigError(f"URDF {config.urdf} not found", source, "robot.urdf")
    urdf = read_urdf(config.urdf, config.body_rpy)  # checked: gaitfix.model.urdf_check
    fixed = urdf.build()
    has_floating_root = fixed.njoints > 1 and fixed.joints[1].shortname() == "JointModelFreeFlyer"
    if has_floating_root:
        return fixed  # the URDF's own floating root; never add a second one
    if config.root_joint == "urdf":
        raise ConfigError(
            'root_joint = "urdf" but the URDF has no floating root joint; use "free-flyer"',
            source,
            "robot.root_joint",
        )
    return urdf.build(pin.JointModelFreeFlyer())


class Robot:
    """A humanoid for gaitfix: model, legs, sole frames, standard posture.

    Attributes:
        config: The parsed config.
        model: Pinocchio model with the sole frames added.
        name: Robot name.
        legs: ``{"left": Leg, "right": Leg}``.
        mass: Total mass [kg].
    """

    def __init__(self, config: RobotConfig):
        self.config = config
        self.model = _build_model(config)
        self.name = config.name or self.model.name
        self.mass = float(sum(inertia.mass for inertia in self.model.inertias))
        self.legs = {side: self._resolve_leg(side, config.legs[side]) for side in SIDES}
        self._check_posture_names()

    # -- name checks -----------------------------------------------------
    @cached_property
    def actuated_joints(self) -> tuple[str, ...]:
        """Names of the joints after the root, in Pinocchio order."""
        return tuple(self.model.names[j] for j in range(2, self.model.njoints))

    def joint_id(self, name: str, key: str | None = None) -> int:
        """Pinocchio id of an actuated joint; NameNotFound lists the valid ones."""
        if name not in self.actuated_joints:
            raise NameNotFound("joint", name, self.actuated_joints, str(self.config.source), key)
        return self.model.getJointId(name)

    def _resolve_leg(self, side: str, leg: LegConfig) -> Leg:
        model, source = self.model, str(self.config.source)
        key = f"legs.{side}"
        ids = tuple(self.joint_id(name, f"{key}.joints") for name in leg.joints)
        for name, jid in zip(leg.joints, ids):
            if model.joints[jid].nq != 1 or model.joints[jid].nv != 1:
                raise ConfigError(f"leg joint {name!r} is not a 1-DoF joint", source, f"{key}.joints")
        for parent_name, child_id in zip(leg.joints, ids[1:]):
            if model.names[model.parents[child_id]] != parent_name:
                raise ConfigError(
                    f"joint {model.names[child_id]!r} does not follow {parent_name!r}: list the six "
                    "joints in chain order, hip first",
                    source,
                    f"{key}.joints",
                )
        links = [f.name for f in model.frames if f.type == pin.FrameType.BODY]
        if leg.sole_link not in links:
            raise NameNotFound("link", leg.sole_link, links, source, f"{key}.sole_link")
        link_frame = model.getFrameId(leg.sole_link, pin.FrameType.BODY)
        if model.frames[link_frame].parentJoint != ids[-1]:
            raise ConfigError(
                f"sole_link {leg.sole_link!r} is not carried by the last leg joint {leg.joints[-1]!r}",
                source,
                f"{key}.sole_link",
            )
        x0, x1, y0, y1 = leg.sole_rect
        if not (x0 < x1 and y0 < y1):
            raise ConfigError("sole_rect must be [x_min, x_max, y_min, y_max] with min < max", source, f"{key}.sole_rect")
        link_to_sole = pin.SE3(pin.rpy.rpyToMatrix(np.array(leg.sole_rpy)), np.array(leg.sole_offset))
        placement = model.frames[link_frame].placement * link_to_sole
        frame = pin.Frame(f"gaitfix_{side}_sole", ids[-1], link_frame, placement, pin.FrameType.OP_FRAME)
        sole_frame = model.addFrame(frame)
        if leg.knee is not None:
            if leg.knee not in leg.joints:
                raise NameNotFound("joint", leg.knee, leg.joints, source, f"{key}.knee")
            knee_index = leg.joints.index(leg.knee)
        else:
            knee_index = self._find_knee(ids)
        return Leg(
            side=side,
            joint_names=leg.joints,
            joint_ids=ids,
            idx_q=np.array([model.idx_qs[j] for j in ids]),
            idx_v=np.array([model.idx_vs[j] for j in ids]),
            knee=leg.joints[knee_index],
            knee_index=knee_index,
            sole_frame=sole_frame,
            sole_rect=leg.sole_rect,
        )

    def _find_knee(self, ids: tuple[int, ...]) -> int:
        """Index in the chain of the middle joint whose axis is closest to lateral.

        Among the four middle joints, those with a near-lateral axis (|a_y| >
        0.7 at q = 0) compete; the knee is the one farthest from both hip and
        ankle (hip and ankle pitch sit at the chain's ends).
        """
        data = self.model.createData()
        pin.forwardKinematics(self.model, data, pin.neutral(self.model))
        origins = [data.oMi[j].translation for j in ids]
        motions = joint_motions(self.model, ids[1:5])

        def lateral(j: int) -> float:
            axis = data.oMi[j].rotation @ motions[j][0]
            return abs(axis[1])

        candidates = [i for i in range(1, 5) if lateral(ids[i]) > 0.7] or [max(range(1, 5), key=lambda i: lateral(ids[i]))]
        return max(
            candidates,
            key=lambda i: min(np.linalg.norm(origins[i] - origins[0]), np.linalg.norm(origins[i] - origins[-1])),
        )

    def _check_posture_names(self) -> None:
        leg_joints = {n for leg in self.legs.values() for n in leg.joint_names}
        for name in self.config.posture:
            self.joint_id(name, f"posture.{name}")
            if name in leg_joints:
                raise ConfigError(
                    "leg joints follow the feet by IK and have no nominal angle; remove it",
                    str(self.config.source),
                    f"posture.{name}",
                )

    # -- postures --------------------------------------------------------
    @cached_property
    def nominal_q(self) -> np.ndarray:
        """Neutral configuration with the config's ``[posture]`` angles, shape (nq,)."""
        q = pin.neutral(self.model)
        for name, angle in self.config.posture.items():
            q[self.model.idx_qs[self.model.getJointId(name)]] = angle
        return q

    def sole_in_body(self, q: np.ndarray, side: str, data: pin.Data | None = None) -> pin.SE3:
        """Sole frame pose relative to the body frame for configuration ``q``."""
        data = data or self.model.createData()
        q = q.copy()
        q[:7] = (0, 0, 0, 0, 0, 0, 1)
        pin.forwardKinematics(self.model, data, q)
        return pin.updateFramePlacement(self.model, data, self.legs[side].sole_frame).copy()

    @cached_property
    def straight_leg_height(self) -> float:
        """Body frame height [m] with all leg joints at zero and the lower sole on the ground."""
        return -min(self.sole_in_body(self.nominal_q, s).translation[2] for s in SIDES)

    def hip_position(self, side: str) -> np.ndarray:
        """First leg joint's origin in the body frame at the nominal posture [m], shape (3,)."""
        data = self.model.createData()
        q = self.nominal_q.copy()
        pin.forwardKinematics(self.model, data, q)
        return data.oMi[self.legs[side].joint_ids[0]].translation.copy()


def joint_motions(model: pin.Model, joint_ids) -> dict[int, tuple[np.ndarray, bool]]:
    """Per 1-DoF joint of ``joint_ids``, its unit motion axis in its own frame (3,) and whether it is
    revolute (else prismatic), from one Jacobian evaluation at the neutral configuration."""
    data = model.createData()
    pin.computeJointJacobians(model, data, pin.neutral(model))
    out = {}
    for j in joint_ids:
        jac = pin.getJointJacobian(model, data, j, pin.LOCAL)[:, model.idx_vs[j]]
        revolute = bool(np.linalg.norm(jac[3:]) > 1e-9)
        motion = jac[3:] if revolute else jac[:3]
        out[j] = (motion / np.linalg.norm(motion), revolute)
    return out


def joint_axis(model: pin.Model, joint_id: int) -> np.ndarray:
    """Unit motion axis of a 1-DoF revolute or prismatic joint in its own frame, shape (3,)."""
    return joint_motions(model, (joint_id,))[joint_id][0]


def hip_centre(robot, leg, data) -> np.ndarray:
    """World position [m] of the leg's hip centre, a point fixed in the body while the hip joints turn.

    It is the origin of the last joint before the knee that lies on the axes
    of all the joints before it (hip pitch for a yaw-roll-pitch hip, the
    first joint for a pitch-roll-yaw hip); ``data`` holds the forward kinematics.
    """
    ids = leg.joint_ids
    motions = joint_motions(robot.model, ids[:leg.knee_index])
    for j in range(leg.knee_index - 1, 0, -1):
        origin = data.oMi[ids[j]].translation
        on_axes = True
        for i in range(j):
            axis = data.oMi[ids[i]].rotation @ motions[ids[i]][0]
            offset = origin - data.oMi[ids[i]].translation
            on_axes &= bool(np.linalg.norm(np.cross(offset, axis)) < 1e-6)
        if on_axes:
            return origin.copy()
    return data.oMi[ids[0]].translation.copy()


def load_robot(path: str | os.PathLike | RobotConfig) -> Robot:
    """Load the robot described by a config file (or an already parsed config)."""
    config = path if isinstance(path, RobotConfig) else load_config(Path(path))
    return Robot(config)
