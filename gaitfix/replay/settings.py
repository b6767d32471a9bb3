"""Defaults of the MuJoCo replay: servos, contact, integration, fall and metric thresholds.

These are module constants; :func:`replay_settings` turns them into a
:class:`ReplaySettings` for one robot, with the robot config's ``[replay]``
section overriding any of them (keys: the fields below, see
``schemas/robot.schema.json``), and every field can be overridden again with
``dataclasses.replace``.

Why these values (``docs/replay-notes.md``, Talos at 90 kg: kp = 3000 N·m/rad
sagged and fell, 2e4 – 1e5 N·m/rad with kv = 1.4·sqrt(kp) walked; a contact
time constant of 0.02 s put 45–65 mm between measured CoP and desired ZMP,
0.005 s 17 mm), checked on biped130 (50 kg) against the detailed model's ZMP
of the commanded motion:

- kp scales with the mass, 2000 N·m/rad per kg: 1e5 N·m/rad for biped130.
  Softer servos lag (measured with 0.005 s contacts and no feedforward) the pattern's accelerations: RMS between measured and
  detailed-model ZMP on the 2 km/h walk 62–86 mm with kp = 2.5e4 (over the kv
  and armature values tried), 31–35 mm with 1e5.
- kv = 1.4·sqrt(kp), with the pattern's velocity fed forward (no lag).
- Armature 0.1 kg·m² on every joint: MuJoCo computes contact forces with the
  plain mass matrix and integrates kv implicitly afterwards, which chatters
  when kv·timestep is large against a light link's inertia (head, forearm,
  foot); see :data:`ARMATURE`.
- Contacts with a 0.001 s time constant at a 0.5 ms step, and the detailed
  model's joint torques fed forward: still open loop (nothing is measured),
  but the servos no longer need tracking errors to accelerate the robot. On
  the 4 km/h walk's weight transfers (the desired ZMP crosses 160 mm in
  60 ms) the measured CoP lagged the detailed-model ZMP by 13 ms with
  0.005 s contacts and no feedforward (RMS 13.6 mm), by 1 ms with 0.002 s
  and feedforward (RMS 1.6 mm); with 0.001 s the compensated walk is replayed
  to its end (see the README's replay section for the numbers).
- ``stabilizer`` is the option that closes a loop (foot damping and foot
  force difference control, :mod:`gaitfix.replay.stabilizer`).

Calibration (tests/replay/test_replay.py), with these defaults: standing 5 s, CoP
within 0.001 mm of the CoM projection and the contact forces within 1e-9 of
m g; a ±2 cm, 0.3 Hz sideways sway, CoP within 0.25 mm (median 0.01 mm) of the
detailed-model ZMP (before torque feedforward and the stiffer contacts: 0.13 mm
and 1.3 mm).
"""

from __future__ import annotations

from dataclasses import dataclass

KP_PER_KG = 2000.0
"""[N·m/rad per kg] Servo stiffness per kilogram of robot mass: kp = KP_PER_KG · m."""
KV_PER_SQRT_KP = 1.4
"""Servo damping kv = KV_PER_SQRT_KP · sqrt(kp) [N·m·s/rad] (replay-notes)."""
ARMATURE = 0.1
"""[kg·m²] Rotor inertia added to every joint. Without it the light links (head, forearms, feet)
chatter against the stiff servos and contacts at 1 kHz: biped130 standing with kp = 1e5 shakes itself over
within 0.6 s, with kp = 2.5e4 its vertical force swings ±47 % of m g (±0.001 % with 0.01 kg·m²). MuJoCo adds it in
joint space only, so it changes how the servos track, not the ground reaction of a given motion.
Keep kv·timestep / armature below ~10."""
TIMESTEP = 0.0005
"""[s] Physics step (2 kHz: the contact time constant below needs at least two steps)."""
CONTACT_TIMECONST = 0.001
"""[s] Contact solref time constant: the soles sink and rise under a moving load, which delays the measured
CoP (0.005 s: 13 ms on the 4 km/h walk's weight transfers, 0.002 s: 6 ms; see the module docstring)."""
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
"""Add the detailed model's joint torques (:mod:`gaitfix.replay.feedforward`) to the servos: still open loop
(computed from the pattern alone); without them the servos accelerate the robot only through tracking errors,
which lag (6 → 1 ms of CoP lag at 0.002 s contacts)."""
STABILIZER_DAMPING = 1000.0
"""[N·m·s/rad] Foot damping control's D (:mod:`gaitfix.replay.stabilizer`), when the stabilizer is on.
On the 4 km/h sample walk (RMS of measured CoP vs desired ZMP, raw / compensated): 700 → 32 / 21 mm,
1000 → 40 / 15 mm, 1500 → 111 / 14 mm, 3000 → the raw walk falls; without it (force difference control
only) the raw walk falls, with the force difference control off the compensated one tracks at 109 mm."""
STABILIZER_RETURN_S = 0.2
"""[s] Foot damping control's return time constant T."""
FORCE_DIFFERENCE_DAMPING = 3.0e4
"""[N·s/m] Foot force difference control's D_z (double support; :mod:`gaitfix.replay.stabilizer`)."""
RESPECT_EFFORT_LIMITS = False
"""Clip servo torques at the URDF ``effort`` limits (off: ideal servos; peaks are reported instead)."""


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
