"""A run straight along +x, with flight phases, designed on a point mass at the CoM (no knees).

The approximate model is a point mass ``m`` at the CoM ``c = (x, y, z)``; the body carries it at
the rest offset of the walk (:func:`~gaitfix.generate.walk.body_to_com_at_rest`), upright. Every
derivative is the central difference docs/method.md prescribes for the detailed model (ends padded at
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

Timing rule, speed ``v`` [m/s], standard body height ``h_b`` [m] (the legs' scale; both rounded to
10 ms): the stance sweeps the body over ``0.43 h_b``, ``T_s = 0.43 h_b / v``; the flight scales with
the pendulum time (dynamic similarity), ``T_f = 0.32 √(h_b / g)``. biped130 (h_b = 0.62 m) at
6 km/h: 0.16 s and 0.08 s, L = 0.40 m, 4.2 steps/s. Longer stances leave the trailing foot out of
reach at take-off (the swing's smooth step starts at rest), and its flat sole past the ankle's
−1 rad limit; ``stance_time``, ``flight_time`` override the rule.

Vertical. ``F_z = m g`` standing, 0 in flight, and in each stance a plateau ``φ`` with smooth-step
edges (:func:`stance_bump`, no jump of force or its first three derivatives at touchdown and
take-off), ``s`` running over the stance's samples strictly inside (0, 1):

    F_z = A φ(s) + B φ(s) (1 − 2s)    (first stance + m g (1 − μ(s)), last + m g μ(s); μ = smooth_step).

With ``v_{k+½} = (z_{k+1} − z_k)/Δt`` the recursion is ``v_{k+½} = v_{k−½} + Δt (F_z,k / m − g)``. A
flight of ``n_f`` samples is symmetric when it starts at ``v_f = g n_f Δt / 2`` and ends at ``−v_f``,
and then lowers z by ``Δt v_f`` between its first sample and the next stance's. Per stance, momentum
balance gives one linear condition on (A, B), the height another:

    Δt Σ_j (F_z,j / m − g) = v_out − v_in,    Δt n v_in + Δt² Σ_j (n − j)(F_z,j / m − g) = z_out − z_in

with ``v_in = 0`` (first) or ``−v_f``, ``v_out = v_f`` or 0 (last), every stance starting at the
standing height ``z_c`` and rising ``Δt v_f`` (the last: ending at ``z_c``) — so B = 0 in the steady
stances (symmetric), the first one crouches and pushes off, the last one catches the landing.
z follows by the same recursion, hence flights are ballistic to rounding. What rounding leaves of the
height is taken up by a smooth step over the final double support, where ``F_z = m (z̈ + g)``.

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
from gaitfix.generate.walk import (
    REACH_LIMIT,
    body_to_com_at_rest,
    check_generator_numbers,
    check_sample_count,
    leg_extension,
)
from gaitfix.kinematics.standard_posture import standard_posture
from gaitfix.pattern.columns import FOOT_PREFIX, POSE_SUFFIXES
from gaitfix.pattern.gait_pattern import GaitPattern

STAND_BEFORE = 1.6  # [s] standing before the ZMP moves to the first stance foot
STAND_AFTER = 1.5  # [s] standing after the ZMP is back at the feet's midpoint
SHIFT_TIME = 0.5  # [s] ZMP transfer in the first and last double supports (and the height correction)
STANCE_SWEEP = 0.43  # the stance sweeps the body over this times the standard body height
FLIGHT_COEFFICIENT = 0.32  # flight time over √(body height / g)
PHASE_TIME_PER_SECOND = 100  # stance and flight times from the rule are whole 10 ms
SWING_HEIGHT = 0.02  # [m] peak sole height of a swing
BUMP_EDGE = 0.2  # share of the stance over which the force rises from 0 (and falls back to 0)
RAMP_UP = (0.5, 0.75)  # advances [L] of the first landings
RAMP_DOWN = (0.75, 0.5, 0.25)  # advances [L] of the last landings
OTHER = {"left": "right", "right": "left"}


def run_timing(speed: float, height: float, g: float = GRAVITY) -> tuple[float, float]:
    """Stance and flight times [s] of the timing rule for speed [m/s] and standard body height [m]."""
    def rounded(value: float) -> float:
        return max(round(value * PHASE_TIME_PER_SECOND), 1) / PHASE_TIME_PER_SECOND

    return rounded(STANCE_SWEEP * height / speed), rounded(FLIGHT_COEFFICIENT * math.sqrt(height / g))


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
    stances = [Stance(side, n_stand + n_shift, n_stand + n_shift + n_stance, foot)]
    for i in range(1, steps + 1):
        side, start = OTHER[side], stances[-1].end + n_flight
        foot = np.array([foot[0] + landing_advance(i, steps) * length, feet[side][1], 0.0, 0.0])
        stances.append(Stance(side, start, start + n_stance, foot))
    return stances


def stance_bump(s: np.ndarray) -> np.ndarray:
    """φ(s) = μ(min(s, 1 − s) / r), r = ``BUMP_EDGE``: a plateau rising from touchdown (s = 0) and
    falling to take-off (s = 1) with zero slope, curvature and jerk at both (μ = smooth_step)."""
    return smooth_step(np.clip(np.minimum(s, 1.0 - s) / BUMP_EDGE, 0.0, 1.0))


def flights(stances: list[Stance], n: int, n_flight: int) -> np.ndarray:
    """True at the flight samples (after each stance but the last), shape (N,)."""
    flight = np.zeros(n, dtype=bool)
    for st in stances[:-1]:
        flight[st.end:st.end + n_flight] = True
    return flight


def vertical(stances: list[Stance], flight: np.ndarray, n_flight: int, mass: float, z0: float, dt: float,
             n_shift: int, g: float = GRAVITY) -> tuple[np.ndarray, np.ndarray]:
    """CoM height z [m] and vertical force F_z [N] (N,) from standing at ``z0`` [m] (module docstring, "Vertical")."""
    n = len(flight)
    force = np.where(flight, 0.0, mass * g)
    takeoff = 0.5 * g * n_flight * dt  # [m/s] vertical speed leaving a stance, minus that landing
    for i, st in enumerate(stances):
        first, final, n_s = i == 0, i == len(stances) - 1, st.end - st.start
        s = np.arange(1, n_s + 1) / (n_s + 1)
        mu, phi = smooth_step(s), stance_bump(s)
        shapes = np.stack([phi, phi * (1.0 - 2.0 * s)])
        base = mass * g * ((1.0 - mu) if first else mu if final else np.zeros(n_s))
        w0, v_out = (0.0 if first else -takeoff), (0.0 if final else takeoff)
        rise = 0.0 if final else dt * takeoff
        # velocity change and rise over the stance, linear in the accelerations F_z,j / m − g
        weights = np.stack([np.full(n_s, dt), dt**2 * (n_s - np.arange(n_s))])
        target = np.array([v_out - w0, rise - dt * n_s * w0]) - weights @ (base / mass - g)
        amplitudes = np.linalg.solve(weights @ shapes.T / mass, target)
        force[st.start:st.end] = base + amplitudes @ shapes
    velocity = dt * np.cumsum(force / mass - g)  # v_{k+½}, from rest
    z = z0 + np.concatenate([[0.0], dt * np.cumsum(velocity[:-1])])
    last = stances[-1].end  # z is constant from here on, at z0 to rounding: take up what is left
    z += (z0 - z[last]) * smooth_step(np.clip((np.arange(n) - (last - 1)) / n_shift, 0.0, 1.0))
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
                swing_height: float, first_swing: str) -> dict:
    """The pattern's columns for speed [m/s], stance and flight times [s] (module docstring)."""
    standard, mass = standard_posture(robot), robot.mass
    offset = body_to_com_at_rest(robot)
    z0 = float(standard.body_position[2] - offset[2])
    feet = {side: np.asarray(standard.feet[side], dtype=np.float64) for side in FOOT_PREFIX}
    n_stand, n_shift, n_after = (int(round(d / dt)) for d in (STAND_BEFORE, SHIFT_TIME, STAND_AFTER))
    n_stance, n_flight = int(round(stance_time / dt)), int(round(flight_time / dt))
    length = speed * (n_stance + n_flight) * dt
    stances = schedule(feet, length, steps, first_swing, n_stand, n_shift, n_stance, n_flight)
    last = stances[-1]
    n = last.end + n_shift + n_after
    t = np.arange(n) * dt
    flight = flights(stances, n, n_flight)
    z, fz = vertical(stances, flight, n_flight, mass, z0, dt, n_shift)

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
        before = stances[i - 2] if i >= 2 else None
        start, liftoff = (standing[side], stances[0].start - 1) if before is None else (before.foot, before.end - 1)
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
        robot: The :class:`~gaitfix.model.robot.Robot`.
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
    check_generator_numbers("generate run", speed_kmh=speed_kmh, dt=dt, stance_time=stance_time,
                            flight_time=flight_time, swing_height=swing_height)
    if not (speed_kmh > 0 and steps >= 2 and dt > 0 and swing_height >= 0):
        raise InputError("generate run needs speed > 0, steps ≥ 2, dt > 0, swing_height ≥ 0")
    if first_swing not in FOOT_PREFIX:
        raise InputError(f"first_swing must be 'left' or 'right', not {first_swing!r}")
    speed = speed_kmh / 3.6
    rule = run_timing(speed, float(standard_posture(robot).body_position[2]))
    stance_time = rule[0] if stance_time is None else stance_time
    flight_time = rule[1] if flight_time is None else flight_time
    if not (stance_time >= 3 * dt and flight_time >= dt):
        raise InputError(f"stance_time ({stance_time!r} s) must be at least 3 samples, flight_time "
                         f"({flight_time!r} s) at least 1 (dt = {dt!r} s)")
    check_sample_count("generate run", steps * (stance_time + flight_time), dt)
    columns = run_columns(robot, speed, steps, dt, stance_time, flight_time, swing_height, first_swing)
    extension = leg_extension(robot, columns)
    if extension > REACH_LIMIT:
        raise InputError(
            f"{speed_kmh:g} km/h with {stance_time:.3g} s stance and {flight_time:.3g} s flight stretches "
            f"{robot.name}'s legs to {extension:.3f} of their length (at most {REACH_LIMIT}); run slower"
        )
    return GaitPattern.from_columns(columns, f"generate run {float(speed_kmh)!r} km/h")
