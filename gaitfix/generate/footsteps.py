"""Footsteps of the cart-table walk (:mod:`gaitfix.generate.walk`): where and when each swing lands,
and the ZMP reference, foot and body-heading trajectories they imply.

Footprints are sole poses ``(x, y, z, yaw)``. Step ``i`` of ``n`` (0-based) lands its swing
foot ``a_i L`` ahead of the stance foot (:func:`advance_fraction`) with the lateral spacing of
the standard feet beside it. Straight walk (``turn = 0``): along +x, each footprint keeping its y.
Turning walk: the footprint's yaw is the stance foot's plus ``δ_i`` (:func:`heading_change`:
``turn``, but 0 for the first and last steps), and the advance and spacing are measured along
and across the walk's heading as the foot lands, midway between the two yaws:

    end_xy = stance_xy + R(ψ_stance + δ_i / 2) (a_i L, y_swing − y_stance of the standard feet),

so successive footprints lie on two concentric arcs, feet tangent to them; the last step
(``a = δ = 0``) sets the feet side by side with equal yaw. The walk turns ``(n − 2) turn``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

RAMP_DOWN = (0.75, 0.5, 0.25)  # footprint advances [L] of the steps before the last one


@dataclass(frozen=True)
class Step:
    """One swing: ``side`` lifts off at ``liftoff`` [s] from pose ``start``, lands at ``touchdown`` [s] on ``end``.

    Poses are ``(x, y, z, yaw)`` [m, rad] of the sole frame.
    """

    side: str
    liftoff: float
    touchdown: float
    start: np.ndarray
    end: np.ndarray


def advance_fraction(i: int, steps: int) -> float:
    """Footprint advance of step ``i`` (0-based) of ``steps``, as a fraction of L."""
    if i == steps - 1:
        return 0.0
    from_end = steps - 1 - i
    ramp = RAMP_DOWN[-from_end] if from_end <= len(RAMP_DOWN) else 1.0
    return min(0.5, ramp) if i == 0 else ramp


def heading_change(i: int, steps: int, turn: float) -> float:
    """Yaw [rad] footprint ``i`` (0-based) of ``steps`` adds to the stance foot's: ``turn``, none first and last."""
    return 0.0 if i in (0, steps - 1) else turn


def plan_steps(feet: dict, length: float, step_time: float, steps: int, ratio: float, first_swing: str,
               t0: float, turn: float = 0.0, advances: list[float] | None = None, height=None) -> list[Step]:
    """The swings of the walk from sole positions ``feet`` [m] (3,) per side (yaw 0), first step at ``t0`` [s].

    ``advances``: the footprints' advances [L], one per step (default :func:`advance_fraction`'s);
    ``height``: the ground height [m] at a footprint's x [m] (default: the footprint keeps its z).
    """
    current = {side: np.append(np.asarray(p, dtype=np.float64), 0.0) for side, p in feet.items()}
    other = {"left": "right", "right": "left"}
    spacing = {side: float(feet[side][1] - feet[other[side]][1]) for side in feet}
    plan, swing = [], first_swing
    for i in range(steps):
        stance, end = current[other[swing]], current[swing].copy()
        forward = length * (advance_fraction(i, steps) if advances is None else advances[i])
        if turn == 0.0:
            end[0] = stance[0] + forward  # a straight walk's steps straight along x, without the heading's rounding
        else:
            end[3] = stance[3] + heading_change(i, steps, turn)
            heading = 0.5 * (stance[3] + end[3])
            cos, sin = np.cos(heading), np.sin(heading)
            end[0] = stance[0] + cos * forward - sin * spacing[swing]
            end[1] = stance[1] + sin * forward + cos * spacing[swing]
        if height is not None:
            end[2] = float(height(end[0]))
        begin = t0 + i * step_time
        plan.append(Step(swing, begin + ratio * step_time, begin + step_time, current[swing], end))
        current[swing], swing = end, other[swing]
    return plan


def smooth_step(s: np.ndarray) -> np.ndarray:
    """μ(s) = 35 s⁴ − 84 s⁵ + 70 s⁶ − 20 s⁷ for s ∈ [0, 1]: from 0 to 1 with zero velocity,
    acceleration and jerk at both ends, so the pattern has no jerk jump at lift-off or touchdown
    (where central differences of different widths would disagree)."""
    return s**4 * (35.0 + s * (-84.0 + s * (70.0 - 20.0 * s)))


def move(t: np.ndarray, values: np.ndarray, t0: float, t1: float, a, b) -> None:
    """Overwrite ``values`` (N, d) for t > t0 [s]: :func:`smooth_step` from ``a`` to ``b`` over [t0, t1], then ``b``."""
    s = np.clip((t - t0) / (t1 - t0), 0.0, 1.0)
    moving = (t > t0) & (s < 1.0)
    values[t > t0] = b
    values[moving] = a + (b - a) * smooth_step(s[moving])[:, None]


def zmp_reference(t: np.ndarray, feet: dict, plan: list[Step], step_time: float) -> np.ndarray:
    """Reference ZMP [m], shape (N, 3), at times ``t`` [s]: over each double support to the stance sole's origin
    (a straight line in space: its height goes from one sole's to the other's)."""
    soles = {side: np.asarray(p[:3], dtype=np.float64) for side, p in feet.items()}
    point = 0.5 * (soles["left"] + soles["right"])
    ref = np.tile(point, (len(t), 1))
    for step in plan:
        stance = soles["left" if step.side == "right" else "right"]
        move(t, ref, step.touchdown - step_time, step.liftoff, point, stance)
        point, soles[step.side] = stance, step.end[:3]
    end = plan[-1].touchdown
    move(t, ref, end, end + step_time, point, 0.5 * (soles["left"] + soles["right"]))
    return ref


def foot_trajectory(t: np.ndarray, start: np.ndarray, plan: list[Step], side: str, swing_height: float,
                    climb=None):
    """Sole pose ``(x, y, z, yaw)`` (N, 4) and contact flag (N,) of foot ``side`` at times ``t`` [s].

    ``start`` is its pose (4,) before the first step. In contact the pose holds with z = 0; with ``climb``
    (a walk on stairs or a slope) it holds its footprint's z, and a swing from ``z_0`` is

        z = z_0 + climb(step, s) + h_swing 256 s⁴ (1 − s)⁴,

    ``climb(step, s)`` [m] the height it has gained at ``s`` (0 at s = 0, ``z_1 − z_0`` at s = 1).
    """
    pose = np.tile(np.asarray(start, dtype=np.float64), (len(t), 1))
    contact = np.ones(len(t))
    for step in (s for s in plan if s.side == side):
        move(t, pose, step.liftoff, step.touchdown, step.start, step.end)
        airborne = (t > step.liftoff) & (t < step.touchdown)
        s = (t[airborne] - step.liftoff) / (step.touchdown - step.liftoff)
        bump = swing_height * 256.0 * (s * (1.0 - s)) ** 4
        pose[airborne, 2] = step.start[2] + bump if climb is None else step.start[2] + climb(step, s) + bump
        contact[airborne] = 0.0
    if climb is None:
        pose[contact == 1.0, 2] = 0.0
    return pose, contact


def body_heading(t: np.ndarray, plan: list[Step], step_time: float) -> np.ndarray:
    """Body yaw [rad] (N,): over each step, a smooth step from the feet's mean yaw before it to that after it."""
    yaws = {"left": 0.0, "right": 0.0}
    heading = np.zeros((len(t), 1))
    for step in plan:
        before = 0.5 * (yaws["left"] + yaws["right"])
        yaws[step.side] = float(step.end[3])
        move(t, heading, step.touchdown - step_time, step.touchdown, before, 0.5 * (yaws["left"] + yaws["right"]))
    return heading[:, 0]
