"""Newton's method for many small independent systems at once (one per sample), in numpy.

Each of ``n`` systems ``r_i(u_i) = 0`` (``u_i``, ``r_i`` of size m) is solved on its own, but the
residuals of all systems still iterating are evaluated together, so that one evaluation costs
numpy operations over ``n`` rows instead of ``n`` Python calls. Per system, with the Jacobian
``J = ∂r/∂u`` the caller evaluates along with the residual:

- ``u ← u − J(u)⁻¹ r(u)`` while ``max |r| > tolerance``;
- then one more step (the residual then becomes about its square, far below the tolerance, and
  the result hardly depends on the path), whose residual is the one returned. Where the residual
  is already below ``FRESH · tolerance`` that step reuses the previous iterate's Jacobian (the
  caller need not evaluate one there): it shrinks the residual by about the last step's size,
  which brings it to rounding as well.

The systems are independent: splitting them into groups gives the same results.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

FRESH = 1e-3
"""Below ``FRESH · tolerance`` the final step reuses the previous iterate's Jacobian."""


@dataclass(frozen=True)
class NewtonSettings:
    """Iteration settings: ``tolerance`` on ``max |r|`` and ``max_iterations`` per system."""

    tolerance: float
    max_iterations: int


def solve_all(evaluate: Callable, u: np.ndarray, settings: NewtonSettings,
              on_stuck: Callable[[int, np.ndarray, int], None]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Solve the ``n`` systems from ``u`` (n, m).

    Args:
        evaluate: ``evaluate(rows, at, threshold)`` → ``(r, J)``: residuals (k, m) of the systems ``rows``
            (k,) at ``at`` (k, m), and unless ``threshold`` is None their Jacobians ``∂r/∂u`` (k, m, m),
            needed only for the systems whose ``max |r|`` exceeds ``threshold`` (the others' rows are
            not used; ``threshold`` is ``FRESH · tolerance``). The systems ``rows`` are evaluated at
            ``at`` in the order of the steps, so a caller may warm-start an evaluation from the system's
            previous one.
        u: Starting points (n, m), not changed.
        settings: :class:`NewtonSettings`.
        on_stuck: Called as ``on_stuck(row, r_row, steps)`` for the first system still above the
            tolerance after ``max_iterations`` steps; it must raise.

    Returns:
        ``(u (n, m), r (n, m), steps (n,))``: solutions, their residuals, Newton steps taken (the
        final extra step not counted).
    """
    u = np.array(u, dtype=float)
    n = len(u)
    everything = np.arange(n)
    fresh = FRESH * settings.tolerance
    r, jacobian = evaluate(everything, u, fresh)
    steps = np.zeros(n, dtype=int)
    active = everything[np.abs(r).max(axis=1) > settings.tolerance]
    while len(active):
        late = active[steps[active] >= settings.max_iterations]
        if len(late):
            on_stuck(int(late[0]), r[late[0]], int(steps[late[0]]))
        u[active] -= np.linalg.solve(jacobian[active], r[active][:, :, None])[:, :, 0]
        r_active, j_active = evaluate(active, u[active], fresh)
        largest = np.abs(r_active).max(axis=1)
        renewed, going = largest > fresh, largest > settings.tolerance
        r[active], jacobian[active[renewed]] = r_active, j_active[renewed]
        steps[active] += 1
        active = active[going]
    moved = everything[steps > 0]  # one more step, far below the tolerance
    if len(moved):
        u[moved] -= np.linalg.solve(jacobian[moved], r[moved][:, :, None])[:, :, 0]
        r[moved] = evaluate(moved, u[moved], None)[0]
    return u, r, steps
