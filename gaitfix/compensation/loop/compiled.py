"""The compensation loop compiled (``_loop.c``), where the extension was built at install: the fast path.

The loop is sequential — sample k's moments set the models' state at k + 1 — so it cannot be batched
in numpy. ``_loop.c`` computes what :mod:`~gaitfix.compensation.loop.reference` computes (tested
against it to 1e-12 relative), the polygons read from the run's
:class:`~gaitfix.compensation.loop.limits.PolygonTable`, one branch per variant
(:data:`VARIANT_CODES`). Where it stops before the last sample it says where and why
(:class:`Stop`), and the caller raises. Without the extension, or with ``GAITFIX_PURE_PYTHON=1`` in
the environment, the reference runs.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from gaitfix.compensation.loop.limits import PolygonTable
from gaitfix.compensation.loop.variants import VARIANTS

try:
    from gaitfix.compensation.loop import _loop
except ImportError:  # not built: the Python reference runs
    _loop = None

ENABLED = _loop is not None and not os.environ.get("GAITFIX_PURE_PYTHON")
"""Whether :func:`~gaitfix.compensation.loop.feedforward.run_loop` runs the compiled loop (tests switch it)."""
VARIANT_CODES = {name: variant.code for name, variant in VARIANTS.items()}
"""Per variant its branch in ``_loop.c``."""
DONE, DIVERGED, REJECTED = 0, 1, 2
"""``_loop.run``'s status: every sample ran; a model went beyond its bound; a limiter rejected its inputs."""
MODELS = ("pendulum", "flywheel")


@dataclass(frozen=True)
class Stop:
    """Where and why the compiled loop stopped.

    Attributes:
        diverged: True: a model went beyond its bound after ``sample``; False: the limiter rejected
            ``sample``'s force and moment.
        sample: The sample (its outputs are written where it diverged, not where it was rejected).
        plane: The plane that diverged, 0 sagittal, 1 lateral.
        model: ``"pendulum"`` or ``"flywheel"``, the model that diverged.
        value: Its displacement [m] or inclination [rad] after the sample.
        force: The rejected sample's asked ``(F_s, F_l)`` [N].
        moment: The rejected sample's asked ``(M_s, M_l)`` [N·m].
    """

    diverged: bool
    sample: int
    plane: int
    model: str
    value: float
    force: tuple[float, float]
    moment: tuple[float, float]


def run(params: tuple, inputs: np.ndarray, table: PolygonTable, supported: np.ndarray, start: list,
        variant: str, snapshot: int | None) -> tuple[np.ndarray, list | None, Stop | None]:
    """The loop over N samples in C.

    Args:
        params: ``(Δt, Δt², m_p, h, I (sagittal), m_p, h, I (lateral), k_p, k_d, k_i, k_θ, k_θ̇,
            max_pendulum, max_flywheel)``.
        inputs: Rows ``F_z, g, m_p g (s, l), μ F_z, M_err (s, l), M_base (s, l), F (s, l), p (s, l)``,
            shape (13, N).
        table: The samples' polygons; ``supported`` (N,) masks the samples that have limits.
        start: The models' 12 state floats (:meth:`~gaitfix.compensation.loop.values.LoopState.floats`).
        variant: A name of :data:`VARIANT_CODES`.
        snapshot: The sample before which the state is returned (N: after the last), or None.

    Returns:
        ``(out, taken, stop)``: ``out`` (8, N) rows x_s, x_l, θ_s, θ_l, M_s, M_l, F_s, F_l (those
        before ``stop.sample`` written, and its own where it diverged); the snapshot's 12 state floats
        or None; None where every sample ran, else the :class:`Stop`.
    """
    n = inputs.shape[1]
    out = np.empty((8, n))
    taken = np.zeros(12)
    stopped = np.zeros(8)
    status = _loop.run(np.asarray(params, dtype=float), np.ascontiguousarray(inputs, dtype=float),
                       np.where(supported, table.index, -1), table.vertices, table.offsets, table.areas,
                       np.array(start, dtype=float), out, VARIANT_CODES[variant],
                       -1 if snapshot is None else snapshot, taken, stopped)
    if status == DONE:
        return out, None if snapshot is None else taken.tolist(), None
    sample, plane, model, value, f_s, m_s, f_l, m_l = stopped.tolist()
    return out, None, Stop(status == DIVERGED, int(sample), int(plane), MODELS[int(model)], value, (f_s, f_l),
                           (m_s, m_l))
