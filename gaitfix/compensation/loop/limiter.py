"""Ground reaction force and moment limiters (Takenaka 2009, Fig. 10 / Eq. 6–8, 13–14).

Pure scalar functions, called once per sample (:func:`limit_support`: both planes;
the others: one plane): plain Python floats and :mod:`math`, no numpy. Forces are in N, moments in N·m, the slope ``h``
(pendulum height) in m.

- :func:`limit_force` is the FF-2 limiter (Eq. 7–8): ``F_ltd = clamp(F_unltd)``.
- :func:`limit_force_moment` is Fig. 10's FF-3 limiter in one plane, as the paper states it
  (the reference the tests hold the paper's rule to). Moving a point
  ``(F, M)`` along the line of slope ``dM/dF = h`` changes only the inverted
  pendulum's share, since ``ΔM_pend = h ΔF_pend`` (Eq. 3); any other move
  changes the flywheel's share ``M_wheel_stab_ltd = M_ltd − h (F_ltd − F_bias)``
  (Eq. 13–14), which the limiter keeps as small as it can.
- :func:`limit_support` is FF-3's limiter as the loop runs it: the force limited by friction as
  FF-2 limits it (the pendulum's moment following), then the ZMP to the polygon's nearest point,
  so that the flywheel, not the pendulum, takes the moment the polygon cuts. That departs from
  Fig. 10 (docs/method.md, "Limits").
"""

from __future__ import annotations

import math

from gaitfix.compensation.loop.limits import friction_boxes
from gaitfix.geometry.nearest import nearest_point


def limit_force(force: float, force_min: float, force_max: float) -> float:
    """FF-2 limiter (Takenaka 2009, Eq. 7–8): ``F_ltd = min(max(F, F_min), F_max)``.

    Args:
        force: Unlimited force ``F_total_unltd`` [N].
        force_min: Lower limit ``F_min`` [N] (may be ``-inf``).
        force_max: Upper limit ``F_max`` [N] (may be ``+inf``), ``F_min ≤ F_max``.

    Returns:
        The limited force ``F_total_ltd`` [N]; ``force`` itself when inside.

    Raises:
        ValueError: If ``F_min > F_max`` or an argument is NaN.
    """
    if not force_min <= force_max:
        raise ValueError(f"force range [{force_min}, {force_max}] is empty")
    if force != force:
        raise ValueError("force is NaN")
    return float(force_min if force < force_min else force_max if force > force_max else force)


def limit_force_moment(
    force: float,
    moment: float,
    slope: float,
    force_min: float,
    force_max: float,
    moment_min: float,
    moment_max: float,
) -> tuple[float, float]:
    """FF-3 force and moment limiter (Takenaka 2009, Fig. 10 / Eq. 9–14).

    Moves ``(F_u, M_u)`` into the rectangle ``R = [F_min, F_max] × [M_min, M_max]``
    (inclusive) along the line ``L(s) = (F_u + s, M_u + h s)``:

    1. ``(F_u, M_u) ∈ R``: returned unchanged.
    2. ``L`` crosses ``R``: the set ``{s : L(s) ∈ R} = [s_lo, s_hi]`` is an interval;
       the output is ``L(s*)`` with ``s* = clamp(0, s_lo, s_hi)``, the crossing
       nearest to the input (only the pendulum's share changes).
    3. ``L`` misses ``R``: the point of ``R`` with the smallest perpendicular
       distance ``|M − M_u − h (F − F_u)| / √(1 + h²)`` to ``L``, measured in the
       ``(F, M)`` plane with F in N and M in N·m. The distance is linear in
       ``(F, M)`` and of one sign on ``R``, so the minimum is the corner
       ``(F_max, M_min)`` when ``R`` lies above ``L`` and ``(F_min, M_max)`` when
       below (for ``h > 0`` the corner does not depend on the units chosen).

    Degenerate rectangles (``F_min = F_max`` and/or ``M_min = M_max``) follow the
    same rule; flight, both ranges ``{0}``, gives ``(0, 0)``. Bounds may be
    infinite. ``h = 0`` is allowed (never arises upstream, where h is the pendulum
    height): ``L`` is horizontal, only F moves; if ``M_u ∉ [M_min, M_max]``, ``L``
    is parallel to the nearest edge, every point of which is equally close, and the
    one nearest the input is taken: ``(clamp(F_u), clamp(M_u))``.

    Args:
        force: Unlimited force ``F_total_unltd`` [N], finite.
        moment: Unlimited moment ``M_total_unltd`` [N·m], finite.
        slope: ``h = dM/dF`` [m], finite and ``≥ 0``.
        force_min, force_max: Force limits [N], ``F_min ≤ F_max``.
        moment_min, moment_max: Moment limits [N·m], ``M_min ≤ M_max``.

    Returns:
        ``(F_total_ltd, M_total_ltd)`` [N, N·m], inside ``R``.

    Raises:
        ValueError: On an empty range, a negative, infinite or NaN slope, or a
            non-finite force or moment.
    """
    if not force_min <= force_max:
        raise ValueError(f"force range [{force_min}, {force_max}] is empty")
    if not moment_min <= moment_max:
        raise ValueError(f"moment range [{moment_min}, {moment_max}] is empty")
    check_slope(slope)
    if not (math.isfinite(force) and math.isfinite(moment)):
        raise ValueError(f"force and moment must be finite, got ({force}, {moment})")
    force, moment = float(force), float(moment)
    if force_min <= force <= force_max and moment_min <= moment <= moment_max:
        return force, moment
    if slope == 0.0:
        return _clamp(force, force_min, force_max), _clamp(moment, moment_min, moment_max)

    # {s : L(s) ∈ R} = [F_min − F_u, F_max − F_u] ∩ [(M_min − M_u)/h, (M_max − M_u)/h].
    s_force_max = force_max - force
    s_moment_min = (moment_min - moment) / slope
    s_lo = max(force_min - force, s_moment_min)
    s_hi = min(s_force_max, (moment_max - moment) / slope)
    if s_lo <= s_hi:
        s = s_lo if s_lo > 0.0 else s_hi  # 0 ∉ [s_lo, s_hi] here (the input is outside R)
        # The clamp only removes rounding (≤ 1 ulp) past the edge just reached.
        return (
            _clamp(force + s, force_min, force_max),
            _clamp(moment + slope * s, moment_min, moment_max),
        )
    # Misses: either L reaches M_min only right of F_max (R lies above L, nearest
    # corner (F_max, M_min)) or L reaches M_max only left of F_min (R below L).
    # Deciding from the same s values as the test above keeps the choice consistent.
    if s_moment_min > s_force_max:
        return float(force_max), float(moment_min)
    return float(force_min), float(moment_max)


def limit_support(
    force_s: float, moment_s: float, force_l: float, moment_l: float, slope_s: float, slope_l: float,
    fz: float, mu_fz: float, zmp_s: float, zmp_l: float, polygon,
) -> tuple[float, float, float, float]:
    """FF-3's limiter of both planes as the loop runs it: friction on the pendulum, the polygon's cut on
    the flywheel.

    1. Friction: the force is clamped to the friction box of the asked force F
       (:func:`~gaitfix.compensation.loop.limits.friction_boxes` of F: it holds F exactly when the disc
       ``|F| ≤ μ F_z`` does, to rounding), ``F'_j = clamp(F_j, ±half_j)`` — FF-2's limit — and the
       pendulum's moment follows its force along Fig. 10's line, ``M'_j = M_j + h_j (F'_j − F_j)``
       (the asked ``M_j`` where friction does not bind).
    2. Support: with ``z = p − M' / F_z`` (heading frame), P the shrunk support polygon and ``n`` its
       point nearest to z, the output moment is ``M''_j = (p_j − n_j) F_z`` (``M'_j`` where
       ``n_j = z_j``): the ZMP goes to the point of P nearest the one friction left, and the
       flywheel takes the whole cut, ``M_wheel_stab_ltd = M_wheel_stab + F_z (z_j − n_j)`` (Eq. 14).
       Where z is in P and friction does not bind, the inputs are returned unchanged.

    The result is continuous in the inputs: at the friction disc's edge step 1 moves nothing, so an
    asked force on either side of it (rounding) gives nearly the same output.

    Fig. 10 (:func:`limit_force_moment`) moves a polygon-limited moment along the pendulum's line,
    ``ΔM = h ΔF``. The pendulum is unstable (``g / h``): what it absorbs while the ZMP is held at the
    polygon grows until its stabiliser gives it back, later, as a ZMP shift where the asked ZMP may
    be well inside the support (on G1's PlaCo walks up to 86–95 mm beyond the input's distance outside
    the soles). The flywheel (Eq. 4) is a double integrator whose PD gives back only the impulse
    taken. Its divergence bound ``max_flywheel`` still applies.

    Args:
        force_s, force_l: Asked forces ``F_j`` [N], heading frame (sagittal, lateral).
        moment_s, moment_l: Asked moments ``M_j`` about the desired ZMP [N·m].
        slope_s, slope_l: Pendulum heights ``h_j`` [m] (``≥ 0``).
        fz: Vertical force ``F_z`` [N], ``> 0``.
        mu_fz: Friction radius ``μ' F_z`` [N], finite, ``≥ 0``.
        zmp_s, zmp_l: Desired ZMP ``p`` [m], heading frame.
        polygon: The shrunk support polygon, a
            :class:`~gaitfix.compensation.loop.limits.PreparedPolygon` (heading frame; no vertices: the
            desired ZMP alone).

    Raises:
        ValueError: A force or moment that is not finite, or a friction radius not finite and ``≥ 0``.

    Returns:
        ``(F_s, M_s, F_l, M_l)`` limited.
    """
    _check_limiter_inputs(force_s, moment_s, force_l, moment_l, mu_fz)
    half_s, half_l = friction_boxes(force_s, force_l, mu_fz)
    f_s = -half_s if force_s < -half_s else half_s if force_s > half_s else force_s
    f_l = -half_l if force_l < -half_l else half_l if force_l > half_l else force_l
    m_s = moment_s if f_s == force_s else moment_s + slope_s * (f_s - force_s)
    m_l = moment_l if f_l == force_l else moment_l + slope_l * (f_l - force_l)
    z_s, z_l = zmp_s - m_s / fz, zmp_l - m_l / fz
    near_s, near_l = nearest_point(polygon.vertices or [(zmp_s, zmp_l)], polygon.area2, z_s, z_l)
    return (float(f_s), float(m_s) if near_s == z_s else (zmp_s - near_s) * fz,
            float(f_l), float(m_l) if near_l == z_l else (zmp_l - near_l) * fz)


def _check_limiter_inputs(force_s: float, moment_s: float, force_l: float, moment_l: float, mu_fz: float) -> None:
    """Raise ValueError for a non-finite force or moment, or a friction radius that is not finite and ``≥ 0``."""
    if not all(map(math.isfinite, (force_s, moment_s, force_l, moment_l))):
        raise ValueError(f"forces and moments must be finite, got ({force_s}, {moment_s}, {force_l}, {moment_l})")
    if not 0.0 <= mu_fz < math.inf:
        raise ValueError(f"the friction limit mu F_z must be finite and >= 0, got {mu_fz}")


def check_slope(slope: float) -> None:
    """Raise ValueError unless a pendulum slope ``h`` [m] (:func:`limit_force_moment`) is
    finite and ``≥ 0``."""
    if not 0.0 <= slope < math.inf:
        raise ValueError(f"slope must be finite and >= 0, got {slope}")


def _clamp(value: float, low: float, high: float) -> float:
    return float(low if value < low else high if value > high else value)
