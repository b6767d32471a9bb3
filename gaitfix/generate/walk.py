"""A straight walk designed on the cart-table model (no knees), by ZMP preview control.

Timeline (t [s]; step time T, double support T_ds = r T, single support T − T_ds):

- ``[0, t_0)``, ``t_0`` = 1.0 s: standing in double support at the standard posture's feet,
  ZMP reference at the midpoint of the feet.
- Step ``i = 0 … n−1`` occupies ``[t_0 + i T, t_0 + (i+1) T)``: double support for T_ds while the
  ZMP reference moves (minimum-jerk timing, straight line) to the stance foot's sole origin, then
  single support: the swing foot lifts off, moves, and touches down at the step's end.
  Footprints advance by the step length ``L`` along x: the first step is ``L/2``, the last one
  brings the swing foot beside the stance foot. Feet keep their standard lateral positions.
- After the last step the ZMP reference returns to the feet's midpoint over one step time T,
  then the robot stands 1.5 s so that everything comes to rest.

Cadence rule (step time from speed ``v`` [m/s]): dynamic similarity (Alexander 1976, stride
over leg length = 2.3 Fr^0.3 for humans) with the pendulum length ``z_c`` (standard CoM height)
as the leg length and a smaller coefficient for a flat-footed robot without toe-off:

    Fr = v² / (g z_c),     L = 0.8 z_c Fr^0.3,     T = L / v  (rounded to 10 ms),   L = v T.

For biped130 (z_c = 0.731 m) this gives T = 0.31 s, L = 0.344 m at 4 km/h and T = 0.41 s,
L = 0.228 m at 2 km/h. ``L`` must stay within ``2 · 0.85 · √(l² − h²)``, with ``l`` the straight
hip-pitch-to-ankle length and ``h`` their height difference at the standard posture: a longer
rule step is shortened (T reduced), a given ``step_time`` that exceeds it is an error.

Swing foot over single support, ``s = (t − t_lift) / (t_touch − t_lift)`` ∈ [0, 1]:

    x, y = start + (end − start) μ(s),     μ(s) = 10 s³ − 15 s⁴ + 6 s⁵     (minimum jerk)
    z    = h_swing · 64 s³ (1 − s)³                                         (peak h_swing at s = ½)

both with zero velocity and acceleration at lift-off and touchdown. The body carries the
cart: ``body_xy = cart_xy + (body − com)_xy`` of the standard posture, at the standard body
height, upright; the desired ZMP is the cart-table's own output ZMP.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from gaitfix.errors import InputError
from gaitfix.generate.preview import GRAVITY, HORIZON, preview_control
from gaitfix.pattern import FOOT_PREFIX, POSE_SUFFIXES, GaitPattern

STAND_BEFORE = 1.6
"""[s] Standing before the first step."""
STAND_AFTER = 1.5
"""[s] Standing after the ZMP has returned to the feet's midpoint."""
CADENCE_COEFFICIENT = 0.8
"""Step length over z_c at Froude number 1 (cadence rule, module docstring)."""
FROUDE_EXPONENT = 0.3
"""Exponent of the Froude number in the cadence rule (Alexander)."""
REACH_FRACTION = 0.85
"""Fraction of the straight leg's horizontal reach a footprint may use."""
STEP_TIME_RESOLUTION = 0.01
"""[s] The cadence rule's step time is rounded to this."""
MIN_STEP_TIME = 0.2
"""[s] Shortest step time the cadence rule may choose."""


@dataclass(frozen=True)
class Step:
    """One swing of one foot.

    Attributes:
        side: Swinging foot, ``"left"`` or ``"right"``.
        liftoff: Lift-off time [s] (start of single support).
        touchdown: Touchdown time [s] (end of the step).
        start: Sole position at lift-off [m], shape (3,).
        end: Sole position at touchdown [m], shape (3,).
    """

    side: str
    liftoff: float
    touchdown: float
    start: np.ndarray
    end: np.ndarray


def max_step_length(robot) -> float:
    """Longest footprint advance [m] the legs reach at the standard body height (module docstring)."""
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, robot.standard.q)
    reach = math.inf
    for leg in robot.legs.values():
        hip, knee, ankle = (data.oMi[leg.joint_ids[leg.knee_index + d]].translation for d in (-1, 0, 1))
        length = np.linalg.norm(knee - hip) + np.linalg.norm(ankle - knee)
        height = hip[2] - ankle[2]
        reach = min(reach, math.sqrt(max(length**2 - height**2, 0.0)))
    return 2.0 * REACH_FRACTION * reach


def cadence_step_time(speed: float, com_height: float, g: float = GRAVITY) -> float:
    """Step time [s] of the cadence rule for speed [m/s] and CoM height z_c [m], rounded to 10 ms."""
    froude = speed**2 / (g * com_height)
    length = CADENCE_COEFFICIENT * com_height * froude**FROUDE_EXPONENT
    return max(round(length / speed / STEP_TIME_RESOLUTION), 1) * STEP_TIME_RESOLUTION


def plan_steps(feet: dict[str, np.ndarray], length: float, step_time: float, steps: int, ratio: float, first_swing: str) -> list[Step]:
    """The swings of the walk (module docstring), starting from sole positions ``feet`` [m]."""
    current = {side: np.asarray(p, dtype=np.float64).copy() for side, p in feet.items()}
    other = {"left": "right", "right": "left"}
    plan, swing = [], first_swing
    for i in range(steps):
        stance_x = current[other[swing]][0]
        advance = 0.0 if i == steps - 1 else (0.5 * length if i in (0, steps - 2) else length)
        end = current[swing].copy()
        end[0] = stance_x + advance
        begin = STAND_BEFORE + i * step_time
        plan.append(Step(swing, begin + ratio * step_time, begin + step_time, current[swing], end))
        current[swing], swing = end, other[swing]
    return plan


def minimum_jerk(s: np.ndarray) -> np.ndarray:
    """μ(s) = 10 s³ − 15 s⁴ + 6 s⁵ on s ∈ [0, 1]: 0 → 1 with zero rate and curvature at both ends."""
    return s**3 * (10.0 + s * (-15.0 + 6.0 * s))


def _transfer(t: np.ndarray, values: np.ndarray, t0: float, t1: float, a: np.ndarray, b: np.ndarray) -> None:
    """Overwrite ``values`` (N, d) for t > t0 with a minimum-jerk move from a to b over [t0, t1]."""
    s = np.clip((t - t0) / (t1 - t0), 0.0, 1.0)
    later = t > t0
    moving = later & (s < 1.0)
    values[later] = b
    values[moving] = a + (b - a) * minimum_jerk(s[moving])[:, None]


def zmp_reference(t: np.ndarray, feet: dict[str, np.ndarray], plan: list[Step], step_time: float) -> np.ndarray:
    """Reference ZMP [m], shape (N, 2): feet midpoint, stance soles, feet midpoint (module docstring)."""
    point = 0.5 * (feet["left"][:2] + feet["right"][:2])
    ref = np.tile(point, (len(t), 1))
    soles = {side: np.asarray(p[:2], dtype=np.float64) for side, p in feet.items()}
    for step in plan:
        stance = "left" if step.side == "right" else "right"
        begin = step.touchdown - step_time
        _transfer(t, ref, begin, step.liftoff, point, soles[stance])
        point, soles[step.side] = soles[stance], step.end[:2]
    end = plan[-1].touchdown
    _transfer(t, ref, end, end + step_time, point, 0.5 * (soles["left"] + soles["right"]))
    return ref


def foot_trajectory(t: np.ndarray, start: np.ndarray, plan: list[Step], side: str, swing_height: float):
    """Sole position [m] (N, 3) and contact flag (N,) of one foot (module docstring)."""
    position = np.tile(np.asarray(start, dtype=np.float64), (len(t), 1))
    contact = np.ones(len(t))
    for step in (s for s in plan if s.side == side):
        _transfer(t, position, step.liftoff, step.touchdown, step.start, step.end)
        airborne = (t > step.liftoff) & (t < step.touchdown)
        s = (t[airborne] - step.liftoff) / (step.touchdown - step.liftoff)
        position[airborne, 2] = step.start[2] + swing_height * 64.0 * (s * (1.0 - s)) ** 3
        contact[airborne] = 0.0
    position[contact == 1.0, 2] = 0.0
    return position, contact


def generate_walk(
    robot,
    speed_kmh: float,
    steps: int,
    dt: float = 0.005,
    step_time: float | None = None,
    double_support_ratio: float = 0.2,
    swing_height: float = 0.04,
    first_swing: str = "right",
    horizon: float = HORIZON,
) -> GaitPattern:
    """A straight walk along +x on the cart-table model, by preview control.

    Args:
        robot: The :class:`~gaitfix.robot.model.Robot`.
        speed_kmh: Walking speed [km/h]; step length L = v T.
        steps: Number of steps (swings), at least 2: a half step, ``steps − 2`` full
            steps, and a last step that brings the feet together.
        dt: Sample period [s].
        step_time: Step period T [s]; None chooses it by the cadence rule.
        double_support_ratio: Double support share of each step, in (0, 1).
        swing_height: Peak sole height of the swing foot [m].
        first_swing: The foot that steps first.
        horizon: Preview horizon [s].

    Returns:
        The pattern (file contract columns plus ``fz`` = m g [N]), source
        ``"generate walk <speed> km/h"``.

    Raises:
        InputError: bad arguments, or a step longer than the legs reach.
    """
    speed = speed_kmh / 3.6
    if not (speed > 0 and steps >= 2 and dt > 0 and 0 < double_support_ratio < 1 and swing_height >= 0):
        raise InputError(
            "generate walk needs speed > 0, steps ≥ 2, dt > 0, 0 < double_support_ratio < 1, swing_height ≥ 0"
        )
    if first_swing not in FOOT_PREFIX:
        raise InputError(f"first_swing must be 'left' or 'right', not {first_swing!r}")
    standard = robot.standard
    com_height = float(standard.com[2])
    longest = max_step_length(robot)
    if step_time is None:
        step_time = cadence_step_time(speed, com_height)
        if speed * step_time > longest:
            step_time = math.floor(longest / speed / STEP_TIME_RESOLUTION) * STEP_TIME_RESOLUTION
        if step_time < MIN_STEP_TIME:
            raise InputError(f"{speed_kmh:g} km/h is too fast for {robot.name}: steps would be shorter than {MIN_STEP_TIME} s")
    elif not step_time > 0:
        raise InputError(f"step_time must be positive, got {step_time!r}")
    length = speed * step_time
    if length > longest + 1e-12:
        raise InputError(
            f"step length {length:.3f} m ({speed_kmh:g} km/h × {step_time:g} s) exceeds {robot.name}'s reach of "
            f"{longest:.3f} m; use a shorter step_time"
        )

    feet = {side: np.asarray(standard.feet[side], dtype=np.float64) for side in FOOT_PREFIX}
    plan = plan_steps(feet, length, step_time, steps, double_support_ratio, first_swing)
    duration = plan[-1].touchdown + step_time + STAND_AFTER
    t = np.arange(int(round(duration / dt)) + 1) * dt
    ref = zmp_reference(t, feet, plan, step_time)
    cart_x, _, _, zmp_x = preview_control(ref[:, 0], dt, com_height, GRAVITY, horizon)
    cart_y, _, _, zmp_y = preview_control(ref[:, 1], dt, com_height, GRAVITY, horizon)

    offset = standard.body_position - standard.com
    zeros = np.zeros(len(t))
    columns = {"t": t, "zmp_x": zmp_x, "zmp_y": zmp_y}
    body = (cart_x + offset[0], cart_y + offset[1], np.full(len(t), standard.body_position[2]), zeros, zeros, zeros)
    columns.update({f"body_{s}": v for s, v in zip(POSE_SUFFIXES, body)})
    contacts = {}
    for side, prefix in FOOT_PREFIX.items():
        position, contacts[prefix] = foot_trajectory(t, feet[side], plan, side, swing_height)
        pose = (position[:, 0], position[:, 1], position[:, 2], zeros, zeros, zeros)
        columns.update({f"{prefix}_{s}": v for s, v in zip(POSE_SUFFIXES, pose)})
    for prefix in FOOT_PREFIX.values():
        columns[f"{prefix}_contact"] = contacts[prefix]
    columns["fz"] = np.full(len(t), robot.mass * GRAVITY)
    return GaitPattern.from_columns(columns, f"generate walk {float(speed_kmh)!r} km/h")
