"""Offline refinement: a non-causal pendulum pass that removes the residual and gives back ZMP shift.

Beyond the paper, because offline the whole pattern is known. A causal FF
turns part of the error into a ZMP shift (its ``M_mdfd`` is a low-pass of
``M_full``). Here the pendulum motion ``Δx`` is solved over the whole pattern
at once, per plane, from the same central-difference pendulum as the loop
(Takenaka 2009, Eq. 1):

    m_p h (Δx_{k+1} − 2Δx_k + Δx_{k−1}) / Δt² − m_p g_k Δx_k = ΔM_k,
    ΔM = −(M_full − M_mdfd) − λ M_mdfd,

with the ends padded at rest (``Δx_{−1} = Δx_0``, ``Δx_N = Δx_{N−1}``), a
tridiagonal system. It cancels the residual and, where ``λ_k = 1``, also the
declared moment, which moves the desired ZMP back to the input's. ``λ_k = 1``
where the input's desired ZMP lies inside the shrunk support polygon, else 0.
The solution is bounded in both time directions (it anticipates, like preview
control), so it needs no stabiliser. Where the predicted horizontal force
would leave the friction cone, ``λ`` is set to 0 around those samples and the
system solved again; if friction still cannot be kept, the pass reports
failure and the pipeline falls back to a causal FB pass.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gaitfix.compensation.planes import PLANES
from gaitfix.geometry.polygons import chord

FRICTION_WINDOW = 0.3
"""[s] Around a friction violation, λ is set to 0 over ± this."""
MAX_TRIES = 6


@dataclass(frozen=True)
class RefineStep:
    """A refinement pass's result; plane arrays (N, 2).

    Attributes:
        pendulum: Added pendulum displacement Δx [m].
        moment: New declared moment M_mdfd' [N·m].
        force: Predicted declared horizontal force [N].
    """

    pendulum: np.ndarray
    moment: np.ndarray
    force: np.ndarray


def solve_pendulum(target: np.ndarray, g: np.ndarray, m_p: float, h: float, dt: float) -> np.ndarray:
    """Δx (N,) [m] with ``m_p (h D²Δx − g Δx) = target`` (N,) [N·m], ends at rest (module docstring)."""
    n = len(target)
    a = m_p * h / dt**2
    bands = np.zeros((3, n))
    bands[0, 1:] = a
    bands[2, :-1] = a
    bands[1] = -2.0 * a - m_p * g
    bands[1, 0] += a  # Δx_{−1} = Δx_0
    bands[1, -1] += a  # Δx_N = Δx_{N−1}
    from scipy.linalg import solve_banded  # here: importing SciPy's linalg takes 0.3 s

    return solve_banded((1, 1), bands, target)


def second_difference(x: np.ndarray, dt: float) -> np.ndarray:
    """``D²x`` along axis 0 with the ends padded at rest, same shape as ``x``."""
    padded = np.concatenate([x[:1], x, x[-1:]])
    return (padded[2:] - 2.0 * x + padded[:-2]) / dt**2


def _inside(point: np.ndarray, polygon) -> bool:
    if polygon is None:
        return False
    span = chord(polygon, 0, float(point[1]))
    return span is not None and span[0] - 1e-12 <= point[0] <= span[1] + 1e-12


def refine_step(inputs, models, declared_force: np.ndarray) -> RefineStep | None:
    """One non-causal pass (module docstring), or None when friction cannot be kept.

    Args:
        inputs: :class:`~gaitfix.compensation.loop.feedforward.LoopInputs` of the current pattern
            (``moment_error`` its residual, ``moment_base`` its declared moment).
        models: The compensation models.
        declared_force: The current declared horizontal force (N, 2) [N].
    """
    t, fz = inputs.t, inputs.fz
    dt = float((t[-1] - t[0]) / (len(t) - 1))
    g = np.maximum(fz / inputs.mass, 0.0)
    give_back = np.array([_inside(p, poly) for p, poly in zip(inputs.zmp, inputs.polygons)], dtype=float)
    planes = [models.plane(name) for name in PLANES]
    for _ in range(MAX_TRIES):
        target = -inputs.moment_error - give_back[:, None] * inputs.moment_base
        dx = np.stack([solve_pendulum(target[:, j], g, p.m_p, p.h, dt) for j, p in enumerate(planes)], axis=1)
        force = declared_force + second_difference(dx, dt) * np.array([p.m_p for p in planes])
        over = np.hypot(force[:, 0], force[:, 1]) > inputs.friction * np.maximum(fz, 0.0) + 1e-9
        over &= np.array([poly is not None for poly in inputs.polygons])
        if not over.any():
            moment = (1.0 - give_back)[:, None] * inputs.moment_base
            return RefineStep(dx, moment, force)
        window = int(round(FRICTION_WINDOW / dt))
        for k in np.flatnonzero(over):
            give_back[max(k - window, 0) : k + window + 1] = 0.0
    return None
