"""The cart-table walk when the ground is not level (:mod:`gaitfix.generate.terrain`): the CoM height follows
the climb, and the preview control in the horizontal plane knows it.

CoM height (:func:`com_height_path`): ``z(t) = z_c + H(t)``, ``z_c`` the standard posture's CoM height
over its soles, ``H`` the mean height of the two footprints: over each step (from its double support's
start to its touchdown) a smooth step (:func:`~gaitfix.generate.footsteps.smooth_step`) from the mean
before it to the mean after it; a step down lags :data:`DESCENT_LAG` of a step behind (the body lowers
as the front leg reaches down, and the rear leg, still on the higher tread, is not folded before it
lifts off). On stairs each step moves it by one rise, so at touchdown both legs reach about half a rise
up and down; on a slope by ``L tan θ``.

The point mass at ``(x, y, z)`` has its ZMP on the horizontal plane through the reference ZMP's height
``z_p`` [m] (:func:`~gaitfix.generate.footsteps.zmp_reference`, third column) at

    p_x = x − ζ ẍ,   p_y = y − ζ ÿ,     ζ = (z − z_p) / (g + z̈)      (:func:`point_mass_zmp`),

the accelerations by central differences, the ends at rest (as
:func:`~gaitfix.generate.walk.sampled_cart_zmp` on level ground, where ``ζ = z_c / g``).
Preview control (:func:`~gaitfix.generate.preview.preview_control`) keeps ``z_c`` constant; the climb's
``ζ(t)``, known in advance, enters its reference (:func:`climb_preview`): with the cart's ẍ of the run
before,

    p_ref' = p_ref + (ζ − z_c / g) ẍ,

so that ``x − (z_c/g) ẍ = p_ref'`` gives ``x − ζ ẍ = p_ref``; repeated until the cart moves by at most
:data:`CONVERGED` (:data:`MAX_ROUNDS` at most).
"""

from __future__ import annotations

import numpy as np

from gaitfix.errors import InputError
from gaitfix.generate.footsteps import Step, move
from gaitfix.generate.preview import GRAVITY, preview_control

DESCENT_LAG = 0.2
"""Share of the step time by which the CoM height's smooth step of a step down comes after the step's."""
CONVERGED = 1e-9
"""[m] Largest change of the cart's path between two preview rounds at which :func:`climb_preview` stops."""
MAX_ROUNDS = 100
"""Preview rounds :func:`climb_preview` takes at most."""


def com_height_path(t: np.ndarray, feet: dict, plan: list[Step], step_time: float, com_height: float) -> np.ndarray:
    """CoM height ``z_c + H(t)`` [m] (N,) at times ``t`` [s] (module docstring); ``feet`` the start soles (3,)."""
    heights = {side: float(p[2]) for side, p in feet.items()}
    path = np.full((len(t), 1), com_height + 0.5 * (heights["left"] + heights["right"]))
    for step in plan:
        before = com_height + 0.5 * (heights["left"] + heights["right"])
        heights[step.side] = float(step.end[2])
        lag = DESCENT_LAG * step_time if step.end[2] < step.start[2] else 0.0
        move(t, path, step.touchdown - step_time + lag, step.touchdown + lag, before,
             com_height + 0.5 * (heights["left"] + heights["right"]))
    return path[:, 0]


def second_difference(values: np.ndarray, dt: float) -> np.ndarray:
    """Acceleration [unit/s²] of samples ``values`` (N,) by central differences, the ends padded at rest."""
    padded = np.concatenate([values[:1], values, values[-1:]])
    return (padded[2:] - 2.0 * values + padded[:-2]) / dt**2


def zmp_lever(com_z: np.ndarray, zmp_z: np.ndarray, dt: float, g: float = GRAVITY) -> np.ndarray:
    """``ζ = (z − z_p) / (g + z̈)`` [s²] (N,) of CoM heights ``com_z`` and ZMP heights ``zmp_z`` [m]."""
    return (com_z - zmp_z) / (g + second_difference(com_z, dt))


def point_mass_zmp(x: np.ndarray, lever: np.ndarray, dt: float) -> np.ndarray:
    """ZMP ``x − ζ ẍ`` [m] (N,) of the point mass's samples ``x`` [m] along one axis, ``lever`` = ζ [s²]."""
    return x - lever * second_difference(x, dt)


def climb_preview(ref: np.ndarray, lever: np.ndarray, dt: float, com_height: float, horizon: float,
                  g: float = GRAVITY) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The cart's path along one axis whose point-mass ZMP with lever ``ζ`` (N,) [s²] follows ``ref`` (N,) [m].

    Returns ``(x, ẋ, ẍ)`` [m, m/s, m/s²] of the last preview round (module docstring).

    Raises:
        InputError: the rounds do not converge (a climb too steep for the cart-table at this pace).
    """
    target, x, change = ref, None, np.inf
    for _ in range(MAX_ROUNDS):
        new_x, xd, xdd, _ = preview_control(target, dt, com_height, g, horizon)
        change = np.inf if x is None else float(np.max(np.abs(new_x - x)))
        x = new_x
        if change <= CONVERGED:
            return x, xd, xdd
        target = ref + (lever - com_height / g) * second_difference(x, dt)
    raise InputError(f"generate walk: the CoM path on this climb did not settle in {MAX_ROUNDS} preview rounds "
                     f"(it still moved {change:.3g} m); climb less per step")
