"""The compensation models' parameters, identified from the URDF (Takenaka 2009, Sec. III).

Per plane (docs/method.md, "Planes and signs") the dynamics error is compensated by

    inverted pendulum   m_p h ẍ_p = m_p g x_p + M_pend,   F_pend = m_p ẍ_p     (Eq. 1–3)
    flywheel            I θ̈_w = M_wheel,                  x_w = C θ_w          (Eq. 4–5)

with the sagittal plane in ``(x, M = M_y, θ = pitch)`` and the lateral plane in
``(y, M = −M_x, θ = −roll)``. The paper identifies ``m_p, h, I, C`` on the real
robot; here they come from the detailed model at the standard posture, with
the soles fixed where the standard posture puts them and both legs re-solved
by IK for every perturbed body pose. Derivatives are central differences with
a step ``ε = STEP`` (1e-4 m for shifts, 1e-4 rad for inclinations):

    m_p = m ∂c_x/∂x_body                        mass moved by a body shift [kg]
    h   = c_z + (L_y per unit ẋ_body) / m_p     moment per force of a body shift [m]
    C   = −(∂c_x/∂θ) / (∂c_x/∂x_body)           shift that keeps the CoM still [m/rad]
    I   = L_y / θ̇  of the motion (θ, x_body = C θ), L about the CoM [kg·m²]

(lateral: ``y`` for ``x`` and ``−L_x`` for ``L_y``). For ``I`` the joint rates of
that combined motion at unit rate are ``v = difference(q(−ε), q(+ε)) / 2ε``
and ``L = computeCentroidalMomentum(q_0, v).angular``. Any value the robot
config sets in ``[compensation.sagittal]`` / ``[compensation.lateral]``
replaces the identified one; :attr:`CompensationModels.provenance` says where
each number came from.

``h`` is the CoM height ``c_z`` plus the lever of the legs' angular momentum when the
body shifts with the feet fixed (``ΔM = m_p (c_z ẍ − g x) + J ẍ``, lever ``J / m_p``),
which a point mass at the CoM leaves out; the ``h`` provenance quotes both terms.
Accuracy against :func:`gaitfix.dynamics.centroidal.evaluate`: ``tests/compensation/test_identify.py``
(numbers: docs/performance.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from gaitfix.errors import ConfigError
from gaitfix.kinematics.ik import LegIK
from gaitfix.kinematics.standard_posture import standard_posture

STEP = 1e-4
"""[m, rad] Central-difference step for body shifts and inclinations."""
PARAMETERS = ("m_p", "h", "I", "C")
UNITS = {"m_p": "kg", "h": "m", "I": "kg m²", "C": "m/rad"}

# plane: (horizontal axis index, inclination axis w: the body turns by exp(θ w), L projected on w)
_PLANES = {"sagittal": (0, np.array([0.0, 1.0, 0.0])), "lateral": (1, np.array([-1.0, 0.0, 0.0]))}


@dataclass(frozen=True)
class PlaneModel:
    """Inverted pendulum + flywheel of one plane (Takenaka 2009, Eq. 1–5)."""

    m_p: float  # pendulum mass [kg]
    h: float  # pendulum height [m]
    I: float  # flywheel inertia [kg m²]  # noqa: E741 (the paper's name)
    C: float  # body shift per unit flywheel inclination [m/rad]


@dataclass(frozen=True)
class CompensationModels:
    """Both planes' models and, per ``"<plane>.<parameter>"``, how the value was obtained."""

    sagittal: PlaneModel
    lateral: PlaneModel
    provenance: dict[str, str]

    def plane(self, name: str) -> PlaneModel:
        """The ``"sagittal"`` or ``"lateral"`` model."""
        if name not in _PLANES:
            raise ValueError(f"unknown plane {name!r}; valid planes: sagittal, lateral")
        return getattr(self, name)


class _Perturbation:
    """Configurations of the robot with the soles fixed at the standard posture and the body moved."""

    def __init__(self, robot):
        self.robot, self.standard = robot, standard_posture(robot)
        self.iks = {side: LegIK(robot, side) for side in robot.legs}
        self.data = robot.model.createData()

    def q(self, shift: np.ndarray, rotation: np.ndarray) -> np.ndarray:
        """Configuration with the body at ``standard + shift`` [m], turned by ``rotation`` (3×3)."""
        robot, standard = self.robot, self.standard
        body = pin.SE3(rotation, standard.body_position + shift)
        q = standard.q.copy()
        q[:7] = pin.SE3ToXYZQUAT(body)
        for side, ik in self.iks.items():
            leg = robot.legs[side]
            sole = body.actInv(pin.SE3(np.eye(3), standard.feet[side]))
            solution = ik.solve(sole, standard.q[leg.idx_q])
            if not solution.converged:
                raise ConfigError(
                    f"cannot identify the compensation models: the {side} leg does not reach its sole when the "
                    f"body moves by {STEP:g} m / rad from the standard posture (IK residual {solution.residual:.2e})",
                    str(robot.config.source),
                    "standard.body_height",
                )
            q[leg.idx_q] = solution.angles
        return q

    def rates(self, shift: np.ndarray, tilt: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """CoM [m] and angular momentum about it [kg·m²/s] per unit ``s`` / ``ṡ`` of one body motion.

        The motion is ``body = standard + s·shift`` turned by ``exp(s·tilt)``;
        central differences over ``s = ±STEP``. Returns ``(∂c/∂s, ∂L_c/∂ṡ)``, each shape (3,).
        """
        model, data = self.robot.model, self.data
        plus = self.q(STEP * shift, pin.exp3(STEP * tilt))
        minus = self.q(-STEP * shift, pin.exp3(-STEP * tilt))
        dc = (pin.centerOfMass(model, data, plus) - pin.centerOfMass(model, data, minus)) / (2 * STEP)
        v = pin.difference(model, minus, plus) / (2 * STEP)
        return dc, pin.computeCentroidalMomentum(model, data, self.standard.q, v).angular.copy()


def _identify_plane(robot, name: str, moves: _Perturbation) -> tuple[dict[str, float], dict[str, str]]:
    """Identified ``m_p, h, I, C`` of one plane and how each was obtained."""
    axis, w = _PLANES[name]
    e, m, none = np.eye(3)[axis], robot.mass, np.zeros(3)
    x, tilt = "xy"[axis], {"sagittal": "pitch", "lateral": "−roll"}[name]
    dc_shift, l_shift = moves.rates(e, none)
    dc_dx, dc_dtheta = dc_shift[axis], moves.rates(none, w)[0][axis]
    if not dc_dx > 0:
        raise ConfigError(f"cannot identify the {name} pendulum: a body shift moves the CoM by {dc_dx:.3g}× the "
                          f"shift; set [compensation.{name}] m_p and C", str(robot.config.source), f"compensation.{name}")
    m_p, C = m * dc_dx, -dc_dtheta / dc_dx
    I = float(moves.rates(C * e, w)[1] @ w)  # noqa: E741
    legs = f"feet fixed, legs by IK, central difference ±{STEP:g}"
    lever = float(l_shift @ w) / m_p
    values = {"m_p": float(m_p), "h": float(standard_posture(robot).com[2]) + lever, "I": I, "C": float(C)}
    how = {
        "m_p": f"identified: total mass × ∂c_{x}/∂{x}_body = {m:.3f} kg × {dc_dx:.4f} ({legs} m)",
        # A body shift also turns the legs: their angular momentum adds L/(m_p ẋ) to the
        # detailed model's moment-per-force ratio, which a point mass at the CoM leaves out.
        "h": f"identified: moment per force of a body shift = CoM height {standard_posture(robot).com[2]:.4f} m + leg "
             f"angular momentum per unit shift rate / m_p {lever:.4f} m ({legs} m)",
        "I": f"identified: L about the CoM per unit rate of inclining ({tilt}) by θ and shifting by C θ ({legs} rad)",
        "C": f"identified: −(∂c_{x}/∂θ) / (∂c_{x}/∂{x}_body) = −{dc_dtheta:.4f} m/rad / {dc_dx:.4f} ({legs} rad)",
    }
    return values, how


def identify(robot) -> CompensationModels:
    """Compensation models of ``robot`` (a :class:`~gaitfix.model.robot.Robot`), config overrides applied.

    Raises:
        ConfigError: the standard posture cannot be perturbed, or a final ``m_p``, ``h`` or ``I`` is not positive.
    """
    moves = _Perturbation(robot)
    models, provenance = {}, {}
    for name in _PLANES:
        values, how = _identify_plane(robot, name, moves)
        overrides = getattr(robot.config.compensation, name)
        for key in PARAMETERS:
            value = getattr(overrides, key)
            if value is not None:
                values[key] = float(value)
                how[key] = f"robot config [compensation.{name}] {key}"
            if key != "C" and not values[key] > 0:
                raise ConfigError(f"{name} {key} = {values[key]:.4g} {UNITS[key]} ({how[key]}) must be positive; "
                                  f"set [compensation.{name}] {key}", str(robot.config.source), f"compensation.{name}.{key}")
            provenance[f"{name}.{key}"] = how[key]
        models[name] = PlaneModel(**values)
    return CompensationModels(**models, provenance=provenance)


def format_models(models: CompensationModels) -> str:
    """An aligned table: plane, parameter, value with unit, how it was obtained."""
    rows = [("plane", "parameter", "value", "how obtained")]
    for name in _PLANES:
        plane = models.plane(name)
        for key in PARAMETERS:
            rows.append((name, key, f"{getattr(plane, key):10.4f} {UNITS[key]}", models.provenance[f"{name}.{key}"]))
    widths = [max(len(row[i]) for row in rows) for i in range(3)]
    return "\n".join(f"{a:<{widths[0]}}  {b:<{widths[1]}}  {c:<{widths[2]}}  {d}" for a, b, c, d in rows)
