"""A run straight along +x, with flight phases, designed on a point mass at the CoM (no knees).

The approximate model is a point mass ``m`` at the CoM ``c = (x, y, z)``; the body carries it at
the rest offset of the walk (:func:`~gaitfix.generate.walk.body_to_com_at_rest`), upright. Every
derivative is the central difference method.md prescribes for the detailed model (ends padded at
rest), so a robot with massless legs follows the pattern with no dynamics error.

Timeline, in whole samples (stance ``T_s``, flight ``T_f``, step period ``T = T_s + T_f``):

- stand ``STAND_BEFORE`` at the standard feet, ZMP at their midpoint; double support while the ZMP
  moves (smooth step, ``SHIFT_TIME``) to the first stance sole;
- ``steps`` running steps, each a stance (one foot flat in contact, the other 0) and a flight (both
  0). The first stance starts from standing: the other foot lifts off at its start. Landing ``i``
  puts its foot ``a_i L`` ahead of the previous footprint, ``L = v T``, ``a = ½, ¾, 1 … 1, ¾, ½, ¼``
  (speed ramps as in the walk, so the legs reach);
- a final stance on the last landing foot, while the other comes down beside it; double support
  while the ZMP returns to the feet's midpoint, then standing ``STAND_AFTER``.

Timing rule, speed ``v`` [m/s], CoM height ``z_c`` [m] (both rounded to 10 ms): the stance sweeps the
CoM over ``STANCE_SWEEP z_c`` around the foot, ``T_s = 0.54 z_c / v``; the flight scales with the
pendulum time (dynamic similarity), ``T_f = 0.3 √(z_c / g)``. biped130 at 6 km/h: 0.22 s, 0.08 s.

Vertical. The force ``F_z`` is ``m g`` standing, 0 in flight, and in stance a bump with no jump of
force or force rate, ``s`` running over the stance's samples strictly inside (0, 1):

    φ(s) = s² (1 − s)²,   F_z = A φ   (first stance m g (1 − μ) + A φ, last m g μ + A φ, μ = smooth_step).

``A`` follows from discrete momentum balance: with ``v_{k+½} = (z_{k+1} − z_k)/Δt``,
``v_{k+½} = v_{k−½} + Δt (F_z,k / m − g)``; a flight of ``n_f`` samples is symmetric when it starts
at ``+g n_f Δt / 2`` and ends at the opposite, so each stance turns the incoming vertical velocity
(0 for the first) into that (0 for the last). ``z`` follows by the same recursion, hence flights are
ballistic to rounding; a smooth step in the final double support takes up the height drift, and
``F_z = m (z̈ + g)`` there (central differences).

Horizontal, per axis, with the ZMP ``p`` (stance: the sole origin; double support: the smooth
transfer; flight: the CoM's ground projection, not used): ``ẍ = a (x − p)``, ``a = F_z / (m z)``
(0 in flight). Over the whole pattern at once, ends at rest (``x_{−1} = x_0``, ``x_N = x_{N−1}``),
a tridiagonal system as :func:`gaitfix.compensation.refine.solve_pendulum`:

    (x_{k+1} − 2 x_k + x_{k−1}) / Δt² − a_k x_k = −a_k p_k .

Its solution anticipates each step (like preview control) and is bounded both ways. The model's
own ZMP ``x − z ẍ m / F_z`` is then ``p`` wherever a foot supports (written as such), and flights
have ``ẍ = ÿ = 0``.

Feet: a stance sole holds its pose, flat, z = 0; a swing runs from lift-off to touchdown (flight,
the other stance, flight; the first and last swings one stance and one flight) with the walk's
smooth step in x, y and ``h 256 s⁴ (1 − s)⁴`` in z (:func:`~gaitfix.generate.footsteps.foot_trajectory`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_banded

from gaitfix.errors import InputError
from gaitfix.generate.footsteps import Step, foot_trajectory, smooth_step
from gaitfix.generate.preview import GRAVITY
from gaitfix.generate.walk import REACH_LIMIT, body_to_com_at_rest, leg_extension
from gaitfix.pattern import FOOT_PREFIX, POSE_SUFFIXES, GaitPattern

STAND_BEFORE = 1.6  # [s] standing before the ZMP moves to the first stance foot
STAND_AFTER = 1.5  # [s] standing after the ZMP is back at the feet's midpoint
SHIFT_TIME = 0.5  # [s] ZMP transfer in the first and last double supports (and the height correction)
STANCE_SWEEP = 0.54  # the stance sweeps the CoM over this times z_c
FLIGHT_COEFFICIENT = 0.3  # flight time over √(z_c / g)
PHASE_TIME_PER_SECOND = 100  # stance and flight times from the rule are whole 10 ms
SWING_HEIGHT = 0.06  # [m] peak sole height of a swing
RAMP_UP = (0.5, 0.75)  # advances [L] of the first landings
RAMP_DOWN = (0.75, 0.5, 0.25)  # advances [L] of the last landings
OTHER = {"left": "right", "right": "left"}


def run_timing(speed: float, com_height: float, g: float = GRAVITY) -> tuple[float, float]:
    """Stance and flight times [s] of the timing rule for speed [m/s] and CoM height [m]."""
    def rounded(value: float) -> float:
        return max(round(value * PHASE_TIME_PER_SECOND), 1) / PHASE_TIME_PER_SECOND

    return rounded(STANCE_SWEEP * com_height / speed), rounded(FLIGHT_COEFFICIENT * math.sqrt(com_height / g))


def landing_advance(i: int, steps: int) -> float:
    """Advance of landing ``i`` (1 … steps) over the previous footprint, as a fraction of L."""
    up = RAMP_UP[i - 1] if i <= len(RAMP_UP) else 1.0
    from_end = steps - i
    down = RAMP_DOWN[-1 - from_end] if from_end < len(RAMP_DOWN) else 1.0
    return min(up, down)


@dataclass(frozen=True)
class Stance:
    """Single support on ``side`` over samples ``[start, end)`` with the sole at ``foot`` (x, y, z, yaw) [m, rad]."""

    side: str
    start: int
    end: int
    foot: np.ndarray


def schedule(feet: dict, length: float, steps: int, first_swing: str, n_stand: int, n_shift: int,
             n_stance: int, n_flight: int) -> list[Stance]:
    """The ``steps + 1`` stances (the last one brings the other foot down), sole positions ``feet`` (3,)."""
    side, foot = OTHER[first_swing], np.append(feet[OTHER[first_swing]], 0.0)
    start, stances = n_stand + n_shift, []
    for i in range(steps + 1):
        if i:
            side, foot = OTHER[side], np.array([foot[0] + landing_advance(i, steps) * length, feet[OTHER[side]][1],
                                                0.0, 0.0])
        stances.append(Stance(side, start, start + n_stance, foot))
        start += n_stance + n_flight
    return stances


def stance_bump(s: np.ndarray) -> np.ndarray:
    """φ(s) = s² (1 − s)²: zero with zero slope at touchdown (s = 0) and take-off (s = 1)."""
    return s**2 * (1.0 - s) ** 2


def flights(stances: list[Stance], n: int, n_flight: int) -> np.ndarray:
    """True at the flight samples (after each stance but the last), shape (N,)."""
    flight = np.zeros(n, dtype=bool)
    for st in stances[:-1]:
        flight[st.end:st.end + n_flight] = True
    return flight


def vertical(stances: list[Stance], flight: np.ndarray, n_flight: int, mass: float, z0: float, crouch: float,
             dt: float, n_shift: int, g: float = GRAVITY) -> tuple[np.ndarray, np.ndarray]:
    """CoM height z [m] and vertical force F_z [N] (N,) (module docstring, "Vertical").

    Standing at ``z0`` [m]; each stance starts at ``z0 − crouch`` [m], reached and left in the
    double supports of the first and last ``n_shift`` samples around the run.
    """
    n = len(flight)
    force = np.where(flight, 0.0, mass * g)
    takeoff = 0.5 * g * n_flight * dt  # [m/s] vertical speed leaving a stance, minus that landing
    for i, st in enumerate(stances):
        first, final, n_s = i == 0, i == len(stances) - 1, st.end - st.start
        s = np.arange(1, n_s + 1) / (n_s + 1)
        mu, phi = smooth_step(s), stance_bump(s)
        shapes = np.stack([phi, phi * (1.0 - 2.0 * s)])
        base = mass * g * ((1.0 - mu) if first else mu if final else 0.0 * s)
        w0, v_out = (0.0 if first else -takeoff), (0.0 if final else takeoff)
        rise = 0.0 if final else dt * takeoff
        # velocity change and rise over the stance, linear in the accelerations F_z,j / m − g
        weights = np.stack([np.full(n_s, dt), dt**2 * (n_s - np.arange(n_s))])
        target = np.array([v_out - w0, rise - dt * n_s * w0]) - weights @ (base / mass - g)
        amplitudes = np.linalg.solve(weights @ shapes.T / mass, target)
        force[st.start:st.end] = base + amplitudes @ shapes
    velocity = dt * np.cumsum(force / mass - g)  # v_{k+½}, from rest
    z = (z0 - crouch) + np.concatenate([[0.0], dt * np.cumsum(velocity[:-1])])
    k, first, last = np.arange(n), stances[0].start, stances[-1].end  # z is constant after last (to rounding)
    z += crouch * (1.0 - smooth_step(np.clip((k - (first - n_shift)) / n_shift, 0.0, 1.0)))
    z += (z0 - z[last]) * smooth_step(np.clip((k - (last - 1)) / n_shift, 0.0, 1.0))
    z[last - 1 + n_shift:] = z0
    padded = np.concatenate([z[:1], z, z[-1:]])
    force = np.where(flight, 0.0, mass * ((padded[2:] - 2.0 * z + padded[:-2]) / dt**2 + g))
    return z, force


def solve_horizontal(a: np.ndarray, p: np.ndarray, dt: float) -> np.ndarray:
    """x (N,) [m] with ``D²x − a x = −a p``, ends at rest (module docstring, "Horizontal")."""
    inv = 1.0 / dt**2
    bands = np.zeros((3, len(a)))
    bands[0, 1:] = inv
    bands[2, :-1] = inv
    bands[1] = -2.0 * inv - a
    bands[1, [0, -1]] += inv  # x_{−1} = x_0, x_N = x_{N−1}
    return solve_banded((1, 1), bands, -a * p)


def run_columns(robot, speed: float, steps: int, dt: float, stance_time: float, flight_time: float,
                crouch: float, swing_height: float, first_swing: str) -> dict:
    """The pattern's columns for speed [m/s], stance and flight times [s] (module docstring)."""
    standard, mass = robot.standard, robot.mass
    offset = body_to_com_at_rest(robot)
    z0 = float(standard.body_position[2] - offset[2])
    feet = {side: np.asarray(standard.feet[side], dtype=np.float64) for side in FOOT_PREFIX}
    n_stand, n_shift, n_after = (int(round(d / dt)) for d in (STAND_BEFORE, SHIFT_TIME, STAND_AFTER))
    n_stance, n_flight = max(int(round(stance_time / dt)), 3), max(int(round(flight_time / dt)), 1)
    length = speed * (n_stance + n_flight) * dt
    stances = schedule(feet, length, steps, first_swing, n_stand, n_shift, n_stance, n_flight)
    last = stances[-1]
    n = last.end + n_shift + n_after
    t = np.arange(n) * dt
    flight = flights(stances, n, n_flight)
    z, fz = vertical(stances, flight, n_flight, mass, z0, crouch, dt, n_shift)

    # ZMP: the standard feet's midpoint, to the first stance sole, stance soles, back to the midpoint.
    k = np.arange(n)
    first, end_point = stances[0].foot[:2], np.array([last.foot[0], 0.5 * (feet["left"][1] + feet["right"][1])])
    middle = 0.5 * (feet["left"][:2] + feet["right"][:2])
    p = middle + (first - middle) * smooth_step(np.clip((k - n_stand) / n_shift, 0.0, 1.0))[:, None]
    for st in stances:
        p[st.start:] = st.foot[:2]
    p[last.end:] = last.foot[:2] + (end_point - last.foot[:2]) * smooth_step(
        np.clip((k[last.end:] - (last.end - 1)) / n_shift, 0.0, 1.0))[:, None]
    a = fz / (mass * z)
    com = np.stack([solve_horizontal(a, p[:, j], dt) for j in range(2)], axis=1)
    zmp = np.where(flight[:, None], com, p)

    # Swings: lift-off at the last sample in contact, touchdown at the first sample in contact again.
    # Landing i (stance i ≥ 1) starts from footprint i − 2 (the standing foot for i = 1).
    standing = {side: np.append(feet[side], 0.0) for side in FOOT_PREFIX}
    plans = {side: [] for side in FOOT_PREFIX}
    landings = [(st.side, st.foot, st.start, i) for i, st in enumerate(stances) if i]
    landings.append((OTHER[last.side], np.array([last.foot[0], feet[OTHER[last.side]][1], 0.0, 0.0]), last.end,
                     len(stances)))
    for side, foot, touchdown, i in landings:
        start, liftoff = (standing[side], stances[0].start - 1) if i == 1 else (stances[i - 2].foot, stances[i - 2].end - 1)
        plans[side].append(Step(side, t[liftoff], t[touchdown], start, foot))

    zeros = np.zeros(n)
    columns = {"t": t, "zmp_x": zmp[:, 0], "zmp_y": zmp[:, 1]}
    body = (com[:, 0] + offset[0], com[:, 1] + offset[1], z + offset[2])
    columns.update({f"body_{s}": v for s, v in zip(POSE_SUFFIXES, (*body, zeros, zeros, zeros))})
    contacts = {}
    for side, prefix in FOOT_PREFIX.items():
        pose, contacts[f"{prefix}_contact"] = foot_trajectory(t, np.append(feet[side], 0.0), plans[side], side,
                                                              swing_height)
        columns.update({f"{prefix}_{s}": v for s, v in zip(POSE_SUFFIXES, (*pose[:, :3].T, zeros, zeros, pose[:, 3]))})
    columns.update(contacts)
    columns["fz"] = fz
    return columns


def generate_run(
    robot,
    speed_kmh: float,
    steps: int,
    dt: float = 0.005,
    stance_time: float | None = None,
    flight_time: float | None = None,
    swing_height: float = SWING_HEIGHT,
    first_swing: str = "right",
) -> GaitPattern:
    """A run straight along +x with flight phases, on a point mass at the CoM (module docstring).

    Args:
        robot: The :class:`~gaitfix.robot.model.Robot`.
        speed_kmh: Running speed [km/h] of the full steps (L = v (T_s + T_f)).
        steps: Number of running steps (stance + flight), at least 2.
        dt: Sample period [s]; phases are whole samples.
        stance_time: Stance time T_s [s]; None: the timing rule (:func:`run_timing`).
        flight_time: Flight time T_f [s]; None: the timing rule.
        swing_height: Peak sole height of a swing [m].
        first_swing: ``"left"`` or ``"right"``, the foot that lifts off first.

    Returns:
        The pattern (contract columns plus ``fz`` [N]), source ``"generate run <v> km/h"``.

    Raises:
        InputError: bad arguments, or the legs cannot reach (run slower or shorten the stance).
    """
    if not (speed_kmh > 0 and steps >= 2 and dt > 0 and swing_height >= 0):
        raise InputError("generate run needs speed > 0, steps ≥ 2, dt > 0, swing_height ≥ 0")
    if first_swing not in FOOT_PREFIX:
        raise InputError(f"first_swing must be 'left' or 'right', not {first_swing!r}")
    for name, value in (("stance_time", stance_time), ("flight_time", flight_time)):
        if value is not None and not (value >= 3 * dt if name == "stance_time" else value >= dt):
            raise InputError(f"{name} must be at least {3 if name == 'stance_time' else 1} samples, got {value!r}")
    speed = speed_kmh / 3.6
    rule = run_timing(speed, float(robot.standard.body_position[2] - body_to_com_at_rest(robot)[2]))
    stance_time, flight_time = stance_time or rule[0], flight_time or rule[1]
    columns = run_columns(robot, speed, steps, dt, stance_time, flight_time, swing_height, first_swing)
    extension = leg_extension(robot, columns)
    if extension > REACH_LIMIT:
        raise InputError(
            f"{speed_kmh:g} km/h with {stance_time:.3g} s stance and {flight_time:.3g} s flight stretches "
            f"{robot.name}'s legs to {extension:.3f} of their length (at most {REACH_LIMIT}); run slower"
        )
    return GaitPattern.from_columns(columns, f"generate run {float(speed_kmh)!r} km/h")
