"""The MuJoCo scene of a robot: its URDF through ``mujoco.MjSpec``, sole boxes, ground, servos.

:func:`build_scene` reads the robot's URDF with every ``<visual>`` and
``<collision>`` removed (so no mesh is ever loaded: ``package://`` paths do
not matter), then

- adds a free joint at the root link (MuJoCo's URDF import welds it to the
  world otherwise), unless the URDF has its own floating root; with a
  ``body_rpy``, at the body frame's massless link above the root link, as in
  the Pinocchio model;
- adds one box per sole, from the config's sole rectangle: thickness
  ``settings.sole_thickness``, bottom face on the sole plane, attached to the
  sole link with the sole offset and rotation, massless; and a site at each
  sole frame;
- bounds the principal inertias by :data:`MIN_INERTIA` when a link with
  mass has a degenerate full inertia matrix (MuJoCo rejects it);
- adds a ground plane at z = 0, or, given the pattern, the floor plane and
  boxes of its contact surfaces (:func:`gaitfix.replay.terrain.terrain_of`); soles collide with the ground only (not with each other), with friction
  ``settings.friction`` and solref ``(contact_timeconst, contact_dampratio)``;
- adds a position servo on every hinge and slide joint (``kp``, ``kv``);
- sets the step, ``implicitfast`` (so kv is integrated implicitly), elliptic
  friction cones and gravity 9.81 m/s².

The only colliding geoms are the two soles and the ground, so no other part
of the robot can touch anything (``visuals`` adds a stick figure for videos
that collides with nothing). :class:`Scene` maps Pinocchio configurations to
MuJoCo ``qpos``: the free-flyer quaternion is ``(qx, qy, qz, qw)`` in
Pinocchio and ``(qw, qx, qy, qz)`` in MuJoCo; joints are matched by name.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass

import mujoco
import numpy as np
import pinocchio as pin

from gaitfix.dynamics.centroidal import GRAVITY
from gaitfix.errors import ConfigError
from gaitfix.model.body_frame import add_body_frame, is_identity, parse_urdf
from gaitfix.model.urdf_check import check_urdf
from gaitfix.native_stderr import quiet_native
from gaitfix.replay.settings import ReplaySettings
from gaitfix.replay.terrain import Terrain, add_terrain, terrain_of

GROUND = "gaitfix_ground"
"""Name of the ground plane geom."""
MIN_INERTIA = 1e-8
"""[kg·m²] Lower bound of the principal inertias when a link with mass has a full inertia matrix that is
degenerate (MuJoCo rejects it: iCub's URDF has 7); other URDFs are compiled as they are."""


def _degenerate_inertia(body) -> bool:
    """Whether an MjSpec body has mass and a full inertia matrix with a principal moment below
    :data:`MIN_INERTIA` (a diagonal one, even zero, MuJoCo takes as it is)."""
    full = np.asarray(body.fullinertia, dtype=float)
    if body.mass <= 0 or not np.all(np.isfinite(full)):
        return False
    xx, yy, zz, xy, xz, yz = full
    return float(np.linalg.eigvalsh([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]]).min()) < MIN_INERTIA


def pin_to_mj_quaternion(xyzw: np.ndarray) -> np.ndarray:
    """Pinocchio's ``(x, y, z, w)`` quaternion(s), shape (…, 4), as MuJoCo's ``(w, x, y, z)``."""
    xyzw = np.asarray(xyzw, dtype=float)
    return np.concatenate([xyzw[..., 3:], xyzw[..., :3]], axis=-1)


def mj_to_pin_quaternion(wxyz: np.ndarray) -> np.ndarray:
    """MuJoCo's ``(w, x, y, z)`` quaternion(s), shape (…, 4), as Pinocchio's ``(x, y, z, w)``."""
    wxyz = np.asarray(wxyz, dtype=float)
    return np.concatenate([wxyz[..., 1:], wxyz[..., :1]], axis=-1)


def _urdf_without_geometry(path, body_rpy=(0.0, 0.0, 0.0)) -> str:
    """The URDF's text with every visual and collision element removed, and the body frame of
    ``body_rpy`` added above the root link when it is not zero (:mod:`gaitfix.model.body_frame`)."""
    robot = parse_urdf(path).getroot()
    check_urdf(robot, str(path))
    for link in robot.findall("link"):
        for child in [c for c in link if c.tag in ("visual", "collision")]:
            link.remove(child)
    if not is_identity(body_rpy):
        add_body_frame(robot, body_rpy)
    return ET.tostring(robot, encoding="unicode")


@dataclass(frozen=True)
class Scene:
    """A compiled MuJoCo model of a robot and how it maps to the Pinocchio model.

    Attributes:
        model: The compiled ``mujoco.MjModel``.
        root_body: MuJoCo body id of the body frame (the root link's when ``body_rpy`` is zero).
        joint_names: Pinocchio's actuated joints, in Pinocchio order.
        qpos_index: Their ``qpos`` addresses, shape (J,).
        pin_index: Their Pinocchio ``q`` addresses, shape (J,).
        pin_nq: 1, or 2 for Pinocchio's unbounded revolute joints (cos, sin), shape (J,).
        actuator_qpos: ``qpos`` address of each actuator's joint, shape (nu,).
        sole_sites: MuJoCo site id per side at the sole frame.
        sole_geoms: MuJoCo geom id per side of the sole box.
        ground: Geom id of the ground plane.
        effort: URDF effort limit per actuator [N·m or N] (inf when none), shape (nu,).
        terrain: The :class:`~gaitfix.replay.terrain.Terrain` built, or None (the flat floor).
    """

    model: mujoco.MjModel
    root_body: int
    joint_names: tuple[str, ...]
    qpos_index: np.ndarray
    pin_index: np.ndarray
    pin_nq: np.ndarray
    actuator_qpos: np.ndarray
    sole_sites: dict[str, int]
    sole_geoms: dict[str, int]
    ground: int
    effort: np.ndarray
    terrain: Terrain | None = None

    def qpos(self, q: np.ndarray) -> np.ndarray:
        """MuJoCo ``qpos`` (nq_mj,) of a Pinocchio configuration ``q`` (nq,)."""
        out = np.array(self.model.qpos0)
        out[:3] = q[:3]
        out[3:7] = pin_to_mj_quaternion(q[3:7])
        out[self.qpos_index] = self.joint_values(q[None])[0]
        return out

    def joint_values(self, q: np.ndarray) -> np.ndarray:
        """Actuated joint angles [rad or m] of configurations ``q`` (N, nq), shape (N, J)."""
        values = q[:, self.pin_index]
        two = self.pin_nq == 2
        if np.any(two):  # unbounded revolute: (cos, sin) → angle
            values[:, two] = np.arctan2(q[:, self.pin_index[two] + 1], q[:, self.pin_index[two]])
        return values


def build_scene(robot, settings: ReplaySettings, visuals: bool = False, pattern=None) -> Scene:
    """Compile the MuJoCo scene of ``robot`` (see the module docstring); ``visuals`` adds a stick figure
    for videos (:func:`gaitfix.replay.video.add_stick_figure`: massless, colliding with nothing); the ground
    is ``pattern``'s contact surfaces (:func:`gaitfix.replay.terrain.terrain_of`), None: the plane z = 0.

    Raises:
        ConfigError: The URDF fails :func:`gaitfix.model.urdf_check.check_urdf`, MuJoCo cannot read or compile
            it (one line: MuJoCo's own messages on stderr are captured), or a joint type has no MuJoCo
            hinge/slide match.
    """
    source, urdf = str(robot.config.source), str(robot.config.urdf)
    text = _urdf_without_geometry(robot.config.urdf, robot.config.body_rpy)
    spec = quiet_native(lambda: mujoco.MjSpec.from_string(text), "MuJoCo cannot read the URDF", urdf)
    spec.compiler.fusestatic = False  # keep every link as a body: sole links may hang on fixed joints
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    if any(_degenerate_inertia(body) for body in spec.bodies):
        spec.compiler.boundinertia = MIN_INERTIA
    spec.option.timestep = settings.timestep
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.gravity = [0.0, 0.0, -GRAVITY]
    root = spec.worldbody.first_body()
    if not any(j.type == mujoco.mjtJoint.mjJNT_FREE for j in root.joints):
        root.add_freejoint(name="gaitfix_root")
    solref = [settings.contact_timeconst, settings.contact_dampratio]
    friction = [settings.friction, 0.005, 0.0001]
    solimp = list(settings.contact_solimp)
    ground = dict(contype=2, conaffinity=1, friction=friction, solref=solref, solimp=solimp)
    terrain = None if pattern is None else terrain_of(pattern, robot)
    if terrain is None or terrain.flat:
        spec.worldbody.add_geom(name=GROUND, type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0.0, 0.0, 1.0], **ground)
    else:
        add_terrain(spec, terrain, GROUND, ground)
    half = settings.sole_thickness / 2.0
    for side, leg in robot.legs.items():
        conf = robot.config.legs[side]
        body = spec.body(conf.sole_link)
        if body is None:
            raise ConfigError(f"sole_link {conf.sole_link!r} is not a body of the MuJoCo model", source,
                              f"legs.{side}.sole_link")
        link_to_sole = pin.SE3(pin.rpy.rpyToMatrix(np.array(conf.sole_rpy)), np.array(conf.sole_offset))
        x0, x1, y0, y1 = leg.sole_rect
        centre = link_to_sole.act(np.array([(x0 + x1) / 2.0, (y0 + y1) / 2.0, half]))
        quat = pin_to_mj_quaternion(pin.Quaternion(link_to_sole.rotation).coeffs())
        body.add_geom(
            name=f"gaitfix_{side}_sole", type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[(x1 - x0) / 2.0, (y1 - y0) / 2.0, half], pos=centre, quat=quat,
            contype=1, conaffinity=2, friction=friction, solref=solref, solimp=solimp, mass=0.0,
        )
        body.add_site(name=f"gaitfix_{side}_sole", pos=link_to_sole.translation, quat=quat)
    if visuals:
        from gaitfix.replay.video import add_stick_figure

        add_stick_figure(spec)
    joints = [j for j in spec.joints if j.type in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE)]
    effort = []
    for joint in joints:
        limited = joint.actfrclimited != mujoco.mjtLimited.mjLIMITED_FALSE
        limited = limited and joint.actfrcrange[1] > joint.actfrcrange[0]
        effort.append(float(joint.actfrcrange[1]) if limited else np.inf)
        joint.armature = settings.armature
        if not settings.effort_limits:
            joint.actfrclimited = mujoco.mjtLimited.mjLIMITED_FALSE
        actuator = spec.add_actuator(name=f"gaitfix_{joint.name}", target=joint.name,
                                     trntype=mujoco.mjtTrn.mjTRN_JOINT)
        actuator.set_to_position(kp=settings.kp, kv=settings.kv)
    model = quiet_native(spec.compile, "MuJoCo cannot compile the URDF", urdf)
    return _map(robot, model, root.name, np.array(effort), source, terrain)


def _map(robot, model: mujoco.MjModel, root_name: str, effort: np.ndarray, source: str,
         terrain: Terrain | None = None) -> Scene:
    """Match Pinocchio's joints to the compiled MuJoCo model by name."""
    pmodel = robot.model
    qpos_index, pin_index, pin_nq = [], [], []
    for name in robot.actuated_joints:
        jid = pmodel.getJointId(name)
        nq, nv = pmodel.joints[jid].nq, pmodel.joints[jid].nv
        mj_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        if mj_id < 0 or nv != 1 or nq not in (1, 2):
            raise ConfigError(f"joint {name!r} has no 1-DoF MuJoCo counterpart", source, "robot.urdf")
        qpos_index.append(model.jnt_qposadr[mj_id])
        pin_index.append(pmodel.idx_qs[jid])
        pin_nq.append(nq)
    mj_hinges = {model.joint(j).name for j in range(model.njnt) if model.jnt_type[j] != mujoco.mjtJoint.mjJNT_FREE}
    extra = mj_hinges - set(robot.actuated_joints)
    if extra:
        raise ConfigError(f"MuJoCo joints {sorted(extra)} have no Pinocchio counterpart", source, "robot.urdf")
    site = {side: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, f"gaitfix_{side}_sole") for side in robot.legs}
    geom = {side: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, f"gaitfix_{side}_sole") for side in robot.legs}
    return Scene(
        model=model,
        root_body=mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, root_name),
        joint_names=tuple(robot.actuated_joints),
        qpos_index=np.array(qpos_index, dtype=int),
        pin_index=np.array(pin_index, dtype=int),
        pin_nq=np.array(pin_nq, dtype=int),
        actuator_qpos=np.array([model.jnt_qposadr[model.actuator_trnid[a, 0]] for a in range(model.nu)], dtype=int),
        sole_sites=site,
        sole_geoms=geom,
        ground=mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, GROUND),
        effort=effort,
        terrain=terrain,
    )
