"""Defaults of the MuJoCo replay: servos, contact, integration, fall and metric thresholds.

These are module constants (the robot config has no ``[replay]`` section
yet); :func:`replay_settings` turns them into a :class:`ReplaySettings` for
one robot, and every field can be overridden with ``dataclasses.replace``.

Why these values (``docs/replay-notes.md``, Talos at 90 kg): position servos
of kp = 3000 N·m/rad let the joints sag and the robot fall, kp = 2e4 – 1e5
N·m/rad with kv = 1.4·sqrt(kp) walked; a contact time constant of 0.02 s
(MuJoCo's default) put 45–65 mm between measured CoP and desired ZMP, 0.005 s
brought it to 17 mm. Here kp scales with the robot's mass so that it sits in
the middle of that range for a 90 kg robot (4.5e4) and gives 2.5e4 N·m/rad
for the 50 kg biped130.
"""

from __future__ import annotations

from dataclasses import dataclass

KP_PER_KG = 500.0
"""[N·m/rad per kg] Servo stiffness per kilogram of robot mass: kp = KP_PER_KG · m."""
KV_PER_SQRT_KP = 1.4
"""Servo damping kv = KV_PER_SQRT_KP · sqrt(kp) [N·m·s/rad] (replay-notes)."""
ARMATURE = 0.02
"""[kg·m²] Rotor inertia added to every joint (placeholder, tuned below)."""
TIMESTEP = 0.001
"""[s] Physics step (1 kHz)."""
CONTACT_TIMECONST = 0.005
"""[s] Contact solref time constant (replay-notes: 0.005 s, MuJoCo's default 0.02 s is too soft)."""
CONTACT_DAMPRATIO = 1.0
"""Contact solref damping ratio (critically damped)."""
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
        sole_thickness: Sole box thickness [m].
        settle_s: Time holding the first sample before the pattern starts [s].
        fall_tilt: Tilt that counts as a fall [rad].
        fall_height_fraction: Body height fraction that counts as a fall.
        min_force_fraction: Vertical force fraction of m g for ZMP tracking.
        touchdown_window_s: Time after a touchdown reported apart [s].
        effort_limits: Clip servo torques at the URDF effort limits.
        stabilizer_gain: Ankle ZMP feedback gain [rad/(m·s)]; 0 = open loop.
    """

    kp: float
    kv: float
    friction: float
    armature: float = ARMATURE
    timestep: float = TIMESTEP
    contact_timeconst: float = CONTACT_TIMECONST
    contact_dampratio: float = CONTACT_DAMPRATIO
    sole_thickness: float = SOLE_THICKNESS
    settle_s: float = SETTLE_S
    fall_tilt: float = FALL_TILT
    fall_height_fraction: float = FALL_HEIGHT_FRACTION
    min_force_fraction: float = MIN_FORCE_FRACTION
    touchdown_window_s: float = TOUCHDOWN_WINDOW_S
    effort_limits: bool = RESPECT_EFFORT_LIMITS
    stabilizer_gain: float = 0.0

    def as_dict(self) -> dict:
        """The settings as a JSON-ready dict (reported with the results)."""
        return {name: getattr(self, name) for name in self.__dataclass_fields__}


def replay_settings(robot, kp: float | None = None) -> ReplaySettings:
    """The default settings for ``robot``: kp from its mass, friction from its ``[contact]``.

    Args:
        robot: A :class:`~gaitfix.robot.model.Robot`.
        kp: Servo stiffness [N·m/rad]; default ``KP_PER_KG · robot.mass``. kv follows it.
    """
    kp = KP_PER_KG * robot.mass if kp is None else float(kp)
    return ReplaySettings(kp=kp, kv=KV_PER_SQRT_KP * kp**0.5, friction=float(robot.config.friction))
