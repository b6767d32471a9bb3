"""The contact wrench cone of the soles in contact: the limits on ground that is not one level plane.

A sole in contact lies on its own surface (:mod:`gaitfix.pattern.surfaces`). Its rectangle
``[x_min, x_max] × [y_min, y_max]`` in the sole frame has half-lengths ``X, Y`` about its centre ``o``;
a wrench ``(f, τ)`` at ``o`` in the sole frame is one the sole can exert (Caron, Pham, Nakamura,
ICRA 2015, the closed form for a rectangle with the friction pyramid ``μ`` about the sole's normal) iff

    |f_x| ≤ μ f_z,   |f_y| ≤ μ f_z,   |τ_x| ≤ Y f_z,   |τ_y| ≤ X f_z,
    τ_min ≤ τ_z ≤ τ_max,
    τ_min = −μ (X + Y) f_z + |Y f_x − μ τ_x| + |X f_y − μ τ_y|,
    τ_max =  μ (X + Y) f_z − |Y f_x + μ τ_x| − |X f_y + μ τ_y|,

16 linear inequalities ``A w ≤ 0`` (:func:`sole_cone`). The detailed model's wrench ``(F, M_p)`` about
the desired ZMP ``p`` (:mod:`gaitfix.dynamics.centroidal`) is within the limits iff it is the sum of
wrenches the soles in contact exert, each moved to ``p``:

    F = Σ_i R_i f_i,   M_p = Σ_i (R_i τ_i + (o_i − p) × R_i f_i),   A_i (f_i, τ_i) ≤ 0,

a linear feasibility problem (:func:`wrench_feasible`). The report leaves out the yaw rows
``τ_min ≤ τ_z ≤ τ_max``: the flat-ground checks (the polygon, the friction disc) bound no yaw moment,
and soles a millimetre off level and coplanar must not meet a limit those a micrometre off do not. :func:`wrench_limits` tells the two ways out of it
apart: the force beyond the sum of the soles' circular friction cones ``|f − (f·n_i) n_i| ≤ μ f·n_i`` (a
friction violation), or the force within them but the wrench beyond the cone (the moments no sole
distribution exerts: outside the support region, the ZMP's limit).
On soles that are coplanar and level (:func:`level_coplanar`) these limits are the support polygon's
and the friction disc's of :mod:`gaitfix.dynamics.support` and :class:`gaitfix.reporting.sections.Friction`
— the moment part is exactly "the ZMP in the convex hull of the rectangles" there — so those samples keep
today's checks and only the others are judged here (docs/method.md, "Ground that is not one plane").
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linprog

from gaitfix.geometry.lie import rpy_matrix
from gaitfix.pattern.columns import FOOT_PREFIX
from gaitfix.pattern.surfaces import sole_normals

UNBOUNDED_FRICTION = 1e3
"""A friction coefficient standing for "unbounded": :func:`wrench_feasible` then asks the moment limit alone."""
YAW_ROWS = slice(8, 16)
"""The rows of :func:`sole_cone` bounding the yaw moment ``τ_z`` (yaw friction)."""
YAW_KEPT = np.repeat([1.0, 0.0], 8)[:, None]
"""Multiplies :func:`sole_cone`'s rows: 0 on :data:`YAW_ROWS`, which then bound nothing (``0 ≤ 0``)."""
LEVEL_HEIGHT = 1e-3
"""[m] Soles in contact whose frame heights differ by at most this are coplanar (when level)."""
LEVEL_NORMAL = 1e-9
"""A sole whose normal's horizontal part is at most this is level."""


def sole_cone(half_x: float, half_y: float, mu: float) -> np.ndarray:
    """Caron's closed-form contact wrench cone of a rectangle of half-lengths ``half_x``, ``half_y`` [m] with
    friction ``mu``: ``A`` (16, 6) with ``A (f_x, f_y, f_z, τ_x, τ_y, τ_z) ≤ 0`` at its centre, sole frame."""
    X, Y = half_x, half_y
    rows = [[-1, 0, -mu, 0, 0, 0], [1, 0, -mu, 0, 0, 0], [0, -1, -mu, 0, 0, 0], [0, 1, -mu, 0, 0, 0],
            [0, 0, -Y, -1, 0, 0], [0, 0, -Y, 1, 0, 0], [0, 0, -X, 0, -1, 0], [0, 0, -X, 0, 1, 0]]
    for a in (1, -1):
        for b in (1, -1):  # τ_z ≥ τ_min and τ_z ≤ τ_max, each |·| + |·| as four planes
            rows.append([a * Y, b * X, -mu * (X + Y), -a * mu, -b * mu, -1])
            rows.append([a * Y, b * X, -mu * (X + Y), a * mu, b * mu, 1])
    return np.array(rows, dtype=float)


def level_coplanar(pattern) -> np.ndarray:
    """Per sample whether the soles in contact are level and at one height (or none is in contact), shape (N,)."""
    cols, n = pattern.columns, len(pattern)
    level = np.ones(n, dtype=bool)
    heights = []
    for prefix in FOOT_PREFIX.values():
        on = cols[f"{prefix}_contact"] > 0.5
        normal = sole_normals(cols, prefix)
        level &= ~on | (np.hypot(normal[:, 0], normal[:, 1]) <= LEVEL_NORMAL)
        heights.append(np.where(on, cols[f"{prefix}_z"], np.nan))
    both = ~np.isnan(heights[0]) & ~np.isnan(heights[1])
    level &= ~both | (np.abs(heights[0] - heights[1]) <= LEVEL_HEIGHT)
    return level


def soles_in_contact(robot, pattern, k: int) -> list[tuple[np.ndarray, np.ndarray, float, float]]:
    """The soles in contact at sample ``k``: (rotation (3, 3), rectangle centre in the world (3,), X, Y)."""
    out = []
    for side, prefix in FOOT_PREFIX.items():
        if pattern.columns[f"{prefix}_contact"][k] > 0.5:
            foot = pattern.foot(side)
            rotation = rpy_matrix(foot.rpy[k:k + 1])[0]
            corners = robot.legs[side].sole_corners  # (4, 3) in the sole frame
            low, high = corners.min(axis=0), corners.max(axis=0)
            centre = foot.position[k] + rotation @ (0.5 * (low + high))
            out.append((rotation, centre, 0.5 * float(high[0] - low[0]), 0.5 * float(high[1] - low[1])))
    return out


def wrench_feasible(soles, point: np.ndarray, force: np.ndarray, moment: np.ndarray, mu: float,
                    yaw: bool = False) -> bool:
    """Whether ``(force, moment)`` [N, N·m] about ``point`` (3,) [m] is a sum of wrenches the ``soles``
    (:func:`soles_in_contact`) exert with friction ``mu``: the linear feasibility problem of the module docstring;
    with ``yaw`` False (the report's) without the rows ``τ_min ≤ τ_z ≤ τ_max`` (:data:`YAW_ROWS`)."""
    if not soles:
        return False
    count = len(soles)
    equality = np.zeros((6, 6 * count))
    inequality = np.zeros((16 * count, 6 * count))
    for i, (rotation, centre, half_x, half_y) in enumerate(soles):
        lever = centre - point
        cross = np.array([[0, -lever[2], lever[1]], [lever[2], 0, -lever[0]], [-lever[1], lever[0], 0]])
        equality[:3, 6 * i:6 * i + 3] = rotation
        equality[3:, 6 * i:6 * i + 3] = cross @ rotation
        equality[3:, 6 * i + 3:6 * i + 6] = rotation
        cone = sole_cone(half_x, half_y, mu)
        inequality[16 * i:16 * i + 16, 6 * i:6 * i + 6] = cone if yaw else cone * YAW_KEPT
    scale = max(float(np.abs(force).max()), 1e-9)  # in units of the force: the tolerances are relative
    result = linprog(np.zeros(6 * count), A_ub=inequality, b_ub=np.zeros(16 * count), A_eq=equality,
                     b_eq=np.concatenate([force, moment]) / scale, bounds=(None, None), method="highs")
    return result.status == 0


def friction_feasible(normals: list[np.ndarray], force: np.ndarray, mu: float) -> bool:
    """Whether ``force`` (3,) [N] is a sum of forces in the friction cones ``|f − (f·n) n| ≤ μ f·n`` about the
    ``normals`` (unit (3,) each): each cone by the :data:`CONE_SIDES`-sided pyramid inscribed in it."""
    angles = 2 * np.pi * (np.arange(CONE_SIDES) + 0.5) / CONE_SIDES
    inequality, columns = [], []
    for i, normal in enumerate(normals):
        tangent = np.cross(normal, [1.0, 0.0, 0.0] if abs(normal[0]) < 0.9 else [0.0, 1.0, 0.0])
        tangent /= np.linalg.norm(tangent)
        basis = np.stack([tangent, np.cross(normal, tangent), normal], axis=1)  # sole-normal axes in the world
        columns.append(basis)
        for angle in angles:  # (cos a, sin a) · f_t ≤ μ cos(π/S) f_n
            row = np.zeros(3 * len(normals))
            row[3 * i:3 * i + 3] = [np.cos(angle), np.sin(angle), -mu * np.cos(np.pi / CONE_SIDES)]
            inequality.append(row)
    scale = max(float(np.abs(force).max()), 1e-9)
    result = linprog(np.zeros(3 * len(normals)), A_ub=np.array(inequality), b_ub=np.zeros(len(inequality)),
                     A_eq=np.concatenate(columns, axis=1), b_eq=force / scale, bounds=(None, None), method="highs")
    return result.status == 0


CONE_SIDES = 32
"""Sides of the pyramid inscribed in a circular friction cone (its μ is ``cos(π/32) = 0.995`` of the cone's)."""


def wrench_limits(robot, pattern, force: np.ndarray, moment: np.ndarray, mu: float,
                  rows: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The limits of the soles in contact at the samples ``rows`` (K,) of ``pattern`` on the wrench ``force``
    (N, 3) [N], ``moment`` (N, 3) [N·m] about the desired ZMP, with friction ``mu``.

    Returns ``(slipping, outside, ratio)``, each (K,): the force beyond the sum of the soles' friction cones
    about their normals (:func:`friction_feasible`; exact, no linear program, when the soles' normals are
    equal); the force within them but the wrench beyond the contact wrench cone (:func:`wrench_feasible`:
    the moments are what the soles cannot exert); and the friction ratio ``|F − (F·n) n| / F·n`` when the
    soles in contact share their normal ``n``, NaN otherwise.
    """
    zmp = pattern.zmp
    slipping, outside = np.zeros(len(rows), dtype=bool), np.zeros(len(rows), dtype=bool)
    ratio = np.full(len(rows), np.nan)
    for j, k in enumerate(rows.tolist()):
        soles = soles_in_contact(robot, pattern, k)
        normals = [rotation[:, 2] for rotation, *_ in soles]
        if all(np.array_equal(normals[0], n) for n in normals[1:]):
            along = float(force[k] @ normals[0])
            ratio[j] = np.linalg.norm(force[k] - along * normals[0]) / along if along > 0 else np.inf
            slipping[j] = not ratio[j] <= mu
        else:
            slipping[j] = not friction_feasible(normals, force[k], mu)
        if not slipping[j]:
            outside[j] = not wrench_feasible(soles, zmp[k], force[k], moment[k], mu)
    return slipping, outside, ratio
