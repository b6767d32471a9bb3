"""Replay of a gait pattern in MuJoCo, open loop by default, measured per physics step.

:func:`simulate` drives every joint of the :mod:`~gaitfix.replay.scene`
toward the pattern's joint trajectory (:func:`~gaitfix.kinematics.trajectory.joint_trajectory`,
the same leg IK as the detailed-model evaluation), linearly interpolated
between samples, with the interpolation's velocity fed forward: the servo
torque is ``kp (q* − q) + kv (q̇* − q̇) + τ*`` (``ctrl = q* + kv/kp · q̇* +
τ*/kp``), ``τ*`` the detailed model's joint torques
(:mod:`~gaitfix.dynamics.joint_torques`) when ``settings.torque_feedforward``
(the default). ``settings.stabilizer`` closes the loop on the legs
(:mod:`~gaitfix.replay.stabilizer`).

Initial state: the first sample's configuration (root pose from the
pattern's body, Pinocchio's ``(x, y, z, w)`` quaternion reordered for
MuJoCo), at rest, shifted vertically so that the lowest sole corner of the
feet in contact touches the ground (on a pattern's terrain, :mod:`~gaitfix.replay.terrain`, the
lowest corner of those soles in the first sample); then ``settings.settle_s`` of holding
it (not reported) so the contacts settle.

Every physics step records the ground reaction from the sole contacts
(:mod:`~gaitfix.replay.contact`), the sole frames, the body's height and
tilt. Each pattern sample ``k`` reports the steps within half a sample
period of ``t_k``: mean force, the centre of pressure of their summed
forces, mean positions. The replay stops at a fall: the body's up axis more
than ``settings.fall_tilt`` away from the pattern's body up axis (for an
upright pattern, the tilt from vertical), or the body height below
``settings.fall_height_fraction`` of its initial height (on terrain both over the ground: the start's
plus the pattern's body climb since). (No other geom than
the soles exists, so "a non-sole part touches the ground" cannot happen.)
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import mujoco
import numpy as np
import pinocchio as pin

from gaitfix.dynamics.joint_torques import contact_flags, joint_torques
from gaitfix.errors import GaitfixError
from gaitfix.kinematics.trajectory import joint_trajectory
from gaitfix.model.config import SIDES
from gaitfix.replay.contact import ContactLog
from gaitfix.replay.scene import Scene, build_scene
from gaitfix.replay.settings import ReplaySettings, replay_settings
from gaitfix.replay.stabilizer import FootDamping


@dataclass(frozen=True)
class Replay:
    """A replay, per pattern sample (NaN after a fall).

    Attributes:
        t: Sample times [s], shape (N,).
        zmp: Measured centre of pressure on the ground [m], shape (N, 2); NaN without vertical force.
        force: Total contact force on the robot [N], shape (N, 3).
        foot_force: Vertical contact force per side [N], shape (N,) each.
        sole_position: Sole frame origin per side [m], shape (N, 3) each.
        base_position: Root link origin [m], shape (N, 3).
        tilt: Angle between the body's up axis and the pattern's [rad], shape (N,).
        initial_height: Root height after settling [m].
        fell: Whether the robot fell.
        t_fall: Time of the fall [s], or None.
        simulated_s: Physics time simulated, settling included [s].
        wall_s: Wall-clock time of the physics loop [s].
        peak_torque: Largest |servo torque| per joint over the replay [N·m] (as applied: clipped at the
            effort limit when ``settings.effort_limits``), by joint name.
        effort: URDF effort limit per joint [N·m], by joint name (inf when none).
        q: The pattern's configurations the servos followed, shape (N, nq).
        settings: The settings used.
        ankle_offsets: The stabilizer's ankle target offsets [rad], shape (N, 2 sides, 2 ankle joints),
            None in open loop.
        servo_torque: Servo torque per joint [N·m], the mean over each sample's physics steps, shape (N, nu)
            in the order of ``effort`` (NaN after a fall).
        pattern_torque: The pattern's joint torques (:mod:`~gaitfix.dynamics.joint_torques`) in the same
            order [N·m], shape (N, nu).
        t_peak_torque: When each joint's |servo torque| peaked [s], by joint name.
    """

    t: np.ndarray
    zmp: np.ndarray
    force: np.ndarray
    foot_force: dict[str, np.ndarray]
    sole_position: dict[str, np.ndarray]
    base_position: np.ndarray
    tilt: np.ndarray
    initial_height: float
    fell: bool
    t_fall: float | None
    simulated_s: float
    wall_s: float
    peak_torque: dict[str, float]
    effort: dict[str, float]
    q: np.ndarray
    settings: ReplaySettings
    ankle_offsets: np.ndarray | None = None
    servo_torque: np.ndarray | None = None
    pattern_torque: np.ndarray | None = None
    t_peak_torque: dict[str, float] | None = None

    @property
    def realtime_factor(self) -> float:
        """Simulated time per wall-clock time of the physics loop."""
        return self.simulated_s / self.wall_s if self.wall_s > 0 else float("inf")


def in_actuator_order(scene: Scene, values: np.ndarray) -> np.ndarray:
    """Per-joint columns (N, J) in ``scene.joint_names`` order, reordered to MuJoCo's actuators (N, nu)."""
    order = {int(adr): i for i, adr in enumerate(scene.qpos_index)}
    return values[:, [order[int(adr)] for adr in scene.actuator_qpos]]


def actuator_targets(scene: Scene, q: np.ndarray) -> np.ndarray:
    """Joint targets of configurations ``q`` (N, nq) in actuator order [rad or m], shape (N, nu)."""
    return in_actuator_order(scene, scene.joint_values(q))


def _controls(targets: np.ndarray, dt: float, settings: ReplaySettings, steps: int,
              torques: np.ndarray | None = None) -> np.ndarray:
    """``ctrl`` per physics step (steps, nu): interpolated targets, plus kv/kp times their rate, plus torques/kp."""
    if len(targets) == 1:
        hold = targets if torques is None else targets + torques / settings.kp
        return np.repeat(hold, steps, axis=0)
    s = np.arange(steps) * settings.timestep / dt
    k = np.minimum(np.floor(s).astype(int), len(targets) - 2)
    frac = np.clip(s - k, 0.0, 1.0)[:, None]
    rate = (targets[k + 1] - targets[k]) / dt
    rate[s >= len(targets) - 1] = 0.0  # past the last sample: hold it
    ctrl = (1.0 - frac) * targets[k] + frac * targets[k + 1] + settings.kv / settings.kp * rate
    if torques is not None:
        ctrl += ((1.0 - frac) * torques[k] + frac * torques[k + 1]) / settings.kp
    return ctrl


def pattern_torques(robot, pattern, scene: Scene, q: np.ndarray) -> np.ndarray:
    """The pattern's joint torques (:func:`~gaitfix.dynamics.joint_torques.joint_torques`) in actuator order (N, nu)."""
    tau = joint_torques(robot, q, contact_flags(pattern), pattern.dt)
    joints = [robot.model.idx_vs[robot.model.getJointId(name)] for name in scene.joint_names]
    return in_actuator_order(scene, tau[:, joints])


def _servo_inputs(settings: ReplaySettings, pattern, scene: Scene, q: np.ndarray, steps: int,
                  pattern_torque: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``ctrl`` holding the first sample (nu,), and per physics step (steps, nu), torque feedforward included."""
    targets = actuator_targets(scene, q)
    torques = pattern_torque if settings.torque_feedforward else None
    hold = targets[0] if torques is None else targets[0] + torques[0] / settings.kp
    dt = pattern.dt if len(pattern) > 1 else settings.timestep
    return hold, _controls(targets, dt, settings, steps, torques)


def _sample_means(done: int, fell: bool, h: float, dt: float, n: int):
    """Averages of per-step records (done, …) over each sample's ±dt/2 window, (n, …), NaN after a fall."""
    sample = np.minimum(np.floor(np.arange(done) * h / dt + 0.5 + 1e-9).astype(int), n - 1)
    reached = int(sample[-1]) + 1 if not fell else int(sample[-1])  # the fall's sample is incomplete
    count = np.bincount(sample, minlength=n)[:, None].astype(float)

    def per_sample(values: np.ndarray) -> np.ndarray:
        flat = values[:done].reshape(done, -1)
        sums = np.stack([np.bincount(sample, flat[:, j], minlength=n) for j in range(flat.shape[1])], axis=1)
        out = sums / np.where(count > 0, count, np.nan)
        out[reached:] = np.nan
        return out.reshape((n,) + values.shape[1:])

    return per_sample


def _up_axes(pattern) -> np.ndarray:
    """The pattern's body z axis in the world per sample, shape (N, 3)."""
    return np.array([pin.rpy.rpyToMatrix(r)[:, 2] for r in pattern.body_rpy])


def _place_on_ground(scene: Scene, data: mujoco.MjData, sides: tuple[str, ...], height: float = 0.0) -> None:
    """Shift the root vertically so the lowest sole corner of ``sides`` is at z = ``height`` [m]."""
    model = scene.model
    mujoco.mj_kinematics(model, data)
    lowest = np.inf
    for side in sides:
        g = scene.sole_geoms[side]
        corners = np.array([[sx, sy, -1.0] for sx in (-1.0, 1.0) for sy in (-1.0, 1.0)]) * model.geom_size[g]
        z = data.geom_xpos[g][2] + corners @ data.geom_xmat[g].reshape(3, 3)[2]
        lowest = min(lowest, float(z.min()))
    data.qpos[2] -= lowest - height


def simulate(robot, pattern, settings: ReplaySettings | None = None, q: np.ndarray | None = None,
             scene: Scene | None = None, recorder=None) -> Replay:
    """Replay ``pattern`` on ``robot`` in MuJoCo (see the module docstring).

    Args:
        robot: A :class:`~gaitfix.model.robot.Robot`.
        pattern: The :class:`~gaitfix.pattern.gait_pattern.GaitPattern` to replay.
        settings: Default :func:`~gaitfix.replay.settings.replay_settings` of the robot.
        q: The configurations to follow (N, nq); default the pattern's joint trajectory.
        scene: A scene built with the same settings (built when None).
        recorder: Called as ``recorder.record(t, data)`` after every physics step, ``t`` [s] since the
            pattern's start (:class:`~gaitfix.replay.video.VideoRecorder`).

    Raises:
        UnreachableError, PatternError: from the joint trajectory.
        GaitfixError: MuJoCo's integration diverged (settings too stiff for the step).
    """

    settings = settings or replay_settings(robot)
    scene = scene or build_scene(robot, settings, pattern=pattern)
    q = joint_trajectory(robot, pattern) if q is None else np.asarray(q)
    model, h, n, dt = scene.model, settings.timestep, len(pattern), pattern.dt
    data = mujoco.MjData(model)
    steps = int(round(pattern.duration / h)) + 1  # records at t0, t0 + h, …, t_end
    expected = pattern_torques(robot, pattern, scene, q)
    hold, ctrl = _servo_inputs(settings, pattern, scene, q, steps, expected)
    up = _up_axes(pattern)

    data.qpos[:] = scene.qpos(q[0])
    contact0 = tuple(s for s in SIDES if pattern.foot(s).contact[0]) or SIDES
    flat = scene.terrain is None or scene.terrain.flat
    ground0 = 0.0 if flat else scene.terrain.height_at_start(pattern, robot, contact0)
    _place_on_ground(scene, data, contact0, ground0)
    log = ContactLog(scene, steps)
    stabilizer = None
    if settings.stabilizer:

        stabilizer = FootDamping(robot, pattern, scene, h, settings.stabilizer_damping, settings.stabilizer_return_s,
                                 q, settings.force_difference_damping)
        offsets = np.zeros((steps, len(SIDES), 2))
    started = time.perf_counter()
    data.ctrl[:] = hold
    for _ in range(int(round(settings.settle_s / h))):
        mujoco.mj_step(model, data)
    initial_height = float(data.xpos[scene.root_body][2])
    # the ground under the body: on terrain, the start's plus the pattern's body climb since
    under = np.zeros(n) if flat else ground0 + pattern.body_position[:, 2] - pattern.body_position[0, 2]
    standing = initial_height - ground0  # the body's height over it

    soles = np.zeros((steps, len(SIDES), 3))
    base = np.zeros((steps, 3))
    axis = np.zeros((steps, 3))
    applied = np.full((steps, model.nu), np.nan)
    dofs = model.jnt_dofadr[model.actuator_trnid[:, 0]]  # each actuator's joint: its force there is clipped
    sites = [scene.sole_sites[s] for s in SIDES]
    root = scene.root_body
    stride = max(1, int(round(dt / h)))
    fell, t_fall, done = False, None, steps
    for i in range(steps):
        data.ctrl[:] = ctrl[i]
        if stabilizer is not None:
            stabilizer.apply(min(int(round(i * h / dt)), n - 1), data, data.ctrl)
            offsets[i] = stabilizer.offset
        mujoco.mj_step(model, data)  # contacts and positions below are those of the state before the step
        log.record(i, data)
        if recorder is not None:
            recorder.record(i * h, data)
        soles[i] = data.site_xpos[sites]
        base[i] = data.xpos[root]
        axis[i] = data.xmat[root][2::3]
        applied[i] = data.qfrc_actuator[dofs]  # the servo's torque as applied (clipped at the effort limit)
        if i % stride == 0:
            k = min(int(round(i * h / dt)), n - 1)
            tilt = np.arccos(np.clip(axis[i] @ up[k], -1.0, 1.0))
            if not np.all(np.isfinite(base[i])) or tilt > settings.fall_tilt \
                    or base[i][2] - under[k] < settings.fall_height_fraction * standing:
                fell, t_fall, done = True, float(pattern.t[0] + i * h), i + 1
                break
    wall = time.perf_counter() - started
    diverged = data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number
    if diverged:
        raise GaitfixError(
            f"MuJoCo's integration diverged ({diverged} bad accelerations): the servo gains (kp {settings.kp:g}, "
            f"kv {settings.kv:g}) are too stiff for the timestep {settings.timestep:g} s and armature "
            f"{settings.armature:g} kg·m²"
        )

    per_sample = _sample_means(done, fell, h, dt, n)
    step_rows = np.minimum(np.rint(np.arange(done) * h / dt).astype(int), n - 1)
    zmp_height = None if flat else pattern.zmp[step_rows, 2]
    force, moment, foot_fz = log.evaluate(done, zmp_height)  # moment: Σ f_z,i (x_i, y_i) (on terrain: about z_p)
    mean_force, mean_moment = per_sample(force), per_sample(moment)
    with np.errstate(invalid="ignore", divide="ignore"):
        zmp = np.where(mean_force[:, 2:] > 1e-6, mean_moment / mean_force[:, 2:], np.nan)
    mean_axis = per_sample(axis)
    mean_axis /= np.linalg.norm(mean_axis, axis=1, keepdims=True)
    sole_mean, fz_mean = per_sample(soles), per_sample(foot_fz)
    names = [model.joint(model.actuator_trnid[a, 0]).name for a in range(model.nu)]
    magnitude = np.abs(applied[:done])
    peak = magnitude.max(axis=0) if done else np.zeros(model.nu)
    t_peak = pattern.t[0] + np.argmax(magnitude, axis=0) * h if done else np.full(model.nu, float(pattern.t[0]))
    return Replay(
        t=np.array(pattern.t),
        zmp=zmp,
        force=mean_force,
        foot_force={s: fz_mean[:, j] for j, s in enumerate(SIDES)},
        sole_position={s: sole_mean[:, j] for j, s in enumerate(SIDES)},
        base_position=per_sample(base),
        tilt=np.arccos(np.clip(np.sum(mean_axis * up, axis=1), -1.0, 1.0)),
        initial_height=initial_height,
        fell=fell,
        t_fall=t_fall,
        simulated_s=settings.settle_s + done * h,
        wall_s=wall,
        peak_torque=dict(zip(names, peak.tolist())),
        effort=dict(zip(names, scene.effort.tolist())),
        q=q,
        settings=settings,
        ankle_offsets=None if stabilizer is None else per_sample(offsets),
        servo_torque=per_sample(applied),
        pattern_torque=expected,
        t_peak_torque=dict(zip(names, t_peak.tolist())),
    )
