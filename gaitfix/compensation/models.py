"""The dynamics error compensation models: an inverted pendulum and a flywheel.

Takenaka 2009, Eq. 1–5, per plane (sagittal or lateral, see
:mod:`gaitfix.compensation.planes`):

    m_p h ẍ_p = m_p g x_p + M_pend        (Eq. 1)   F_pend = m_p ẍ_p   (Eq. 2)
    I θ̈_w     = M_wheel                    (Eq. 4)   x_wheel = C θ_w    (Eq. 5)

with ``g → g_eff = F_z / m`` (the detailed model's vertical force over the
mass), so that the pendulum follows the vertical motion and carries nothing in
flight.

Both are integrated on the pattern's own time grid with the central second
difference — the same difference gaitfix uses to measure the detailed model
(method.md, "Derivatives") — so the moment a model produces at sample k is
exactly what the measurement will see there:

    x_{k+1} = 2 x_k − x_{k−1} + Δt² (g_eff x_k + M_k / m_p) / h
    θ_{k+1} = 2 θ_k − θ_{k−1} + Δt² M_k / I

(Störmer–Verlet; second order, explicit). The moment chosen at k sets the
state at k+1: that is how the loop handles the need for the next sample's
acceleration.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class PlaneState:
    """Displacement of a model at the previous and the current sample.

    Attributes:
        previous: Value at k−1 [m or rad].
        current: Value at k [m or rad].
    """

    previous: float = 0.0
    current: float = 0.0

    def rate(self, dt: float) -> float:
        """Backward-difference rate at k [m/s or rad/s] (causal)."""
        return (self.current - self.previous) / dt

    def advance(self, acceleration: float, dt: float) -> None:
        """Step to k+1 with the central-difference acceleration at k [m/s² or rad/s²]."""
        following = 2.0 * self.current - self.previous + dt * dt * acceleration
        self.previous, self.current = self.current, following


def pendulum_acceleration(x: float, moment: float, m_p: float, h: float, g: float) -> float:
    """ẍ_p of Eq. 1 [m/s²]: ``(g x + M / m_p) / h`` for displacement x [m], moment M [N·m]."""
    return (g * x + moment / m_p) / h


@dataclass(frozen=True)
class Stabilizer:
    """PD stabiliser bringing a model back to 0 (Takenaka 2009, Sec. IV A: "a simple PD controller").

    For the pendulum, ``M_stab = −K_p x − K_d ẋ`` with
    ``K_p = m_p (g + h ω²)`` and ``K_d = 2 ζ ω m_p h``, so that the closed
    loop ``m_p h ẍ = m_p g x + M_stab`` is ``ẍ + 2ζω ẋ + ω² x = 0``. For the
    flywheel ``M_stab = −I (ω² θ + 2 ζ ω θ̇)``.

    Attributes:
        frequency: Closed-loop natural frequency ω [rad/s].
        damping: Damping ratio ζ.
    """

    frequency: float
    damping: float

    def pendulum_moment(self, x: float, rate: float, m_p: float, h: float, g: float) -> float:
        """M_pend_stab [N·m] for displacement x [m] and rate ẋ [m/s]."""
        w = self.frequency
        return -m_p * (g + h * w * w) * x - 2.0 * self.damping * w * m_p * h * rate

    def flywheel_moment(self, theta: float, rate: float, inertia: float) -> float:
        """M_wheel_stab [N·m] for inclination θ [rad] and rate θ̇ [rad/s]."""
        w = self.frequency
        return -inertia * (w * w * theta + 2.0 * self.damping * w * rate)
