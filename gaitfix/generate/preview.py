"""ZMP preview control of the cart-table model (Kajita et al., ICRA 2003).

The approximate model: a cart of mass ``m`` on a massless table at the
constant CoM height ``z_c`` [m]. Per horizontal axis, with cart position
``x`` [m] and gravity ``g`` [m/s²], the ZMP of the table is

    p = x − (z_c / g) ẍ.

Discrete model (sample period Δt [s]), jerk input ``u = dẍ/dt`` [m/s³]
held over each step, state ``x_k = (x, ẋ, ẍ)`` [m, m/s, m/s²]:

    x_{k+1} = A x_k + B u_k,      p_k = C x_k,
    A = [[1, Δt, Δt²/2], [0, 1, Δt], [0, 0, 1]],
    B = [Δt³/6, Δt²/2, Δt]ᵀ,      C = [1, 0, −z_c/g].

Preview control with integral action (Katayama et al. 1985, as Kajita
2003 uses it). With the tracking error ``e_k = p_k − p_ref,k`` the
controller minimises

    J = Σ_k  Q_e e_k² + R Δu_k²,           Q_e = 1,  R = 1e-6  (state weight Q_x = 0)

on the augmented system (state ``[e; Δx]``, ``Δx_k = x_k − x_{k−1}``):

    Ã = [[1, C A], [0, A]],   B̃ = [C B; B],   Ĩ = [1; 0; 0; 0],   F̃ = [C A; A],
    Q̃ = diag(Q_e, 0, 0, 0).

``P̃`` solves the discrete algebraic Riccati equation
(``scipy.linalg.solve_discrete_are``), and with ``S = (R + B̃ᵀ P̃ B̃)⁻¹``:

    G_i = S B̃ᵀ P̃ Ĩ,         G_x = S B̃ᵀ P̃ F̃,       Ã_c = Ã − B̃ S B̃ᵀ P̃ Ã,
    G_d(1) = −G_i,          X(1) = −Ã_cᵀ P̃ Ĩ,
    G_d(j) = S B̃ᵀ X(j−1),   X(j) = Ã_cᵀ X(j−1),      j = 2 … N_L,

and the control law over a preview horizon of ``N_L = round(horizon / Δt)``
samples (1.6 s by default) is

    u_k = −G_i Σ_{i=0}^{k} e_i − G_x (x_k − x_0) − Σ_{j=1}^{N_L} G_d(j) (p_ref,k+j − p_ref,0),

with the cart at rest on the first reference point, ``x_0 = (p_ref,0, 0, 0)``:
this is the law in increments (Katayama's form) summed from that rest, so a
constant reference keeps the cart exactly still and shifting the reference
shifts the motion. (The truncated preview misses ``Σ_{j>N_L} G_d(j)``, 0.3 %
of ``G_x,1`` at 1.6 s; the integral action removes the resulting slow drift.)
Past its last sample the reference is extended by holding its last value for
the preview horizon.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

GRAVITY = 9.81
"""[m/s²] Default gravitational acceleration."""
Q_ERROR = 1.0
"""Weight of the ZMP tracking error e² [1/m²] (Kajita 2003)."""
R_INPUT = 1e-6
"""Weight of the input increment Δu² [s⁶/m²] (Kajita 2003)."""
HORIZON = 1.6
"""[s] Default preview horizon."""


@dataclass(frozen=True)
class PreviewGains:
    """The cart-table model and its preview controller (see the module docstring).

    Attributes:
        A: State matrix, shape (3, 3).
        B: Input vector [jerk → state], shape (3,).
        C: Output row (ZMP), shape (3,).
        gi: Integral gain G_i [m/s³ per m·sample].
        gx: State gain G_x, shape (3,).
        gd: Preview gains G_d(1 … N_L), shape (N_L,).
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    gi: float
    gx: np.ndarray
    gd: np.ndarray


def cart_table(dt: float, com_height: float, g: float = GRAVITY) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The discrete cart-table model ``(A (3, 3), B (3,), C (3,))`` for period ``dt`` [s]."""
    A = np.array([[1.0, dt, dt * dt / 2.0], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
    B = np.array([dt**3 / 6.0, dt * dt / 2.0, dt])
    C = np.array([1.0, 0.0, -com_height / g])
    return A, B, C


def preview_gains(
    dt: float,
    com_height: float,
    g: float = GRAVITY,
    horizon: float = HORIZON,
    q_error: float = Q_ERROR,
    r_input: float = R_INPUT,
) -> PreviewGains:
    """Preview control gains of the cart-table model.

    Args:
        dt: Sample period [s].
        com_height: Constant CoM height z_c [m].
        g: Gravitational acceleration [m/s²].
        horizon: Preview horizon [s]; N_L = round(horizon / dt) samples.
        q_error: Q_e, weight of the ZMP error.
        r_input: R, weight of the input increment.
    """
    if dt <= 0 or com_height <= 0 or horizon < dt:
        raise ValueError(f"need dt > 0, com_height > 0, horizon ≥ dt (got {dt}, {com_height}, {horizon})")
    A, B, C = cart_table(dt, com_height, g)
    At = np.zeros((4, 4))
    At[0, 0] = 1.0
    At[0, 1:] = C @ A
    At[1:, 1:] = A
    Bt = np.concatenate([[C @ B], B]).reshape(4, 1)
    It = np.array([[1.0], [0.0], [0.0], [0.0]])
    Ft = np.vstack([(C @ A).reshape(1, 3), A])
    Qt = np.diag([q_error, 0.0, 0.0, 0.0])
    from scipy.linalg import solve_discrete_are  # here: importing SciPy's linalg takes 0.3 s

    P = solve_discrete_are(At, Bt, Qt, np.array([[r_input]]))
    S = 1.0 / (r_input + (Bt.T @ P @ Bt).item())
    gi = S * (Bt.T @ P @ It).item()
    gx = S * (Bt.T @ P @ Ft).reshape(3)
    Ac = At - S * Bt @ (Bt.T @ P @ At)
    steps = int(round(horizon / dt))
    gd = np.empty(steps)
    gd[0] = -gi
    X = -Ac.T @ P @ It
    for j in range(1, steps):
        gd[j] = S * (Bt.T @ X).item()
        X = Ac.T @ X
    return PreviewGains(A=A, B=B, C=C, gi=gi, gx=gx, gd=gd)


def preview_control(
    zmp_ref: np.ndarray,
    dt: float,
    com_height: float,
    g: float = GRAVITY,
    horizon: float = HORIZON,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Cart motion whose ZMP follows ``zmp_ref`` along one horizontal axis.

    Args:
        zmp_ref: Reference ZMP p_ref,k [m] at t_k = k Δt, shape (N,).
        dt: Sample period Δt [s].
        com_height: Constant CoM height z_c [m].
        g: Gravitational acceleration [m/s²].
        horizon: Preview horizon [s].

    Returns:
        ``(x, xd, xdd, zmp)``, each shape (N,): cart position [m], velocity
        [m/s], acceleration [m/s²], and the model's own ZMP
        ``x − (z_c/g) ẍ`` [m] (not the reference).
    """
    ref = np.asarray(zmp_ref, dtype=np.float64).reshape(-1)
    n = len(ref)
    gains = preview_gains(dt, com_height, g, horizon)
    steps = len(gains.gd)
    origin = ref[0]
    extended = np.concatenate([ref, np.full(steps, ref[-1])]) - origin
    A, B, C, gi, gx, gd = gains.A, gains.B, gains.C, gains.gi, gains.gx, gains.gd
    states = np.empty((n, 3))
    state = np.zeros(3)  # relative to x_0
    error_sum = 0.0
    for k in range(n):
        states[k] = state
        error_sum += float(C @ state) - extended[k]
        u = -gi * error_sum - float(gx @ state) - float(gd @ extended[k + 1 : k + 1 + steps])
        state = A @ state + B * u
    x, xd, xdd = states[:, 0] + origin, states[:, 1].copy(), states[:, 2].copy()
    zmp = x - (com_height / g) * xdd
    return x, xd, xdd, zmp
