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
(:mod:`gaitfix.dynamics.centroidal`) — so the moment a model produces at sample k is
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
        integral: Sum of ``current · Δt`` up to k−1 [m·s or rad·s].
    """

    previous: float = 0.0
    current: float = 0.0
    integral: float = 0.0

    def rate(self, dt: float) -> float:
        """Backward-difference rate at k [m/s or rad/s] (causal)."""
        return (self.current - self.previous) / dt

    def advance(self, acceleration: float, dt: float) -> None:
        """Step to k+1 with the central-difference acceleration at k [m/s² or rad/s²]."""
        following = 2.0 * self.current - self.previous + dt * dt * acceleration
        self.integral += self.current * dt
        self.previous, self.current = self.current, following


def pendulum_acceleration(x: float, moment: float, m_p: float, h: float, g: float) -> float:
    """ẍ_p of Eq. 1 [m/s²]: ``(g x + M / m_p) / h`` for displacement x [m], moment M [N·m]."""
    return (g * x + moment / m_p) / h


@dataclass(frozen=True)
class Stabilizer:
    """Stabiliser bringing a model back to 0 (Takenaka 2009, Sec. IV A: "a simple PD controller").

    For the pendulum a PID, ``M_stab = −m_p h (k_p x + k_d ẋ + k_i ∫x dt) − m_p g x``, whose closed
    loop ``m_p h ẍ = m_p g x + M_stab`` has the characteristic polynomial
    ``(s + a)(s² + 2ζω s + ω²)``:

        k_p = ω² + 2ζω a,    k_d = 2ζω + a,    k_i = a ω².

    The integral pole ``a`` brings the pendulum back to 0 even under a
    constant moment error (which then becomes a constant ZMP shift of exactly
    that error, instead of ``(1 + g / h ω²)`` times it with a PD); ``a = 0`` is
    the PD. For the flywheel a PD, ``M_stab = −I (ω² θ + 2ζω θ̇)``.

    Attributes:
        frequency: Closed-loop natural frequency ω [rad/s].
        damping: Damping ratio ζ.
        integral: Integral pole a [rad/s] (pendulum only).
    """

    frequency: float
    damping: float
    integral: float = 0.0

    def pendulum_gains(self) -> tuple[float, float, float]:
        """The pendulum's ``(k_p, k_d, k_i)`` [1/s², 1/s, 1/s³]."""
        w, a, zeta = self.frequency, self.integral, self.damping
        return w * w + 2.0 * zeta * w * a, 2.0 * zeta * w + a, a * w * w

    def flywheel_gains(self) -> tuple[float, float]:
        """The flywheel's ``(ω², 2ζω)`` [1/s², 1/s]."""
        w = self.frequency
        return w * w, 2.0 * self.damping * w

    def pendulum_moment(self, x: float, rate: float, integral: float, m_p: float, h: float, g: float) -> float:
        """M_pend_stab [N·m] for displacement x [m], rate ẋ [m/s] and ∫x dt [m·s]."""
        k_p, k_d, k_i = self.pendulum_gains()
        return -m_p * h * (k_p * x + k_d * rate + k_i * integral) - m_p * g * x

    def flywheel_moment(self, theta: float, rate: float, inertia: float) -> float:
        """M_wheel_stab [N·m] for inclination θ [rad] and rate θ̇ [rad/s]."""
        k_theta, k_rate = self.flywheel_gains()
        return -inertia * (k_theta * theta + k_rate * rate)
