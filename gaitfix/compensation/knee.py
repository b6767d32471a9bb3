"""Knee bending compensation (Takenaka 2009, Sec. V, Fig. 12–13, Eq. 15/16).

The pattern was designed on a model without knees. Its knee bending is
compensated kinematically by moving the detailed model's body (x, y, pitch,
roll, z; yaw stays the pattern's) so that, per sample and per plane of the
heading frame (sagittal: x, θ = pitch; lateral: y, θ = −roll), over the groups
``i`` = thigh and shin of both legs plus the upper body:

    Eq. 15   Σ m_i (x_i^c − x_i^t)                          = K15
    Eq. 16   Σ m_i h_i (x_i^c − x_i^t) + Σ I_i (θ_i^c − θ_i^t) = K16

and, beyond the paper (which neglects vertical motion), vertically

    m (c_z^c − z_body^t) = K15z,

the detailed model's CoM height following the pattern's body height as the
approximate model's mass does (it rides on the body). Without it, bending and
lifting the legs moves the detailed CoM vertically, which in a flight phase
means a vertical force where there must be none.

Groups, by the position in the leg chain of each body's parent joint: *thigh* =
bodies of the joints before the knee, *shin* = bodies of the knee up to, not
including, the last joint; the *foot* (last joint's body) is at the pattern's
sole in both models and cancels. *Upper body* = every other body (root,
torso, arms, head). ``m_i`` is a group's mass; ``h_i`` its CoM height and
``I_i`` its composite rotational inertia about its CoM (I_yy sagittal, I_xx
lateral), both at the standard posture and constant.

Detailed model ``c`` (Fig. 12c): the body at the unknown pose, legs by IK to
the pattern's soles, non-leg joints at the pattern's ``q_<joint>`` or nominal;
``x_i^c`` = group CoM, ``θ_i^c`` = pitch / −roll of the group's principal link
(thigh: body of the joint just before the knee; shin: the knee's body; upper
body: the root) in the heading frame relative to the standard posture, from
``rpy(Rz(−ψ) R R_std^T)``.

Telescopic model ``t`` (Fig. 12b): body at the pattern's pose, upper-body CoM
fixed in the root as in the detailed model; per leg the hip centre ``H``
(:func:`gaitfix.generate.walk.hip_centre`, carried by the body) and the ankle
``A`` (last leg joint's origin, carried by the sole); the thigh and shin CoMs
at ``H + s_i (A − H)``, ``s_i`` the fraction at which the detailed group's CoM
projects onto ``HA`` at the standard posture; ``θ^t`` the angle of ``HA`` in the
heading frame, ``atan2(−u_x, −u_z)`` / ``atan2(−u_y, −u_z)`` of ``u = A − H``,
relative to the standard posture.

``K15, K16`` are both sides evaluated at the standard posture (non-zero: the
detailed CoMs lie off the hip–ankle lines), so the standard posture is its own
solution. Per sample the five equations are solved for ``(x, y, pitch, roll, z)``
by Newton's method, started from the previous samples' correction (linearly
extrapolated from the last two), with a forward-difference Jacobian (step
1e-6 m / rad) carried from sample to sample and updated by Broyden's rule
``J += (Δr − J Δu) Δuᵀ / |Δu|²``; it is recomputed whenever a step shrinks the
residual less than tenfold. Each evaluation is both legs' IK
(:class:`~gaitfix.robot.ik.LegIK`, warm-started) and one
``pin.centerOfMass`` with subtree CoMs: a group's first moment is a difference
of subtrees' (thigh = subtree(hip) − subtree(knee), …).

Convergence: ``|E15 − K15| ≤ tol · m L`` and ``|E16 − K16| ≤ tol · m L²`` per
plane, ``m`` the total mass and ``L`` the standard CoM height (biped130 with
tol = 1e-9: 3.4e-8 kg·m and 2.3e-8 kg·m², which fixes the body pose to about
2e-8 m / rad; the legs' IK is itself exact to 1e-9 m / rad).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from gaitfix.errors import InputError
from gaitfix.pattern import GaitPattern
from gaitfix.robot.ik import LegIK
from gaitfix.robot.trajectory import joint_templates

UNKNOWNS = ("body_x", "body_y", "body_pitch", "body_roll", "body_z")
"""The pattern columns the compensation changes, in the order of the unknowns ``u``."""
MAX_ITERATIONS = 30
"""Newton steps per sample before giving up."""
FD_STEP = 1e-6
"""[m, rad] Forward-difference step of the Jacobian."""
CONTRACTION = 0.1
"""A step must shrink the residual at least this much, or the Jacobian is recomputed."""


@dataclass(frozen=True)
class KneeResult:
    """The knee-compensated pattern and diagnostics (plane arrays: column 0 sagittal, 1 lateral).

    Attributes:
        pattern: The input with ``body_x, body_y, body_pitch, body_roll, body_z`` replaced.
        translational: Eq. 15 residual ``E15 − K15`` [kg·m], shape (N, 2).
        rotational: Eq. 16 residual ``E16 − K16`` [kg·m²], shape (N, 2).
        vertical: Residual of the vertical equation ``m (c_z^c − z_body) − K`` [kg·m], shape (N,).
        iterations: Newton steps per sample, shape (N,).
        shift: Body correction in the heading frame [m], shape (N, 2).
        tilt: Body correction of the plane angles (Δpitch, −Δroll) [rad], shape (N, 2).
        lift: Body height correction [m], shape (N,).
        scale: ``(m L, m L²)``, the residual units the tolerance is relative to.
        tolerance: The relative tolerance used.
    """

    pattern: GaitPattern
    translational: np.ndarray
    rotational: np.ndarray
    vertical: np.ndarray
    iterations: np.ndarray
    shift: np.ndarray
    tilt: np.ndarray
    lift: np.ndarray
    scale: tuple[float, float]
    tolerance: float


def _rz(yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _line_angles(u: np.ndarray) -> np.ndarray:
    """Plane angles (pitch, −roll) [rad] of a downward line ``u`` (3,) in the heading frame."""
    return np.array([np.arctan2(-u[0], -u[2]), np.arctan2(-u[1], -u[2])])


@dataclass
class Sample:
    """One pattern sample as the equations need it (see :meth:`KneeModel.samples`)."""

    k: int
    t: float
    q: np.ndarray  # template configuration: non-leg joints set
    body: np.ndarray  # pattern's (x, y, z, roll, pitch, yaw)
    soles: dict  # side -> sole SE3 in the world
    c_t: np.ndarray  # telescopic thigh/shin CoMs (4, 3), order (left thigh, left shin, right thigh, right shin)
    theta_t: np.ndarray  # their plane angles (4, 2)


class KneeModel:
    """Constants of the telescopic and detailed models of ``robot`` and the equations (Eq. 15/16)."""

    def __init__(self, robot, source: str = "<pattern>"):
        from gaitfix.generate.walk import hip_centre

        self.robot, self.source, model = robot, source, robot.model
        self.data, standard = model.createData(), robot.standard
        self.iks = {side: LegIK(robot, side) for side in robot.legs}
        self.guess = {side: standard.q[leg.idx_q].copy() for side, leg in robot.legs.items()}
        data = model.createData()
        pin.forwardKinematics(model, data, standard.q)
        leg_bodies = {j for leg in robot.legs.values() for j in leg.joint_ids}
        groups, lines, self.links, self.subtrees, self.hip, self.ankle = [], [], [], [], {}, {}
        for side, leg in robot.legs.items():
            ids, kn = leg.joint_ids, leg.knee_index
            groups += [ids[:kn], ids[kn:-1]]
            self.links += [ids[kn - 1], ids[kn]]
            self.subtrees.append((ids[0], ids[kn], ids[-1]))
            hip = hip_centre(robot, leg, data)
            lines.append((hip, data.oMi[ids[-1]].translation - hip))
            self.hip[side] = hip - standard.body_position  # in the root frame: the standard body is upright
            self.ankle[side] = model.frames[leg.sole_frame].placement.inverse().translation  # in the sole frame
        groups.append([j for j in range(1, model.njoints) if j not in leg_bodies])
        inertias = [sum((data.oMi[j].act(model.inertias[j]) for j in g), pin.Inertia.Zero()) for g in groups]
        self.mass = np.array([i.mass for i in inertias])
        self.height = np.array([i.lever[2] for i in inertias])
        self.inertia = np.array([[i.inertia[1, 1], i.inertia[0, 0]] for i in inertias])
        self.rotation_std = [data.oMi[j].rotation.copy() for j in self.links]
        self.subtree_roots = [j for roots in self.subtrees for j in roots]
        self.fraction = [float((inertias[g].lever - hip) @ line / (line @ line))
                         for g, (hip, line) in zip(range(4), [lines[0], lines[0], lines[1], lines[1]])]
        self.line_std = np.array([_line_angles(line) for _, line in lines])
        self.length = float(standard.com[2])
        self.scale = (robot.mass * self.length, robot.mass * self.length**2)
        self.constant = np.zeros(5)
        rest = next(self.samples(_standing(robot)))
        self.constant = self.equations(rest, rest.body[[0, 1, 4, 3, 2]])

    def samples(self, pattern: GaitPattern):
        """Per sample of ``pattern``, a :class:`Sample`: its template configuration and telescopic model."""
        body = np.hstack([pattern.body_position, pattern.body_rpy])
        feet = {side: pattern.foot(side) for side in self.robot.legs}
        for k, q in enumerate(joint_templates(self.robot, pattern)):
            pose = pin.SE3(pin.rpy.rpyToMatrix(body[k, 3:]), body[k, :3])
            heading = _rz(body[k, 5]).T
            soles, c_t, theta_t = {}, [], []
            for i, (side, foot) in enumerate(feet.items()):
                soles[side] = pin.SE3(pin.rpy.rpyToMatrix(foot.rpy[k]), foot.position[k])
                hip, ankle = pose.act(self.hip[side]), soles[side].act(self.ankle[side])
                c_t += [hip + self.fraction[2 * i + d] * (ankle - hip) for d in (0, 1)]
                theta_t += [_line_angles(heading @ (ankle - hip)) - self.line_std[i]] * 2
            yield Sample(k, float(pattern.t[k]), q, body[k], soles, np.array(c_t), np.array(theta_t))

    def equations(self, s: Sample, u: np.ndarray) -> np.ndarray:
        """``[E15_sag, E15_lat, E16_sag, E16_lat, E15_z] − K`` [kg·m, kg·m²], the body at ``u = (x, y, pitch, roll, z)``."""
        robot, model, data = self.robot, self.robot.model, self.data
        rotation = pin.rpy.rpyToMatrix(u[3], u[2], s.body[5])
        body = pin.SE3(rotation, np.array([u[0], u[1], u[4]]))
        q = s.q.copy()
        q[:7] = pin.SE3ToXYZQUAT(body)
        for side, ik in self.iks.items():
            q[robot.legs[side].idx_q] = self._leg(s, side, body.actInv(s.soles[side]))
        pin.centerOfMass(model, data, q, True)
        # subtree CoMs come in each joint's frame (data.com[0]: the whole robot, in the world)
        moment = {j: data.mass[j] * data.oMi[j].act(data.com[j]) for j in self.subtree_roots}
        first = []  # m_i x_i^c per group, in the order of self.mass
        for hip, knee, last in self.subtrees:
            first += [moment[hip] - moment[knee], moment[knee] - moment[last]]
        first.append(data.mass[0] * data.com[0] - sum(moment[hip] for hip, _, _ in self.subtrees))
        first = np.array(first)
        upper_local = rotation.T @ (first[-1] / self.mass[-1] - body.translation)
        pattern_rotation = pin.rpy.rpyToMatrix(s.body[3:])
        c_t = np.vstack([s.c_t, s.body[:3] + pattern_rotation @ upper_local])
        heading = _rz(s.body[5]).T
        delta = ((first - self.mass[:, None] * c_t) @ heading.T)[:, :2]  # m_i (x_i^c − x_i^t), heading frame
        theta = []
        for j, r_std, theta_t in zip(self.links, self.rotation_std, s.theta_t):
            rpy = pin.rpy.matrixToRpy(heading @ data.oMi[j].rotation @ r_std.T)
            theta.append(np.array([rpy[1], -rpy[0]]) - theta_t)
        theta.append(np.array([u[2] - s.body[4], -(u[3] - s.body[3])]))
        e15 = delta.sum(axis=0)
        e16 = (self.height[:, None] * delta).sum(axis=0) + (self.inertia * np.array(theta)).sum(axis=0)
        e15z = robot.mass * (data.com[0][2] - s.body[2])  # the CoM height follows the pattern's body height
        return np.concatenate([e15, e16, [e15z]]) - self.constant

    def _leg(self, s: Sample, side: str, target: pin.SE3) -> np.ndarray:
        """Leg angles reaching ``target`` (sole in the body), warm-started; UnreachableError if none."""
        self.guess[side] = self.iks[side].solve_bent(target, self.guess[side], self.source, s.t, s.k + 1)
        return self.guess[side]

    def solve(self, s: Sample, u: np.ndarray, tolerance: float, jacobian=None):
        """Newton–Broyden iterations from ``u``; returns ``(u, residual [kg·m, kg·m²], steps, jacobian)``."""
        norm = np.array([self.scale[0]] * 2 + [self.scale[1]] * 2 + [self.scale[0]])
        r = self.equations(s, u) / norm
        steps, fresh = 0, False
        while np.max(np.abs(r)) > tolerance:
            if steps >= MAX_ITERATIONS:
                raise InputError(f"{self.source}: row {s.k + 1} (t={s.t:.6g} s): knee compensation did not converge "
                                 f"(relative residual {np.max(np.abs(r)):.3g} after {steps} Newton steps)")
            if jacobian is None:
                columns = [(self.equations(s, u + FD_STEP * e) / norm - r) / FD_STEP for e in np.eye(5)]
                jacobian = np.column_stack(columns)
                fresh = True
            step = -np.linalg.solve(jacobian, r)
            u = u + step
            r_new = self.equations(s, u) / norm
            if np.max(np.abs(r_new)) > CONTRACTION * np.max(np.abs(r)) and not fresh:
                jacobian = None
            else:  # Broyden's update: the secant condition J step = r_new − r
                jacobian = jacobian + np.outer(r_new - r - jacobian @ step, step) / (step @ step)
            r, steps, fresh = r_new, steps + 1, False
        return u, r * norm, steps, jacobian


def _standing(robot) -> GaitPattern:
    """Two samples of the standard posture as a pattern (for the constants K)."""
    from gaitfix.pattern import FOOT_PREFIX, REQUIRED_COLUMNS

    standard = robot.standard
    cols = {name: np.zeros(2) for name in REQUIRED_COLUMNS}
    cols["t"] = np.array([0.0, 1.0])
    for a, value in zip("xyz", standard.body_position):
        cols[f"body_{a}"] = np.full(2, value)
    for side, prefix in FOOT_PREFIX.items():
        for a, value in zip("xyz", standard.feet[side]):
            cols[f"{prefix}_{a}"] = np.full(2, value)
        cols[f"{prefix}_contact"] = np.ones(2)
    return GaitPattern.from_columns(cols, "standard posture")


def compensate_knee(robot, pattern: GaitPattern, tolerance: float = 1e-9) -> KneeResult:
    """The knee-compensated pattern (Takenaka 2009, Eq. 15/16; see the module docstring).

    Args:
        robot: The :class:`~gaitfix.robot.model.Robot`.
        pattern: The gait pattern (desired ZMP, feet and everything but the four body columns is kept).
        tolerance: Relative residual tolerance: Eq. 15 in units of ``m L`` [kg·m], Eq. 16 of ``m L²`` [kg·m²].

    Raises:
        UnreachableError: a sole is out of its leg's reach for a body pose tried, naming time and foot.
        InputError: Newton's method did not converge at a sample (naming its time).
    """
    knee = KneeModel(robot, pattern.source)
    n = len(pattern)
    solution, residual = np.empty((n, 5)), np.empty((n, 5))
    correction, iterations = np.zeros((n, 5)), np.zeros(n, dtype=int)  # (shift in the heading frame, tilt, lift)
    jacobian = None
    for s in knee.samples(pattern):
        k, rz = s.k, _rz(s.body[5])
        guess = 2 * correction[k - 1] - correction[k - 2] if k >= 2 else correction[max(k - 1, 0)]
        start = s.body[[0, 1, 4, 3, 2]] + np.array([*(rz[:2, :2] @ guess[:2]), guess[2], -guess[3], guess[4]])
        solution[k], residual[k], iterations[k], jacobian = knee.solve(s, start, tolerance, jacobian)
        delta = solution[k] - s.body[[0, 1, 4, 3, 2]]
        correction[k] = [*(rz[:2, :2].T @ delta[:2]), delta[2], -delta[3], delta[4]]
    out = pattern.with_columns(**{name: solution[:, i] for i, name in enumerate(UNKNOWNS)})
    return KneeResult(
        pattern=out,
        translational=residual[:, :2],
        rotational=residual[:, 2:4],
        vertical=residual[:, 4],
        iterations=iterations,
        shift=correction[:, :2],
        tilt=correction[:, 2:4],
        lift=correction[:, 4],
        scale=knee.scale,
        tolerance=tolerance,
    )
