"""A walk, straight along +x or turning, designed on the cart-table model (no knees), by ZMP preview control.

Timeline (t [s]; step time T, double support T_ds = r T, single support T − T_ds):

- Standing at the standard posture's feet for ``max(1.0 s, horizon)``, ZMP reference at the
  feet's midpoint: as long as the preview, so the controller starts from rest with nothing to do.
- Step ``i`` occupies ``[t_0 + i T, t_0 + (i+1) T)``: double support while the ZMP reference
  moves (straight line, smooth-step timing) to the stance sole's origin, then single support
  while the swing foot moves; it lands at the step's end. Footprints advance by ``a_i L``:
  ``a_0 = ½``, then 1, then ``¾, ½, ¼`` before the last step (``a = 0``, feet side by side): to
  stop in one step a footprint would have to lie about ``ẋ √(z_c/g)`` (the capture point) ahead.
  Turning ``turn`` [rad] per step, they follow an arc (:mod:`gaitfix.generate.footsteps`).
- The ZMP reference returns to the feet's midpoint over one T; standing then at least 1.5 s and
  until the cart is at rest (speed ≤ 1 µm/s), since docs/method.md pads a pattern's ends at rest.

Cadence rule, speed ``v`` [m/s]: dynamic similarity (Alexander 1976: stride / leg = 2.3 Fr^0.3
for humans), with the pendulum length ``z_c`` as the leg and a smaller constant for flat feet:

    Fr = v² / (g z_c),    T = 0.8 z_c Fr^0.3 / v  (rounded to 10 ms),    L = v T.

Reach: each leg's hip-pitch-to-ankle distance stays within 0.99 of thigh + shin (knee bent
≥ 0.28 rad) over the whole pattern; if the rule's T does not, T is shortened by 10 ms until it
does (a given ``step_time`` that does not is an error). Flat feet at the standard body height
reach ±√(l² − h²) around the hip (biped130: ±0.22 m), so fast walks get short, quick steps.
Hips turn with the body, ankles with the soles. A turning walk must also keep the soles'
rectangles apart in the ground plane all along (:func:`sole_clearance`; the swing foot moves
along the chord of the arc, which the outer foot cuts in towards the stance foot), or it is an error.

Swing foot over single support, ``s = (t − t_lift) / (t_touch − t_lift)`` ∈ [0, 1]:

    x, y, yaw = start + (end − start) μ(s),   μ(s) = 35 s⁴ − 84 s⁵ + 70 s⁶ − 20 s⁷ ;   z = h_swing 256 s⁴ (1 − s)⁴

(zero velocity, acceleration and jerk at lift-off and touchdown); a foot in contact holds its pose,
sole flat. The body's yaw ψ moves over each step, by the same smooth step, from the feet's mean yaw before
it to that after it. The body carries the cart at the standard body height, roll = pitch = 0:
``body_xy = cart_xy + R(ψ) (body − com)_xy`` of the detailed model standing on the standard
feet with its CoM above their midpoint (:func:`body_to_com_at_rest`), the offset turning with it.
The ZMP reference is a path in the plane, so the x and y controllers do not see the turning.
The desired ZMP is the cart-table's own ZMP of the sampled cart motion (not the reference), ẍ
taken as docs/method.md, "Derivatives", takes it (central differences, ends padded at rest), so a
robot with massless legs has no dynamics error:

    p_k = x_k − (z_c/g) (x_{k+1} − 2 x_k + x_{k−1}) / Δt².

It differs from the controller's ``x_k − (z_c/g) ẍ_k`` by ``(z_c/g) (Δt/6) (u_k − u_{k−1})``,
the jerk's change over a sample (≤ 1.5 mm for biped130 at 4 km/h).
"""

from __future__ import annotations

import math

import numpy as np

from gaitfix.errors import InputError
from gaitfix.generate.climb import climb_preview, com_height_path, point_mass_zmp, second_difference, zmp_lever
from gaitfix.generate.footsteps import body_heading, foot_trajectory, plan_steps, smooth_step, zmp_reference
from gaitfix.generate.preview import GRAVITY, HORIZON, preview_control
from gaitfix.generate.terrain import Slope, Stairs, check_ground, nose_clearance, stairs_for
from gaitfix.geometry.lie import rpy_matrix
from gaitfix.kinematics.com_input import body_to_com_at_rest
from gaitfix.kinematics.standard_posture import standard_posture
from gaitfix.pattern.columns import FOOT_PREFIX, POSE_SUFFIXES
from gaitfix.pattern.contract import time_step_problem
from gaitfix.pattern.gait_pattern import GaitPattern

STAND_BEFORE = 1.0  # [s] shortest standing before the first step (at least the horizon)
STAND_AFTER = 1.5  # [s] shortest standing after the ZMP reference is back at the midpoint
MAX_STAND_AFTER = 6.0  # [s] longest; the walk ends at the first sample at rest after STAND_AFTER
REST_SPEED = 1e-6  # [m/s] at rest: cart speed at most this (the end's rest padding errs < 0.02 mm)
REST_ACCELERATION = 1e-5  # [m/s²] at rest: cart acceleration at most this
CADENCE_COEFFICIENT = 0.8  # cadence rule: step length over z_c at Froude number 1
FROUDE_EXPONENT = 0.3
STEP_TIME_PER_SECOND = 100  # the step time is a whole number of 10 ms
MIN_STEP_TIME = 0.15  # [s] shortest step time: given, or the reach limit shortening the cadence rule's
REACH_LIMIT = 0.99  # largest hip-pitch-to-ankle distance over the leg's thigh + shin
MAX_TURN = math.pi / 4  # [rad] largest heading change per step (the soles' clearance limits it first)


def cadence_step_time(speed: float, com_height: float, g: float = GRAVITY) -> float:
    """Step time T [s] of the cadence rule for speed [m/s] and CoM height z_c [m]."""
    length = CADENCE_COEFFICIENT * com_height * (speed**2 / (g * com_height)) ** FROUDE_EXPONENT
    return max(round(length / speed * STEP_TIME_PER_SECOND), 1) / STEP_TIME_PER_SECOND


def _carried(columns: dict, prefix: str, offset: np.ndarray) -> np.ndarray:
    """World positions [m] (N, 3) of a point ``offset`` [m] from frame ``prefix`` (body or sole), turning with it."""
    position = np.stack([columns[f"{prefix}_{a}"] for a in "xyz"], axis=1)
    rpy = np.stack([columns[f"{prefix}_{a}"] for a in ("roll", "pitch", "yaw")], axis=1)
    return position + rpy_matrix(rpy) @ offset


def leg_extension(robot, columns: dict) -> float:
    """Largest hip-centre-to-ankle distance over thigh + shin, over samples and legs.

    Hip and ankle are where they are at the standard posture, relative to the body and to the sole,
    turning with them (:attr:`~gaitfix.kinematics.standard_posture.StandardPosture.hip_in_body`,
    :attr:`~gaitfix.kinematics.standard_posture.StandardPosture.ankle_in_sole`, ``leg_length``).
    """
    standard, worst = standard_posture(robot), 0.0
    for side, prefix in FOOT_PREFIX.items():
        hips = _carried(columns, "body", standard.hip_in_body[side])
        ankles = _carried(columns, prefix, standard.ankle_in_sole[side])
        worst = max(worst, float(np.max(np.linalg.norm(hips - ankles, axis=1))) / standard.leg_length[side])
    return worst


def sole_clearance(robot, columns: dict) -> tuple[float, int]:
    """Smallest separation [m] of the two soles' rectangles in the ground plane, and its sample.

    Along the best separating axis (edge normals; a lower bound of the distance); negative: they overlap.
    """
    corners = [np.stack([_carried(columns, prefix, c)[:, :2] for c in robot.legs[side].sole_corners], axis=1)
               for side, prefix in FOOT_PREFIX.items()]  # (N, 4, 2) per foot
    edges = np.concatenate([np.roll(c, -1, axis=1) - c for c in corners], axis=1)  # (N, 8, 2)
    normals = np.stack([-edges[..., 1], edges[..., 0]], axis=-1) / np.linalg.norm(edges, axis=-1, keepdims=True)
    a, b = (np.einsum("nkd,ncd->nkc", normals, c) for c in corners)
    gap = np.maximum(b.min(axis=-1) - a.max(axis=-1), a.min(axis=-1) - b.max(axis=-1)).max(axis=-1)
    return float(gap.min()), int(gap.argmin())


def sampled_cart_zmp(x: np.ndarray, dt: float, com_height: float, g: float = GRAVITY) -> np.ndarray:
    """Cart-table ZMP [m] of cart samples ``x`` [m] (N,) with ẍ by central differences, ends at rest."""
    padded = np.concatenate([x[:1], x, x[-1:]])
    return x - (com_height / g) * ((padded[2:] - 2.0 * x + padded[:-2]) / dt**2)


def ground_for(robot, stairs: tuple | None, slope: float, steps: int, length: float):
    """The :mod:`~gaitfix.generate.terrain` ground of a walk: ``stairs`` ``(rise, tread or None)`` [m] (tread
    None: the step length ``length`` [m]), else a ``slope`` [rad], else None (level ground at z = 0)."""
    if stairs is not None:
        rise, tread = stairs
        sole_rect = robot.legs[next(iter(FOOT_PREFIX))].sole_rect
        return stairs_for(rise, length if tread is None else tread, steps, 0.0, sole_rect)
    return Slope(angle=slope, origin=0.0) if slope else None


def swing_climb(robot, ground):
    """The height a swing gains, ``climb(step, s)`` [m] (:func:`~gaitfix.generate.footsteps.foot_trajectory`):
    on a slope ``(z_1 − z_0) μ(s)``, the sole's path parallel to it; on stairs a smooth step per stair it crosses
    (:meth:`~gaitfix.generate.terrain.Stairs.swing_rise`)."""
    if isinstance(ground, Slope):
        return lambda step, s: (step.end[2] - step.start[2]) * smooth_step(s)
    rect = robot.legs[next(iter(FOOT_PREFIX))].sole_rect
    return lambda step, s: ground.swing_rise(float(step.start[0]), float(step.end[0]), rect, s)


def walk_columns(robot, speed: float, steps: int, dt: float, step_time: float, ratio: float,
                 swing_height: float, first_swing: str, horizon: float, turn: float = 0.0,
                 stairs: tuple | None = None, slope: float = 0.0) -> dict:
    """The pattern's columns for speed [m/s] and step time T [s] (module docstring); on stairs or a slope
    (:func:`ground_for`) the footprints, swings and CoM height follow the ground (:mod:`gaitfix.generate.climb`)."""
    standard = standard_posture(robot)
    offset = body_to_com_at_rest(robot)
    com_height = float(standard.body_position[2] - offset[2])
    feet = {side: np.asarray(standard.feet[side], dtype=np.float64) for side in FOOT_PREFIX}
    t0 = max(STAND_BEFORE, horizon)
    ground = ground_for(robot, stairs, slope, steps, speed * step_time)
    if ground is None:
        plan = plan_steps(feet, speed * step_time, step_time, steps, ratio, first_swing, t0, turn)
    elif isinstance(ground, Stairs):
        feet = {side: np.array([p[0], p[1], 0.0]) for side, p in feet.items()}
        plan = plan_steps(feet, ground.tread, step_time, steps, ratio, first_swing, t0,
                          advances=[1.0] * (steps - 1) + [0.0], height=ground.height)
    else:
        feet = {side: np.array([p[0], p[1], 0.0]) for side, p in feet.items()}
        plan = plan_steps(feet, speed * step_time, step_time, steps, ratio, first_swing, t0, height=ground.height)
    settled = plan[-1].touchdown + step_time  # the ZMP reference is constant from here on
    t = np.arange(int(round((settled + MAX_STAND_AFTER) / dt)) + 1) * dt
    ref = zmp_reference(t, feet, plan, step_time)
    if ground is None:
        cart_x, speed_x, acc_x, _ = preview_control(ref[:, 0], dt, com_height, GRAVITY, horizon)
        cart_y, speed_y, acc_y, _ = preview_control(ref[:, 1], dt, com_height, GRAVITY, horizon)
    else:
        com_z = com_height_path(t, feet, plan, step_time, com_height)
        lever = zmp_lever(com_z, ref[:, 2], dt)
        cart_x, speed_x, acc_x = climb_preview(ref[:, 0], lever, dt, com_height, horizon)
        cart_y, speed_y, acc_y = climb_preview(ref[:, 1], lever, dt, com_height, horizon)
    still = (np.maximum(abs(speed_x), abs(speed_y)) <= REST_SPEED) & (t >= settled + STAND_AFTER - 1e-9)
    still &= np.maximum(abs(acc_x), abs(acc_y)) <= REST_ACCELERATION
    n = int(np.argmax(still)) + 1 if still.any() else len(t)
    t, cart_x, cart_y = t[:n], cart_x[:n], cart_y[:n]
    zeros = np.zeros(len(t))
    if ground is None:
        columns = {"t": t, **{f"zmp_{a}": sampled_cart_zmp(c, dt, com_height) for a, c in (("x", cart_x), ("y", cart_y))}}
        body_z = np.full(len(t), standard.body_position[2])
    else:
        lever, com_z = zmp_lever(com_z[:n], ref[:n, 2], dt), com_z[:n]
        columns = {"t": t, "zmp_x": point_mass_zmp(cart_x, lever, dt), "zmp_y": point_mass_zmp(cart_y, lever, dt),
                   "zmp_z": ref[:n, 2].copy()}
        body_z = standard.body_position[2] + (com_z - com_height)
    yaw = body_heading(t, plan, step_time)
    cos, sin = np.cos(yaw), np.sin(yaw)
    body_x, body_y = cart_x + (cos * offset[0] - sin * offset[1]), cart_y + (sin * offset[0] + cos * offset[1])
    poses = {"body": (body_x, body_y, body_z, yaw, zeros)}
    contacts = {}
    climb = None if ground is None else swing_climb(robot, ground)
    pitch = zeros if ground is None else np.full(len(t), ground.pitch)
    for side, prefix in FOOT_PREFIX.items():
        start = np.append(feet[side], 0.0)
        pose, contacts[f"{prefix}_contact"] = foot_trajectory(t, start, plan, side, swing_height, climb)
        poses[prefix] = (*pose.T, pitch)
    for prefix, (x, y, z, psi, theta) in poses.items():
        columns.update({f"{prefix}_{s}": v for s, v in zip(POSE_SUFFIXES, (x, y, z, zeros, theta, psi))})
    columns.update(contacts)
    if ground is None:
        columns["fz"] = np.full(len(t), robot.mass * GRAVITY)
    else:
        columns["fz"] = robot.mass * (GRAVITY + second_difference(com_z, dt))
    return columns


MAX_SAMPLES = 1_000_000
"""Samples a generator makes at most (83 minutes at 200 Hz; 190 MB of columns)."""
MAX_SPEED_KMH = 100.0
"""[km/h] Faster than any legged robot or human runs (Bolt: 44 km/h)."""
MAX_PHASE_TIME = 10.0
"""[s] Longest step, stance or flight time a generator takes."""


def check_generator_numbers(command: str, **values: float | None) -> None:
    """Raise InputError naming the first argument that is not a finite number (None: not given), ``dt``
    outside the range patterns take (:func:`~gaitfix.pattern.contract.time_step_problem`), ``speed_kmh`` above
    :data:`MAX_SPEED_KMH` or a phase time (``*_time``) above :data:`MAX_PHASE_TIME`: before anything is
    computed from them (``dt = 5e-12`` asked 4.37 TiB, ``speed = 1e300`` overflowed)."""
    for name, value in values.items():
        if value is not None and not math.isfinite(value):
            raise InputError(f"{command}: {name} must be a finite number, got {value!r}")
    if values.get("dt") is not None and time_step_problem(values["dt"]) is not None:
        raise InputError(f"{command}: dt: {time_step_problem(values['dt'])}")
    if values.get("speed_kmh") is not None and values["speed_kmh"] > MAX_SPEED_KMH:
        raise InputError(f"{command}: speed {values['speed_kmh']!r} km/h is faster than any legged robot "
                         f"(at most {MAX_SPEED_KMH:g} km/h)")
    for name, value in values.items():
        if name.endswith("_time") and value is not None and value > MAX_PHASE_TIME:
            raise InputError(f"{command}: {name} {value!r} s is longer than {MAX_PHASE_TIME:g} s")


def check_sample_count(command: str, seconds: float, dt: float) -> None:
    """Raise InputError if ``seconds`` [s] of pattern at ``dt`` [s] are more than :data:`MAX_SAMPLES` samples."""
    if seconds / dt > MAX_SAMPLES:
        raise InputError(f"{command}: {seconds:.6g} s at {dt:g} s a sample is more than {MAX_SAMPLES} samples; "
                         "generate fewer steps or use a longer dt")


def _search(robot, speed_kmh, steps, dt, step_time, ratio, swing_height, first_swing, horizon,
            turn, stairs=None, slope=0.0) -> tuple[float, dict]:
    """Step time [s] and columns: ``step_time`` if given, else the cadence rule shortened to reach."""
    check_generator_numbers("generate walk", speed_kmh=speed_kmh, dt=dt, step_time=step_time,
                            double_support_ratio=ratio, swing_height=swing_height, horizon=horizon, turn=turn)
    if not (speed_kmh > 0 and steps >= 2 and dt > 0 and 0 < ratio < 1 and swing_height >= 0):
        raise InputError(
            "generate walk needs speed > 0, steps ≥ 2, dt > 0, 0 < double_support_ratio < 1, swing_height ≥ 0"
        )
    if first_swing not in FOOT_PREFIX:
        raise InputError(f"first_swing must be 'left' or 'right', not {first_swing!r}")
    if step_time is not None and not step_time >= MIN_STEP_TIME:
        raise InputError(f"generate walk: step_time {step_time!r} s is shorter than {MIN_STEP_TIME:g} s (almost 7 "
                         "steps a second, faster than any legged robot's cadence)")
    if not (math.isfinite(turn) and abs(turn) <= MAX_TURN):
        limit = f"{MAX_TURN:.3g} rad ({math.degrees(MAX_TURN):.0f}°)"
        raise InputError(f"turn must be a number of at most {limit} per step, got {turn!r}")
    check_ground(robot, stairs, slope, turn, min(standard_posture(robot).leg_length.values()))
    options, speed = (ratio, swing_height, first_swing, horizon, turn, stairs, slope), speed_kmh / 3.6
    period = step_time or cadence_step_time(speed, float(standard_posture(robot).com[2]))
    check_sample_count("generate walk", steps * period, dt)
    while True:
        columns = walk_columns(robot, speed, steps, dt, period, *options)
        extension = leg_extension(robot, columns)
        if extension <= REACH_LIMIT:
            break
        shorter = (round(period * STEP_TIME_PER_SECOND) - 1) / STEP_TIME_PER_SECOND
        fixed = step_time is not None or (stairs is not None and stairs[1] is not None)
        if (fixed or shorter < MIN_STEP_TIME - 1e-9) and (stairs is not None or slope):
            raise InputError(ground_reach_message(robot, stairs, slope, speed * period, extension))
        if step_time is not None or shorter < MIN_STEP_TIME - 1e-9:
            raise InputError(
                f"{speed_kmh:g} km/h with {period:.3g} s steps ({speed * period:.3f} m) stretches {robot.name}'s "
                f"legs to {extension:.3f} of their length (at most {REACH_LIMIT}); walk slower"
                + (" or use a shorter step_time" if step_time is not None else "")
            )
        period = shorter
    clearance, k = sole_clearance(robot, columns) if turn else (1.0, 0)
    if clearance <= 0.0:
        raise InputError(
            f"turning {turn:g} rad per step, {robot.name}'s soles overlap in the ground plane at t = "
            f"{columns['t'][k]:.3f} s; turn less"
        )
    if stairs is not None:
        check_nose_clearance(robot, columns, ground_for(robot, stairs, slope, steps, speed * period))
    return period, columns


def ground_reach_message(robot, stairs, slope, length: float, extension: float) -> str:
    """The one line of a stair or slope walk whose legs do not reach (``length``: the step length [m])."""
    stretch = f"stretch {robot.name}'s legs to {extension:.3f} of their length (at most {REACH_LIMIT})"
    if stairs is not None:
        tread = length if stairs[1] is None else stairs[1]
        return (f"generate walk: stairs of {stairs[0]:g} m rise and {tread:.3g} m tread {stretch}: the rise is beyond "
                "what the legs reach; lower the rise or shorten the tread")
    return (f"generate walk: a {math.degrees(slope):g}° slope with {length:.3g} m steps {stretch}; "
            "walk slower or on a gentler slope")


def check_nose_clearance(robot, columns: dict, stairs: Stairs) -> None:
    """Raise InputError if a swinging sole cuts a stair (:func:`~gaitfix.generate.terrain.nose_clearance`)."""
    for side, prefix in FOOT_PREFIX.items():
        rect = robot.legs[side].sole_rect
        airborne = columns[f"{prefix}_contact"] == 0.0
        gap, k = nose_clearance(stairs, columns[f"{prefix}_x"], columns[f"{prefix}_z"], rect, airborne)
        if gap < 0.0:
            raise InputError(f"generate walk: the {side} swing foot cuts a stair {-gap * 1e3:.1f} mm deep at "
                             f"t = {columns['t'][k]:.3f} s; raise the swing height or lower the rise")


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
    turn: float = 0.0,
    stairs: tuple[float, float | None] | None = None,
    slope: float = 0.0,
) -> GaitPattern:
    """A walk, straight along +x or turning, on the cart-table model, by preview control (module docstring).

    Args:
        robot: The :class:`~gaitfix.model.robot.Robot`.
        speed_kmh: Walking speed [km/h] of the full steps (L = v T).
        steps: Number of swings, at least 2; the last brings the feet together.
        dt: Sample period [s].
        step_time: Step time T [s]; None: the cadence rule within reach (:func:`choose_step_time`).
        double_support_ratio: Double support share of each step, in (0, 1).
        swing_height: Peak sole height of the swing foot [m].
        first_swing: ``"left"`` or ``"right"``, the foot that steps first.
        horizon: Preview horizon [s].
        turn: Heading change per step [rad] (positive: to the left), none on the first and last
            steps; at most π/4, and the soles must stay apart. 0 walks straight along +x.
        stairs: ``(rise, tread)`` [m]: a flight of ``steps − 1`` stairs, one footprint on each
            (:mod:`gaitfix.generate.terrain`); rise > 0 up, < 0 down; tread None: the step length.
        slope: Slope angle [rad] of the ground along +x (> 0 up), at most 20°; 0: level.

    Returns:
        The pattern (contract columns plus ``fz`` = m g [N]), source ``"generate walk <v> km/h"``
        (``", turning <turn> rad/step"`` appended when turning).

    Raises:
        InputError: bad arguments, or the legs cannot reach (with ``step_time``, or any T ≥ 0.15 s).
    """
    options = (double_support_ratio, swing_height, first_swing, horizon, turn, stairs, slope)
    period, columns = _search(robot, speed_kmh, steps, dt, step_time, *options)
    turning = f", turning {float(turn)!r} rad/step" if turn else ""
    ground = ground_for(robot, stairs, slope, steps, speed_kmh / 3.6 * period)
    on = f", {ground.describe()}" if ground is not None else ""
    return GaitPattern.from_columns(columns, f"generate walk {float(speed_kmh)!r} km/h{turning}{on}")


def choose_step_time(robot, speed_kmh: float, steps: int, dt: float = 0.005, double_support_ratio: float = 0.2,
                     swing_height: float = 0.04, first_swing: str = "right", horizon: float = HORIZON,
                     turn: float = 0.0, stairs: tuple | None = None, slope: float = 0.0) -> float:
    """The step time T [s] :func:`generate_walk` picks when not given one (same arguments)."""
    options = (double_support_ratio, swing_height, first_swing, horizon, turn, stairs, slope)
    return _search(robot, speed_kmh, steps, dt, None, *options)[0]
