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
by Newton's method, all samples together (each on its own, so a sample's result
does not depend on the others): started from the pattern's own pose, with a
forward-difference Jacobian (step 1e-6 m / rad) per sample, updated by Broyden's
rule ``J += (Δr − J Δu) Δuᵀ / |Δu|²`` and recomputed for the samples where a
step shrinks the residual less than tenfold; a sample within the tolerance takes
one more step (its residual, the one reported, is then far below it). Each
evaluation is both legs' IK (:meth:`~gaitfix.robot.ik.LegIK.solve_many`,
warm-started from the previous iterate's legs) and the links' CoMs
(:class:`~gaitfix.robot.batch_kinematics.BatchKinematics`): a group's first
moment is a difference of subtrees' (thigh = subtree(hip) − subtree(knee), …).

Convergence: ``|E15 − K15| ≤ tol · m L`` and ``|E16 − K16| ≤ tol · m L²`` per
plane, ``m`` the total mass and ``L`` the standard CoM height (biped130 with
tol = 1e-9: 3.4e-8 kg·m and 2.3e-8 kg·m², which fixes the body pose to about
2e-8 m / rad; the legs' IK is itself exact to 1e-9 m / rad).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from gaitfix.compensation.newton import NewtonSettings, solve_all
from gaitfix.errors import ConfigError, InputError
from gaitfix.pattern import GaitPattern
from gaitfix.robot.batch_kinematics import apply, for_robot, times
from gaitfix.robot.ik import LegIK
from gaitfix.robot.lie import matrix_quaternion, matrix_rpy, rpy_matrix
from gaitfix.robot.trajectory import joint_templates

UNKNOWNS = ("body_x", "body_y", "body_pitch", "body_roll", "body_z")
"""The pattern columns the compensation changes, in the order of the unknowns ``u``."""
MAX_ITERATIONS = 30
"""Newton steps per sample before giving up."""
FD_STEP = 1e-6
"""[m, rad] Forward-difference step of the Jacobian."""
CONTRACTION = 0.1
"""A step must shrink the residual at least this much, or the Jacobian is recomputed."""
CHUNK = 4096
"""Samples solved together at most (each on its own: the chunks only bound the memory)."""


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


def _rz(yaw: np.ndarray) -> np.ndarray:
    """``Rz(ψ)`` (N, 3, 3) of yaws (N,) [rad]."""
    zero = np.zeros(len(yaw))
    return rpy_matrix(np.stack([zero, zero, yaw], axis=1))


def _line_angles(u: np.ndarray) -> np.ndarray:
    """Plane angles (pitch, −roll) [rad], shape (…, 2), of downward lines ``u`` (…, 3) in the heading frame."""
    return np.stack([np.arctan2(-u[..., 0], -u[..., 2]), np.arctan2(-u[..., 1], -u[..., 2])], axis=-1)


@dataclass(frozen=True)
class Samples:
    """A pattern's samples as the equations need them (see :meth:`KneeModel.batch`), N samples.

    Attributes:
        t: Time [s], shape (N,).
        q: Template configurations (non-leg joints set), shape (N, nq).
        body: The pattern's body ``(x, y, z, roll, pitch, yaw)``, shape (N, 6).
        rotation: The pattern's body rotation, shape (N, 3, 3).
        heading: ``Rz(ψ)ᵀ`` of the pattern's yaw, shape (N, 3, 3).
        soles: Side to the sole's world rotation (N, 3, 3) and position (N, 3) [m].
        c_t: Telescopic thigh/shin CoMs [m], shape (N, 4, 3), order left thigh, left shin, right thigh, right shin.
        theta_t: Their plane angles [rad], shape (N, 4, 2).
        source: The pattern's source, for messages.
    """

    t: np.ndarray
    q: np.ndarray
    body: np.ndarray
    rotation: np.ndarray
    heading: np.ndarray
    soles: dict
    c_t: np.ndarray
    theta_t: np.ndarray
    source: str


@dataclass(frozen=True)
class Sample:
    """One sample ``k`` of :class:`Samples` (see :meth:`KneeModel.samples`)."""

    k: int
    t: float
    samples: Samples


class KneeModel:
    """Constants of the telescopic and detailed models of ``robot`` and the equations (Eq. 15/16)."""

    def __init__(self, robot, source: str = "<pattern>"):
        from gaitfix.generate.walk import hip_centre

        self.robot, self.source, model = robot, source, robot.model
        standard = robot.standard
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
        self.kinematics = for_robot(robot)
        if self.kinematics is None:
            raise ConfigError(f"robot {robot.name}: the knee compensation needs a free-flying root and 1-DoF "
                              "joints", str(robot.config.source), "robot.urdf")
        self.members = {j: list(model.subtrees[j]) for j in self.subtree_roots}
        rest = next(self.samples(_standing(robot)))
        self.constant = self.equations(rest, rest.samples.body[0, [0, 1, 4, 3, 2]])

    def batch(self, pattern: GaitPattern) -> Samples:
        """The samples of ``pattern``: template configurations and the telescopic model."""
        body = np.hstack([pattern.body_position, pattern.body_rpy])
        rotation, heading = rpy_matrix(pattern.body_rpy), np.swapaxes(_rz(body[:, 5]), 1, 2)
        soles, c_t, theta_t = {}, [], []
        for i, side in enumerate(self.robot.legs):
            foot = pattern.foot(side)
            soles[side] = (rpy_matrix(foot.rpy), foot.position)
            hip = body[:, :3] + rotation @ self.hip[side]
            ankle = foot.position + soles[side][0] @ self.ankle[side]
            c_t += [hip + self.fraction[2 * i + d] * (ankle - hip) for d in (0, 1)]
            theta_t += [_line_angles(apply(heading, ankle - hip)) - self.line_std[i]] * 2
        return Samples(pattern.t, joint_templates(self.robot, pattern), body, rotation, heading, soles,
                       np.stack(c_t, axis=1), np.stack(theta_t, axis=1), pattern.source)

    def samples(self, pattern: GaitPattern):
        """Per sample of ``pattern``, a :class:`Sample` (for :meth:`equations`)."""
        batch = self.batch(pattern)
        for k in range(len(pattern)):
            yield Sample(k, float(pattern.t[k]), batch)

    def equations(self, s: Sample, u: np.ndarray) -> np.ndarray:
        """``[E15_sag, E15_lat, E16_sag, E16_lat, E15_z] − K`` [kg·m, kg·m²], the body at ``u = (x, y, pitch, roll, z)``.

        One sample of :meth:`equations_many`, the legs' IK warm-started from the previous call's.
        """
        guesses = {side: guess[None] for side, guess in self.guess.items()}
        residual = self.equations_many(s.samples, np.array([s.k]), u[None], guesses)[0]
        self.guess = {side: guess[0] for side, guess in guesses.items()}
        return residual

    def equations_many(self, batch: Samples, rows: np.ndarray, u: np.ndarray, guesses: dict) -> np.ndarray:
        """:meth:`equations` of the samples ``rows`` (n,) of ``batch`` at unknowns ``u`` (n, 5), shape (n, 5).

        ``guesses`` maps each side to the legs' starting angles (n, 6); they are replaced by the solutions.

        Raises:
            UnreachableError: a sole is out of its leg's reach, naming its time and row.
        """
        robot, batch_kinematics = self.robot, self.kinematics
        body = batch.body[rows]
        rotation = rpy_matrix(np.stack([u[:, 3], u[:, 2], body[:, 5]], axis=1))
        position = np.stack([u[:, 0], u[:, 1], u[:, 4]], axis=1)
        transposed = np.swapaxes(rotation, 1, 2)
        q = batch.q[rows]
        q[:, :3], q[:, 3:7] = position, matrix_quaternion(rotation)
        for side in self.iks:
            sole_rotation, sole_position = (a[rows] for a in batch.soles[side])
            guesses[side] = self._legs(batch, rows, side, transposed @ sole_rotation,
                                       apply(transposed, sole_position - position), guesses[side])
            q[:, robot.legs[side].idx_q] = guesses[side]
        rotations, origins = batch_kinematics.placements(q)
        moments = [None] + [batch_kinematics.mass[j] * (origins[j] + times(rotations[j], batch_kinematics.lever[j]))
                            for j in range(1, batch_kinematics.njoints)]
        total = sum(moments[1:])
        subtree = {j: sum(moments[i] for i in self.members[j]) for j in self.subtree_roots}
        first = []  # m_i x_i^c per group, in the order of self.mass
        for hip, knee, last in self.subtrees:
            first += [subtree[hip] - subtree[knee], subtree[knee] - subtree[last]]
        first.append(total - sum(subtree[hip] for hip, _, _ in self.subtrees))
        first = np.stack(first, axis=1)
        upper_local = apply(transposed, first[:, -1] / self.mass[-1] - position)
        c_t = np.concatenate([batch.c_t[rows], (body[:, :3] + apply(batch.rotation[rows], upper_local))[:, None]],
                             axis=1)
        heading = batch.heading[rows]
        delta = np.einsum("nij,ngj->ngi", heading, first - self.mass[:, None] * c_t)[:, :, :2]  # heading frame
        theta = []
        for i, (j, r_std) in enumerate(zip(self.links, self.rotation_std)):
            rpy = matrix_rpy(heading @ rotations[j] @ r_std.T)
            theta.append(np.stack([rpy[:, 1], -rpy[:, 0]], axis=1) - batch.theta_t[rows, i])
        theta.append(np.stack([u[:, 2] - body[:, 4], -(u[:, 3] - body[:, 3])], axis=1))
        theta = np.stack(theta, axis=1)
        e15 = delta.sum(axis=1)
        e16 = (self.height[:, None] * delta).sum(axis=1) + (self.inertia * theta).sum(axis=1)
        e15z = robot.mass * (total[:, 2] / batch_kinematics.total_mass - body[:, 2])  # CoM height follows the body's
        return np.concatenate([e15, e16, e15z[:, None]], axis=1) - self.constant

    def _legs(self, batch: Samples, rows, side: str, rotation, translation, guess) -> np.ndarray:
        """Leg angles (n, 6) reaching the sole poses in the body, from ``guess``; UnreachableError if none."""
        ik, leg = self.iks[side], self.robot.legs[side]
        solution = ik.solve_many(rotation, translation, guess)
        angles = solution.angles
        bent = solution.angles[:, leg.knee_index] * self.robot.standard.knee_sign[side] >= 0.0
        for i in np.flatnonzero(~(solution.converged & bent)):  # alone, as the trajectory does
            k = int(rows[i])
            angles[i] = ik.solve_bent(pin.SE3(rotation[i], translation[i]), guess[i], batch.source,
                                      float(batch.t[k]), k + 1)
        return angles

    def solve_many(self, batch: Samples, rows: np.ndarray, tolerance: float, legs: np.ndarray | None = None):
        """The samples ``rows`` (n,) solved from the pattern's pose (module docstring); the legs' IK starts
        from ``legs`` (n, nq) if given (e.g. the pattern's joint trajectory), else from the standard posture.

        Returns ``(u (n, 5), residual (n, 5) [kg·m, kg·m²], steps (n,))``.

        Raises:
            InputError: a sample not within ``tolerance`` after :data:`MAX_ITERATIONS` steps (naming the first).
        """
        norm = np.array([self.scale[0]] * 2 + [self.scale[1]] * 2 + [self.scale[0]])
        guesses = {side: np.tile(self.robot.standard.q[leg.idx_q], (len(rows), 1)) if legs is None
                   else legs[:, leg.idx_q] for side, leg in self.robot.legs.items()}

        def residual(local: np.ndarray, at: np.ndarray, trial: bool) -> np.ndarray:
            start = {side: guess[local] for side, guess in guesses.items()}
            r = self.equations_many(batch, rows[local], at, start) / norm
            if not trial:  # the legs of the last iterate start the next one
                for side, legs_of_side in start.items():
                    guesses[side][local] = legs_of_side
            return r

        def stuck(i: int, r: np.ndarray, steps: int) -> None:
            k = int(rows[i])
            raise InputError(f"{batch.source}: row {k + 1} (t={batch.t[k]:.6g} s): knee compensation did not "
                             f"converge (relative residual {np.max(np.abs(r)):.3g} after {steps} Newton steps)")

        settings = NewtonSettings(tolerance, FD_STEP, CONTRACTION, MAX_ITERATIONS)
        u, r, steps = solve_all(residual, batch.body[rows][:, [0, 1, 4, 3, 2]], settings, stuck)
        return u, r * norm, steps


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


def compensate_knee(robot, pattern: GaitPattern, tolerance: float = 1e-9, legs: np.ndarray | None = None
                    ) -> KneeResult:
    """The knee-compensated pattern (Takenaka 2009, Eq. 15/16; see the module docstring).

    Args:
        robot: The :class:`~gaitfix.robot.model.Robot`.
        pattern: The gait pattern (desired ZMP, feet and everything but the four body columns is kept).
        tolerance: Relative residual tolerance: Eq. 15 in units of ``m L`` [kg·m], Eq. 16 of ``m L²`` [kg·m²].
        legs: Configurations (N, nq) to start the legs' IK from (the pattern's joint trajectory, if known).

    Raises:
        UnreachableError: a sole is out of its leg's reach for a body pose tried, naming time and foot.
        InputError: Newton's method did not converge at a sample (naming its time).
    """
    knee = KneeModel(robot, pattern.source)
    batch = knee.batch(pattern)
    parts = [knee.solve_many(batch, rows, tolerance, None if legs is None else legs[rows])
             for rows in np.array_split(np.arange(len(pattern)), -(-len(pattern) // CHUNK))]  # samples apart
    solution, residual, iterations = (np.concatenate(arrays) for arrays in zip(*parts))
    rz = _rz(batch.body[:, 5])
    delta = solution - batch.body[:, [0, 1, 4, 3, 2]]
    shift = np.einsum("nji,nj->ni", rz[:, :2, :2], delta[:, :2])  # into the heading frame
    correction = np.concatenate([shift, delta[:, 2:3], -delta[:, 3:4], delta[:, 4:5]], axis=1)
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
