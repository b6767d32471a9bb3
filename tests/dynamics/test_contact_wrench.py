"""The contact wrench cone: Caron's closed form against point contacts at the corners, and its reduction to the
support polygon and the friction disc on level coplanar soles."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linprog

from gaitfix.dynamics.contact_wrench import UNBOUNDED_FRICTION, level_coplanar, sole_cone, wrench_feasible
from gaitfix.geometry.polygons import convex_hull


def corner_contacts_feasible(wrench: np.ndarray, half_x: float, half_y: float, mu: float) -> bool:
    """Whether ``wrench`` (6,) at the rectangle's centre is a sum of forces at its four corners, each in the
    friction pyramid ``mu`` about z (the definition the closed form solves)."""
    corners = [(sx * half_x, sy * half_y) for sx in (1, -1) for sy in (1, -1)]
    equality = np.zeros((6, 12))
    inequality = []
    for i, (x, y) in enumerate(corners):
        block = np.zeros((6, 3))
        block[:3] = np.eye(3)
        block[3:] = [[0, 0, y], [0, 0, -x], [-y, x, 0]]  # (x, y, 0) × f
        equality[:, 3 * i:3 * i + 3] = block
        for row in ([1, 0, -mu], [-1, 0, -mu], [0, 1, -mu], [0, -1, -mu]):
            line = np.zeros(12)
            line[3 * i:3 * i + 3] = row
            inequality.append(line)
    result = linprog(np.zeros(12), A_ub=np.array(inequality), b_ub=np.zeros(16), A_eq=equality, b_eq=wrench,
                     bounds=(None, None), method="highs")
    return result.status == 0


def test_the_closed_form_is_the_cone_of_the_four_corners():
    rng = np.random.default_rng(11)
    half_x, half_y, mu = 0.11, 0.065, 0.7
    cone = sole_cone(half_x, half_y, mu)
    agree = 0
    for _ in range(400):
        f = np.array([*rng.normal(0, 0.4, 2), 1.0])
        tau = np.array([rng.normal(0, half_y), rng.normal(0, half_x), rng.normal(0, 0.05)])
        wrench = np.concatenate([f, tau])
        closed = bool(np.all(cone @ wrench <= 1e-12))
        margin = np.max(cone @ wrench)
        if abs(margin) < 1e-7:
            continue  # on the boundary: either answer
        assert closed == corner_contacts_feasible(wrench, half_x, half_y, mu), wrench
        agree += closed
    assert 40 < agree < 360  # both answers exercised


class _Rows:
    """A minimal pattern of one sample for :func:`level_coplanar`."""

    def __init__(self, **columns):
        self.columns = {k: np.atleast_1d(np.asarray(v, dtype=float)) for k, v in columns.items()}

    def __len__(self):
        return len(self.columns["lfoot_z"])


def _feet(lz=0.0, rz=0.0, lpitch=0.0, lc=1.0, rc=1.0):
    return _Rows(lfoot_x=0, lfoot_y=0.1, lfoot_z=lz, lfoot_roll=0, lfoot_pitch=lpitch, lfoot_yaw=0,
                 rfoot_x=0, rfoot_y=-0.1, rfoot_z=rz, rfoot_roll=0, rfoot_pitch=0, rfoot_yaw=0,
                 lfoot_contact=lc, rfoot_contact=rc)


def test_level_coplanar_soles():
    assert level_coplanar(_feet())[0]
    assert level_coplanar(_feet(lz=1.0, rz=1.0))[0]
    assert not level_coplanar(_feet(rz=0.08))[0]
    assert level_coplanar(_feet(rz=0.08, rc=0.0))[0]  # the raised foot is in the air
    assert not level_coplanar(_feet(lpitch=0.1))[0]


@pytest.mark.parametrize("height", [0.0, 1.0])
def test_on_level_coplanar_soles_the_moment_limit_is_the_zmp_in_the_hull(height):
    """Two level soles at one height: the wrench (m g e_z, M_p) about a desired ZMP p is within the cone with
    unbounded friction iff its ZMP p + (−M_y, M_x)/F_z lies in the convex hull of the two rectangles."""
    rng = np.random.default_rng(5)
    identity = np.eye(3)
    soles = [(identity, np.array([0.05, 0.1, height]), 0.11, 0.065),
             (identity, np.array([0.3, -0.1, height]), 0.11, 0.065)]
    corners = np.array([centre[:2] + [sx * half_x, sy * half_y] for _, centre, half_x, half_y in soles
                        for sx in (1, -1) for sy in (1, -1)])
    hull = convex_hull(corners)
    point = np.array([0.15, 0.0, height])
    force = np.array([0.0, 0.0, 500.0])
    checked = 0
    for _ in range(300):
        zmp = rng.uniform([-0.2, -0.35], [0.55, 0.35])
        moment = np.array([(zmp[1] - point[1]) * force[2], -(zmp[0] - point[0]) * force[2], 0.0])
        edges = np.roll(hull, -1, axis=0) - hull
        cross = edges[:, 0] * (zmp[1] - hull[:, 1]) - edges[:, 1] * (zmp[0] - hull[:, 0])
        distance = np.min(cross / np.linalg.norm(edges, axis=1))
        if abs(distance) < 1e-6:
            continue
        assert wrench_feasible(soles, point, force, moment, UNBOUNDED_FRICTION) == (distance > 0), zmp
        checked += 1
    assert checked > 250


def test_friction_is_about_each_soles_normal():
    """One sole on a 20° slope (pitched toes-down about y): holding the weight straight up needs friction
    tan 20° = 0.364 about its normal."""
    pitch = np.radians(20.0)
    rotation = np.array([[np.cos(pitch), 0, np.sin(pitch)], [0, 1, 0], [-np.sin(pitch), 0, np.cos(pitch)]])
    soles = [(rotation, np.zeros(3), 0.11, 0.065)]
    force, moment = np.array([0.0, 0.0, 500.0]), np.zeros(3)
    assert wrench_feasible(soles, np.zeros(3), force, moment, 0.37)
    assert not wrench_feasible(soles, np.zeros(3), force, moment, 0.36)


def test_the_yaw_rows_bound_the_yaw_moment_only_when_asked():
    """A pure yaw moment beyond μ (X + Y) f_z is refused by the whole cone; the report's cone leaves yaw free
    (the flat-ground checks it reduces to bound none)."""
    soles = [(np.eye(3), np.zeros(3), 0.1, 0.05)]
    force = np.array([0.0, 0.0, 100.0])
    within, beyond = np.array([0.0, 0.0, 0.99 * 0.7 * 0.15 * 100]), np.array([0.0, 0.0, 1.01 * 0.7 * 0.15 * 100])
    assert wrench_feasible(soles, np.zeros(3), force, within, 0.7, yaw=True)
    assert not wrench_feasible(soles, np.zeros(3), force, beyond, 0.7, yaw=True)
    assert wrench_feasible(soles, np.zeros(3), force, beyond, 0.7)
