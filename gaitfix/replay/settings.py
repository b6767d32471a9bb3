"""Defaults of the MuJoCo replay: servos, contact, integration, fall and metric thresholds.

These are module constants; :func:`replay_settings` turns them into a
:class:`ReplaySettings` for one robot, with the robot config's ``[replay]``
section overriding any of them (keys: the fields below, see
``schemas/robot.schema.json``), and every field can be overridden again with
``dataclasses.replace``.

What they do (their measurements: ``docs/performance.md``, "Replay settings"):

- kp scales with the mass (:data:`KP_PER_KG`), kv = 1.4·sqrt(kp), with the
  pattern's velocity fed forward: stiff servos that follow the pattern's
  accelerations.
- Armature on every joint (:data:`ARMATURE`): MuJoCo computes contact forces
  with the plain mass matrix and integrates kv implicitly afterwards, which
  chatters when kv·timestep is large against a light link's inertia.
- Stiff contacts at a fine step (:data:`CONTACT_TIMECONST`, :data:`TIMESTEP`)
  and the detailed model's joint torques fed forward
  (:data:`TORQUE_FEEDFORWARD`): still open loop (nothing is measured), but the
  servos no longer need tracking errors to accelerate the robot, and the
  measured CoP follows the detailed model's ZMP of the commanded motion.
- ``stabilizer`` is the option that closes a loop (foot damping and foot
  force difference control, :mod:`gaitfix.replay.stabilizer`).

``tests/replay/test_replay.py`` calibrates these defaults: standing, the CoP on the
CoM projection and the contact forces summing to m g; a slow sideways sway,
the CoP on the detailed-model ZMP.
"""

from __future__ import annotations

from dataclasses import dataclass

KP_PER_KG = 1000.0
"""[N·m/rad per kg] Servo stiffness per kilogram of robot mass: kp = KP_PER_KG · m (docs/performance.md,
"Replay settings": stiffer servos fight the ground at touchdowns beyond the motors' efforts)."""
KV_PER_SQRT_KP = 1.4
"""Servo damping kv = KV_PER_SQRT_KP · sqrt(kp) [N·m·s/rad]."""
ARMATURE = 0.1
"""[kg·m²] Rotor inertia added to every joint, so that the light links (head, forearms, feet) do not
chatter against the stiff servos and contacts. MuJoCo adds it in joint space only, so it changes how the
servos track, not the ground reaction of a given motion. Keep kv·timestep / armature below ~10."""
TIMESTEP = 0.0005
"""[s] Physics step (2 kHz: the contact time constant below needs at least two steps)."""
CONTACT_TIMECONST = 0.001
"""[s] Contact solref time constant: the soles sink and rise under a moving load, which delays the measured
CoP; the stiffer, the less (docs/performance.md, "Replay settings")."""
CONTACT_DAMPRATIO = 1.0
"""Contact solref damping ratio (critically damped)."""
CONTACT_SOLIMP = (0.9, 0.95, 0.001, 0.5, 2.0)
"""Contact solimp (dmin, dmax, width [m], midpoint, power): MuJoCo's default."""
SOLE_THICKNESS = 0.01
"""[m] Thickness of each sole box; its bottom face is the sole plane."""
SETTLE_S = 1.0
"""[s] Holding the first sample before the pattern starts (not reported), so the contacts settle."""
FALL_TILT = 0.5
"""[rad] Fallen when the body's up axis deviates this much from the pattern's body up axis."""
FALL_HEIGHT_FRACTION = 0.5
"""Fallen when the body height drops below this fraction of its initial height."""
MIN_FORCE_FRACTION = 0.1
"""ZMP tracking covers samples whose measured vertical force exceeds this fraction of m g."""
TOUCHDOWN_WINDOW_S = 0.03
"""[s] Samples this long after a touchdown (a contact flag going 0 → 1) are reported apart."""
TORQUE_FEEDFORWARD = True
"""Add the detailed model's joint torques (:mod:`gaitfix.dynamics.joint_torques`) to the servos: still open loop
(computed from the pattern alone); without them the servos accelerate the robot only through tracking errors,
which lag."""
STABILIZER_DAMPING = 1000.0
"""[N·m·s/rad] Foot damping control's D (:mod:`gaitfix.replay.stabilizer`), when the stabilizer is on
(the values tried: docs/performance.md, "Replay settings")."""
STABILIZER_RETURN_S = 0.2
"""[s] Foot damping control's return time constant T."""
FORCE_DIFFERENCE_DAMPING = 3.0e4
"""[N·s/m] Foot force difference control's D_z (double support; :mod:`gaitfix.replay.stabilizer`)."""
RESPECT_EFFORT_LIMITS = True
"""Clip servo torques at the URDF ``effort`` limits, as real motors do (off, ``--no-effort-limits``: ideal servos;
peaks are reported either way)."""


@dataclass(frozen=True)
class ReplaySettings:
    """Everything that shapes a replay.

    Attributes:
        kp: Servo stiffness of every joint [N·m/rad].
        kv: Servo damping [N·m·s/rad].
        armature: Rotor inertia added to every joint [kg·m²].
        timestep: Physics step [s].
        friction: Coulomb friction coefficient of sole–ground contacts.
        contact_timeconst: Contact solref time constant [s].
        contact_dampratio: Contact solref damping ratio.
        contact_solimp: Contact solimp (dmin, dmax, width [m], midpoint, power).
        sole_thickness: Sole box thickness [m].
        settle_s: Time holding the first sample before the pattern starts [s].
        fall_tilt: Tilt that counts as a fall [rad].
        fall_height_fraction: Body height fraction that counts as a fall.
        min_force_fraction: Vertical force fraction of m g for ZMP tracking.
        touchdown_window_s: Time after a touchdown reported apart [s].
        effort_limits: Clip servo torques at the URDF effort limits.
        torque_feedforward: Feed the detailed model's joint torques forward to the servos.
        stabilizer: Close the loop with :mod:`gaitfix.replay.stabilizer` (foot damping); open loop when False.
        stabilizer_damping: Its D [N·m·s/rad].
        stabilizer_return_s: Its return time constant T [s].
        force_difference_damping: Its foot force difference control's D_z [N·s/m].
    """

    kp: float
    kv: float
    friction: float
    armature: float = ARMATURE
    timestep: float = TIMESTEP
    contact_timeconst: float = CONTACT_TIMECONST
    contact_dampratio: float = CONTACT_DAMPRATIO
    contact_solimp: tuple[float, ...] = CONTACT_SOLIMP
    sole_thickness: float = SOLE_THICKNESS
    settle_s: float = SETTLE_S
    fall_tilt: float = FALL_TILT
    fall_height_fraction: float = FALL_HEIGHT_FRACTION
    min_force_fraction: float = MIN_FORCE_FRACTION
    touchdown_window_s: float = TOUCHDOWN_WINDOW_S
    effort_limits: bool = RESPECT_EFFORT_LIMITS
    torque_feedforward: bool = TORQUE_FEEDFORWARD
    stabilizer: bool = False
    stabilizer_damping: float = STABILIZER_DAMPING
    stabilizer_return_s: float = STABILIZER_RETURN_S
    force_difference_damping: float = FORCE_DIFFERENCE_DAMPING

    def as_dict(self) -> dict:
        """The settings as a JSON-ready dict (reported with the results)."""
        return {name: getattr(self, name) for name in self.__dataclass_fields__}


def replay_settings(robot, kp: float | None = None) -> ReplaySettings:
    """The settings for ``robot``: these defaults, kp from its mass, friction from its ``[contact]``,
    then its config's ``[replay]`` keys.

    Args:
        robot: A :class:`~gaitfix.model.robot.Robot`.
        kp: Servo stiffness [N·m/rad]; default ``[replay] kp``, else ``KP_PER_KG · robot.mass``.
            kv follows it (``KV_PER_SQRT_KP · sqrt(kp)``) unless ``[replay] kv`` is given.
    """
    overrides = dict(robot.config.replay)
    configured = overrides.pop("kp", KP_PER_KG * robot.mass)
    kp = float(configured if kp is None else kp)
    kv = float(overrides.pop("kv", KV_PER_SQRT_KP * kp**0.5))
    friction = float(overrides.pop("friction", robot.config.friction))
    return ReplaySettings(kp=kp, kv=kv, friction=friction, **overrides)
