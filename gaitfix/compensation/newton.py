"""Newton–Broyden for many small independent systems at once (one per sample), in numpy.

Each of ``n`` systems ``r_i(u_i) = 0`` (``u_i``, ``r_i`` of size m) is solved on its own, but the
residuals of all systems still iterating are evaluated together, so that one evaluation costs
numpy operations over ``n`` rows instead of ``n`` Python calls. Per system:

- the Jacobian by forward differences, ``J e_j = (r(u + δ e_j) − r(u)) / δ``, then updated by
  Broyden's rule ``J += (Δr − J Δu) Δuᵀ / |Δu|²`` (the secant condition ``J Δu = Δr``);
- it is recomputed when a step shrinks ``max |r|`` less than by ``contraction`` (unless it was
  just computed);
- once ``max |r| ≤ tolerance``, one more step (the residual is then far below the tolerance, and
  the result hardly depends on the path), whose residual is the one returned.

The systems are independent: splitting them into groups gives the same results.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class NewtonSettings:
    """Iteration settings: ``tolerance`` on ``max |r|``, difference step ``step`` (units of u),
    ``contraction`` (see the module docstring) and ``max_iterations`` per system."""

    tolerance: float
    step: float
    contraction: float
    max_iterations: int


def solve_all(residual: Callable, u: np.ndarray, settings: NewtonSettings,
              on_stuck: Callable[[int, np.ndarray, int], None]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Solve the ``n`` systems from ``u`` (n, m).

    Args:
        residual: ``residual(rows, at, trial)`` → residuals (k, m) of the systems ``rows`` (k,) at ``at``
            (k, m); ``trial`` is True for the difference evaluations (whose state the caller need not keep).
        u: Starting points (n, m), not changed.
        settings: :class:`NewtonSettings`.
        on_stuck: Called as ``on_stuck(row, r_row, steps)`` for the first system still above the
            tolerance after ``max_iterations`` steps; it must raise.

    Returns:
        ``(u (n, m), r (n, m), steps (n,))``: solutions, their residuals, Newton steps taken (the
        final extra step not counted).
    """
    u = np.array(u, dtype=float)
    n, m = u.shape
    everything = np.arange(n)
    r = residual(everything, u, False)
    steps, jacobian, fresh = np.zeros(n, dtype=int), np.zeros((n, m, m)), np.zeros(n, dtype=bool)
    active = everything[np.abs(r).max(axis=1) > settings.tolerance]
    stale = active
    while len(active):
        late = active[steps[active] >= settings.max_iterations]
        if len(late):
            on_stuck(int(late[0]), r[late[0]], int(steps[late[0]]))
        if len(stale):
            columns = [(residual(stale, u[stale] + settings.step * e, True) - r[stale]) / settings.step
                       for e in np.eye(m)]
            jacobian[stale], fresh[stale] = np.stack(columns, axis=2), True
        step = -np.linalg.solve(jacobian[active], r[active][:, :, None])[:, :, 0]
        u[active] += step
        r_new, r_old = residual(active, u[active], False), r[active]
        shrunk = np.abs(r_new).max(axis=1) <= settings.contraction * np.abs(r_old).max(axis=1)
        secant = r_new - r_old - np.einsum("nij,nj->ni", jacobian[active], step)
        jacobian[active] += secant[:, :, None] * step[:, None, :] / np.einsum("ni,ni->n", step, step)[:, None, None]
        r[active], steps[active] = r_new, steps[active] + 1
        going = np.abs(r_new).max(axis=1) > settings.tolerance
        stale = active[going & ~shrunk & ~fresh[active]]
        fresh[active] = False
        active = active[going]
    moved = everything[steps > 0]  # one more step, far below the tolerance
    if len(moved):
        u[moved] -= np.linalg.solve(jacobian[moved], r[moved][:, :, None])[:, :, 0]
        r[moved] = residual(moved, u[moved], False)
    return u, r, steps
