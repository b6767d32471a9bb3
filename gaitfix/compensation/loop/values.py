"""The loop's values: its per-sample inputs, its result, the models' state, and the errors that stop it.

Plane arrays are (N, 2), columns sagittal and lateral (:mod:`gaitfix.compensation.planes`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from gaitfix.compensation.loop.limits import PolygonTable, polygon_table
from gaitfix.compensation.loop.models import PlaneState
from gaitfix.compensation.planes import PLANES
from gaitfix.errors import DivergenceError


class Plane(NamedTuple):
    """One plane's models as the loop takes them (floats).

    Attributes:
        m_p: Pendulum mass [kg].
        h: Pendulum height [m].
        I: Flywheel inertia [kg·m²].
    """

    m_p: float
    h: float
    I: float  # noqa: E741 (the paper's name)

    @classmethod
    def of(cls, model) -> "Plane":
        """The floats of a :class:`~gaitfix.compensation.identify.PlaneModel` (which may hold numpy scalars)."""
        return cls(float(model.m_p), float(model.h), float(model.I))


@dataclass(frozen=True)
class LoopInputs:
    """Per-sample inputs of the loop.

    Attributes:
        t: Time [s], shape (N,), uniform: the loop steps ``Δt = (t_last − t_0) / (N − 1)``.
        fz: Detailed-model vertical force [N], shape (N,).
        force: Detailed-model horizontal force, heading frame [N].
        moment_error: Moment the models must cancel [N·m].
        moment_base: Moment the pattern already declares [N·m].
        zmp: The desired ZMP the moments are about, heading frame [m].
        polygons: Per sample the shrunk support polygon in the heading frame, or None in flight: a
            :class:`~gaitfix.compensation.loop.limits.PolygonTable` (a list of arrays (M, 2) is made one).
        mass: Total mass [kg].
        friction: Friction coefficient used for the limits (margin applied).
        prepared: The run's table of the same polygons where the caller passes it apart: it becomes
            ``polygons`` (and this field None); None: ``polygons`` as given.
    """

    t: np.ndarray
    fz: np.ndarray
    force: np.ndarray
    moment_error: np.ndarray
    moment_base: np.ndarray
    zmp: np.ndarray
    polygons: PolygonTable | list
    mass: float
    friction: float
    prepared: PolygonTable | None = None

    def __post_init__(self):
        table = self.prepared if isinstance(self.prepared, PolygonTable) else polygon_table(self.polygons)
        object.__setattr__(self, "polygons", table)
        object.__setattr__(self, "prepared", None)

    def tail(self, start: int) -> "LoopInputs":
        """The inputs from sample ``start`` on."""
        return LoopInputs(self.t[start:], self.fz[start:], self.force[start:], self.moment_error[start:],
                          self.moment_base[start:], self.zmp[start:], self.polygons[start:], self.mass,
                          self.friction)


@dataclass(frozen=True)
class LoopState:
    """The models' state before a sample: enough to go on with the loop from there (a long pattern in windows).

    Attributes:
        pendulums: Sagittal and lateral pendulum :class:`PlaneState` (copies).
        flywheels: Sagittal and lateral flywheel :class:`PlaneState` (copies).
    """

    pendulums: tuple[PlaneState, PlaneState]
    flywheels: tuple[PlaneState, PlaneState]

    @classmethod
    def at_rest(cls) -> "LoopState":
        """All models at 0, at rest (the start of a pattern)."""
        return cls((PlaneState(), PlaneState()), (PlaneState(), PlaneState()))

    @classmethod
    def of(cls, pendulums, flywheels) -> "LoopState":
        """The state of the running models (copies: they go on)."""
        return cls(tuple(map(dataclasses.replace, pendulums)), tuple(map(dataclasses.replace, flywheels)))

    def floats(self) -> list[float]:
        """Its 12 floats: (previous, current, integral) of the sagittal and lateral pendulums, then flywheels."""
        return [float(getattr(model, name)) for model in (*self.pendulums, *self.flywheels)
                for name in ("previous", "current", "integral")]

    @classmethod
    def of_floats(cls, values) -> "LoopState":
        """The state of :meth:`floats`' 12 floats."""
        models = [PlaneState(*values[i:i + 3]) for i in range(0, 12, 3)]
        return cls((models[0], models[1]), (models[2], models[3]))


@dataclass(frozen=True)
class LoopResult:
    """What the loop produced, per sample.

    Attributes:
        pendulum: Pendulum displacement x_p [m].
        flywheel: Flywheel inclination θ_w [rad].
        moment: Declared moment M_mdfd about the desired ZMP [N·m].
        force: Declared horizontal force F_mdfd [N].
        state: The models' state before the sample ``run_loop`` was asked to snapshot, or None.
    """

    pendulum: np.ndarray
    flywheel: np.ndarray
    moment: np.ndarray
    force: np.ndarray
    state: LoopState | None = None

    def rows(self, count: int) -> "LoopResult":
        """The first ``count`` samples (no state)."""
        return LoopResult(self.pendulum[:count], self.flywheel[:count], self.moment[:count], self.force[:count])


def divergence(plane: int, model: str, value: float, config, t: float, stage: str,
               partial: LoopResult) -> DivergenceError:
    """The error of a model beyond its bound, ``partial`` the result up to the sample before.

    Args:
        plane: 0 sagittal, 1 lateral.
        model: ``"pendulum"`` (bound ``max_pendulum`` [m]) or ``"flywheel"`` (``max_flywheel`` [rad]).
        value: Its displacement [m] or inclination [rad].
        config: The :class:`~gaitfix.model.config.CompensationConfig` of the bounds.
        t: The time it is beyond [s].
        stage: The stage running the loop.
        partial: The loop's result of the samples before ``t``.
    """
    pendulum = model == "pendulum"
    bound = config.max_pendulum if pendulum else config.max_flywheel
    unit, key = ("m", "max_pendulum") if pendulum else ("rad", "max_flywheel")
    quantity = f"{PLANES[plane]} pendulum displacement" if pendulum else f"{PLANES[plane]} flywheel inclination"
    error = DivergenceError(
        f"{value:.4g} {unit} is beyond the bound {bound:g} {unit} ([compensation] {key}); the compensation "
        "models ran away (the limits may be impossible to keep: more friction or support needed)",
        t,
        stage,
        quantity,
    )
    error.partial = partial
    return error


def where_rejected(error: ValueError, stage: str, variant: str, sample: int, t: float) -> ValueError:
    """The limiter's ``error`` with a note of where the loop was: stage, variant, sample and time [s]."""
    error.add_note(f"stage {stage} ({variant}), sample {sample} (t = {t:.6g} s)")
    return error
