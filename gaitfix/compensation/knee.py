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
(:func:`gaitfix.robot.model.hip_centre`, carried by the body) and the ankle
``A`` (last leg joint's origin, carried by the sole); the thigh and shin CoMs
at ``H + s_i (A − H)``, ``s_i`` the fraction at which the detailed group's CoM
projects onto ``HA`` at the standard posture; ``θ^t`` the angle of ``HA`` in the
heading frame, ``atan2(−u_x, −u_z)`` / ``atan2(−u_y, −u_z)`` of ``u = A − H``,
relative to the standard posture.

``K15, K16`` are both sides evaluated at the standard posture (non-zero: the
detailed CoMs lie off the hip–ankle lines), so the standard posture is its own
solution. Per sample the five equations are solved for ``(x, y, pitch, roll, z)``
by Newton's method (:mod:`gaitfix.compensation.newton`), all samples together
(each on its own, so a sample's result does not depend on the others), started
from the pattern's own pose; a sample within the tolerance takes one more step
(its residual, the one reported, is then at rounding). The first two evaluations
solve both legs' IK (:func:`~gaitfix.robot.both_legs.solve_legs`, the second
warm-started from the first's legs moved by their linearisation); after them each
step moves the body and the legs together, the legs by their linearised IK step
(:meth:`KneeModel.solve_many`), so that an evaluation is one pass over the legs'
joint poses in the root frame (:meth:`~gaitfix.robot.batch_kinematics.ChainKinematics.pose`)
and one solve.
The first moments come from :mod:`gaitfix.robot.leg_masses`: those of the bodies
that do not move in this stage (upper body, anything hanging from a leg joint
other than the next one) once per sample (:meth:`~gaitfix.robot.leg_masses.LegMasses.still_bodies`),
what each leg joint carries per evaluation (:meth:`~gaitfix.robot.leg_masses.LegMasses.carried`).
A group's first moment is a difference of what leg joints carry (thigh = hip's
− knee's, …). The Jacobian is analytic (:meth:`KneeModel._jacobian`): with the
soles held, a body motion moves the legs by the inverse of their sole Jacobians,
and the groups' first moments (:meth:`~gaitfix.robot.leg_masses.LegMasses.rates`)
and the links' angles follow from the joints' axes (``tests/test_knee.py``
checks it against finite differences).

Convergence: ``|E15 − K15| ≤ tol · m L`` and ``|E16 − K16| ≤ tol · m L²`` per
plane, ``m`` the total mass and ``L`` the standard CoM height (biped130 with
tol = 1e-9: 3.4e-8 kg·m and 2.3e-8 kg·m², which fixes the body pose to about
2e-8 m / rad; the legs' IK is itself exact to 1e-9 m / rad).
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, replace
from functools import lru_cache

import numpy as np
import pinocchio as pin

from gaitfix.compensation.newton import NewtonSettings, solve_all
from gaitfix.errors import ConfigError, InputError
from gaitfix.pattern import GaitPattern
from gaitfix.robot.batch_kinematics import apply, for_robot
from gaitfix.robot.columns import cross_columns, times_columns, transposed_times
from gaitfix.robot.both_legs import LegPoses, legs_pose, legs_solve, solve_legs
from gaitfix.robot.ik import knee_bent_as_standard, leg_ik
from gaitfix.robot.leg_masses import leg_masses
from gaitfix.robot.lie import (
    log6_columns,
    matrix_rpy_columns,
    relative_columns,
    rpy_matrix,
    rpy_matrix_columns,
)
from gaitfix.robot.model import hip_centre
from gaitfix.robot.trajectory import joint_templates

UNKNOWNS = ("body_x", "body_y", "body_pitch", "body_roll", "body_z")
"""The pattern columns the compensation changes, in the order of the unknowns ``u``."""
MAX_ITERATIONS = 30
"""Newton steps per sample before giving up."""
SOLVED_FIRST = 2
"""Evaluations of :meth:`KneeModel.solve_many` that solve the legs' IK before it moves body and legs together
(the first step moves the body by centimetres: the legs' linearised step would cost a Newton step more)."""
ON_SOLES = 1e-12
"""[m, rad] How close to their soles the legs moved with the body must end (else solved again): the
solution's legs are then the pattern's joint trajectory, as the IK's polished solution would be."""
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
        legs: Per side the leg angles (N, 6) at the solution, their soles within :data:`ON_SOLES` of the
            pattern's (its joint trajectory's legs).
        tolerance: The relative tolerance used.
        held: The solution's first-order rates ``∂(z, q_left, q_right)/∂(x, y, roll, pitch)`` of the body
            with the soles and the detailed model's CoM height held, shape (13, 4, N), legs in
            ``robot.legs`` order (a start for the CoM height hold of the next stage,
            :attr:`~gaitfix.compensation.apply.HeightHold.rates`); from the last Jacobian evaluated.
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
    legs: dict = field(default_factory=dict, repr=False)
    held: np.ndarray | None = field(default=None, repr=False)


def _rz(yaw: np.ndarray) -> np.ndarray:
    """``Rz(ψ)`` (N, 3, 3) of yaws (N,) [rad]."""
    zero = np.zeros(len(yaw))
    return rpy_matrix(np.stack([zero, zero, yaw], axis=1))


def _line_angles(u: np.ndarray) -> np.ndarray:
    """Plane angles (pitch, −roll) [rad], shape (…, 2), of downward lines ``u`` (…, 3) in the heading frame."""
    return np.stack([np.arctan2(-u[..., 0], -u[..., 2]), np.arctan2(-u[..., 1], -u[..., 2])], axis=-1)


@dataclass(frozen=True)
class Samples:
    """A pattern's samples as the equations need them (see :meth:`KneeModel.batch`), N samples; the
    arrays of vectors and rotations carry the samples last (components first).

    Attributes:
        t: Time [s], shape (N,).
        body: The pattern's body ``(x, y, z, roll, pitch, yaw)``, shape (N, 6).
        heading: ``Rz(ψ)ᵀ`` of the pattern's yaw, shape (3, 3, N).
        soles: Side to the sole's world rotation (3, 3, N) and position (3, N) [m].
        c_t: Telescopic group CoMs [m], shape (3, 5, N), in the order of :attr:`KneeModel.mass` (left
            thigh, left shin, right thigh, right shin, upper body).
        theta_t: The thighs' and shins' plane angles [rad], shape (2, 4, N).
        upper: The upper body's first moment in the root frame (about the root origin) [kg·m], shape (3, N)
            (:attr:`gaitfix.robot.leg_masses.StillBodies.upper`).
        leg_first: Side to the first moment of each leg joint's own bodies (with any branch hanging from
            it, held at the pattern's angles) about the joint origin, in the joint frame [kg·m], shape (3, 6, N)
            (:attr:`gaitfix.robot.leg_masses.StillBodies.first`).
        source: The pattern's source, for messages.
        rows: The samples' 1-based rows in ``source`` (:meth:`GaitPattern.row`), shape (N,), for messages.
    """

    t: np.ndarray
    body: np.ndarray
    heading: np.ndarray
    soles: dict
    c_t: np.ndarray
    theta_t: np.ndarray
    upper: np.ndarray
    leg_first: dict
    source: str
    rows: np.ndarray


@dataclass(frozen=True)
class Sample:
    """One sample ``k`` of :class:`Samples` (see :meth:`KneeModel.samples`)."""

    k: int
    t: float
    samples: Samples


@dataclass(frozen=True)
class Evaluation:
    """:meth:`KneeModel.equations_many` of n samples: the residual, and what its derivative needs.

    Attributes:
        residual: ``[E15_sag, E15_lat, E16_sag, E16_lat, E15_z] − K`` [kg·m, kg·m²], shape (n, 5).
        model: The :class:`KneeModel`.
        parts: The evaluation's intermediates (samples last), for :meth:`derivative`; None if the
            evaluation was made without the Jacobian's parts.
        errors: Side to the legs' sole pose errors ``e_s = log6(T_s(q)⁻¹ T*_s)`` [m, rad] (6, n) where the
            legs were taken as given (not solved), else None.
    """

    residual: np.ndarray
    model: object
    parts: tuple | None
    errors: dict | None = None

    def derivative(self, where: np.ndarray | None = None) -> tuple[np.ndarray, dict, np.ndarray | None]:
        """The Jacobian ``∂r/∂u`` of the samples ``where`` (mask or indices, k of them; all if None) by
        ``u = (x, y, pitch, roll, z)`` [kg, kg·m, kg·m², kg·m per rad], shape (k, 5, 5), the legs' angle
        rates ``∂q/∂u`` with the soles held [rad per m, rad per rad], side to (6, 5, k) (samples last),
        and with :attr:`errors` the legs' IK steps ``J_s⁻¹ e_s`` [rad] (side to (6, k)) and what they
        change the residual by, ``Σ_s (∂r/∂q_s) J_s⁻¹ e_s`` (k, 5) (else None, None)."""
        if where is None:
            return self.model._jacobian(*self.parts, errors=self.errors)
        errors = None if self.errors is None else _columns(self.errors, where)
        return self.model._jacobian(*_columns(self.parts[:-1], where), None, errors=errors)  # legs one by one


@dataclass(frozen=True)
class _Leg:
    """One leg's chain as the equations use it (its masses: :class:`~gaitfix.robot.leg_masses.LegMasses`).

    Attributes:
        knee: The knee's index in the chain.
        branches: Per chain joint, the other joints whose nearest chain ancestor it is
            (:attr:`LegMasses.branches <gaitfix.robot.leg_masses.LegMasses>` of the side, for inspection).
    """

    knee: int
    branches: tuple


class KneeModel:
    """Constants of the telescopic and detailed models of ``robot`` and the equations (Eq. 15/16)."""

    def __init__(self, robot):
        self.robot, model = robot, robot.model
        standard = robot.standard
        self.kinematics = for_robot(robot)
        if self.kinematics is None:
            raise ConfigError(f"robot {robot.name}: the knee compensation needs a free-flying root and 1-DoF "
                              "joints", str(robot.config.source), "robot.urdf")
        self.iks = {side: leg_ik(robot, side) for side in robot.legs}
        self.masses = masses = leg_masses(robot)
        self.guess = {side: standard.q[leg.idx_q].copy() for side, leg in robot.legs.items()}
        data = model.createData()
        pin.forwardKinematics(model, data, standard.q)
        subtrees = {j: list(model.subtrees[j]) for j in range(1, model.njoints)}
        groups, lines, self.links, self.hip, self.ankle, self.legs = [], [], [], {}, {}, {}
        for side, leg in robot.legs.items():
            ids, kn = leg.joint_ids, leg.knee_index
            groups += [[j for j in subtrees[ids[0]] if j not in subtrees[ids[kn]]],
                       [j for j in subtrees[ids[kn]] if j not in subtrees[ids[-1]]]]
            self.links += [ids[kn - 1], ids[kn]]
            hip = hip_centre(robot, leg, data)
            lines.append((hip, data.oMi[ids[-1]].translation - hip))
            self.hip[side] = hip - standard.body_position  # in the root frame: the standard body is upright
            self.ankle[side] = model.frames[leg.sole_frame].placement.inverse().translation  # in the sole frame
            self.legs[side] = _Leg(kn, masses.branches[side])
        groups.append(masses.still)  # the upper body
        inertias = [sum((data.oMi[j].act(model.inertias[j]) for j in g), pin.Inertia.Zero()) for g in groups]
        self.mass = np.array([i.mass for i in inertias])
        self.height = np.array([i.lever[2] for i in inertias])
        self.inertia = np.array([[i.inertia[1, 1], i.inertia[0, 0]] for i in inertias])
        self.rotation_std = np.array([data.oMi[j].rotation for j in self.links])
        self.fraction = [float((inertias[g].lever - hip) @ line / (line @ line))
                         for g, (hip, line) in zip(range(4), [lines[0], lines[0], lines[1], lines[1]])]
        self.line_std = np.array([_line_angles(line) for _, line in lines])
        self.length = float(standard.com[2])
        self.scale = (robot.mass * self.length, robot.mass * self.length**2)
        self.constant = np.zeros(5)
        rest = next(self.samples(_standing(robot)))
        self.constant = self.equations(rest, rest.samples.body[0, [0, 1, 4, 3, 2]])

    def batch(self, pattern: GaitPattern) -> Samples:
        """The samples of ``pattern``: the telescopic model, and the detailed model's bodies that do not
        move in the knee stage (upper body, branches of the legs) as first moments in their frames."""
        body = np.hstack([pattern.body_position, pattern.body_rpy])
        rotation, heading = rpy_matrix(pattern.body_rpy), np.swapaxes(_rz(body[:, 5]), 1, 2)
        still = self.masses.still_bodies(joint_templates(self.robot, pattern))
        upper, leg_first = still.upper, still.first
        soles, c_t, theta_t = {}, [], []
        for i, side in enumerate(self.robot.legs):
            foot = pattern.foot(side)
            sole_rotation = rpy_matrix(foot.rpy)
            soles[side] = (np.ascontiguousarray(np.moveaxis(sole_rotation, 0, -1)), np.ascontiguousarray(foot.position.T))
            hip = body[:, :3] + rotation @ self.hip[side]
            ankle = foot.position + sole_rotation @ self.ankle[side]
            c_t += [hip + self.fraction[2 * i + d] * (ankle - hip) for d in (0, 1)]
            theta_t += [_line_angles(apply(heading, ankle - hip)) - self.line_std[i]] * 2
        c_t.append(body[:, :3] + apply(rotation, upper.T / self.mass[-1]))  # the upper body rides on the body
        return Samples(pattern.t, body, np.ascontiguousarray(np.moveaxis(heading, 0, -1)), soles,
                       np.ascontiguousarray(np.stack(c_t).transpose(2, 0, 1)),
                       np.ascontiguousarray(np.stack(theta_t).transpose(2, 0, 1)), upper, leg_first, pattern.source,
                       pattern.row_numbers())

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
        residual = self.equations_many(s.samples, np.array([s.k]), u[None], guesses).residual[0]
        self.guess = {side: guess[0] for side, guess in guesses.items()}
        return residual

    def equations_many(self, batch: Samples, rows: np.ndarray, u: np.ndarray, guesses: dict,
                       jacobian: bool = False, solve: bool = True) -> Evaluation:
        """:meth:`equations` of the samples ``rows`` (n,) of ``batch`` at unknowns ``u`` (n, 5), and with
        ``jacobian`` what its derivative needs (:class:`Evaluation`).

        ``guesses`` maps each side to the legs' starting angles (n, 6); they are replaced by the solutions.
        Without ``solve`` the legs are taken at ``guesses`` as they are (a step of Newton's method on the
        body and the legs together, :meth:`solve_many`): the residual is that of those legs, and the
        evaluation carries their sole pose errors (:attr:`Evaluation.errors`).
        Only the legs move in this stage: their joints' poses in the root frame give each group's first
        moment there (the upper body's and the branches' are :class:`Samples`' constants), and

            first moment of a group (world) = R Fᵇ + m p,     Fᵇ = Σ_j m_j o_j + R_j f_j  (root frame)

        with ``(R, p)`` the body pose, ``o_j, R_j`` the leg joints' poses in the root frame and ``f_j`` their
        bodies' first moments in their own frames. The Jacobian: see :meth:`_jacobian`. (Inside, arrays
        carry the samples last.)

        Raises:
            UnreachableError: a sole is out of its leg's reach, naming its time and row.
        """
        body, at = batch.body[rows], u.T
        rotation = rpy_matrix_columns(np.stack([at[3], at[2], body[:, 5]]))
        position = np.stack([at[0], at[1], at[4]])
        poses, moments, first = {}, {}, []  # first: the groups' first moments in the root frame
        targets = {}  # side to the sole's pose in the root frame, samples last
        for side in self.legs:
            sole_rotation, sole_position = (a[..., rows] for a in batch.soles[side])
            targets[side] = relative_columns(rotation, position, sole_rotation, sole_position)
        if solve:
            guesses.update(self._legs(batch, rows, {side: (np.moveaxis(target[0], -1, 0), target[1].T, guesses[side])
                                                    for side, target in targets.items()}))
        legs = legs_pose(self.robot, {side: np.ascontiguousarray(guesses[side].T) for side in self.legs}, jacobian)
        errors = None if solve else {
            side: log6_columns(*relative_columns(pose.frame_rotation, pose.frame_origin, *targets[side]))
            for side, pose in legs.sides.items()}
        for side, leg in self.legs.items():
            pose = poses[side] = legs.sides[side]  # every rotation kept
            carried = moments[side] = self.masses.carried(side, pose, batch.leg_first[side][..., rows])  # F_k
            first += [carried[:, 0] - carried[:, leg.knee], carried[:, leg.knee] - carried[:, -1]]
        first.append(batch.upper[:, rows])
        first = np.stack(first, axis=1)  # (3, 5, n)
        mass = self.mass[:, None]
        world = times_columns(rotation, first) + mass * position[:, None]
        heading = batch.heading[..., rows]
        local = times_columns(heading, rotation)  # the heading frame's axes from the root frame's
        delta = times_columns(heading, world - mass * batch.c_t[..., rows])[:2]  # (2, 5, n)
        links = times_columns(local, np.concatenate([poses[side].rotations[:, :, leg.knee - 1:leg.knee + 1]
                                                     for side, leg in self.legs.items()], axis=2))
        standard = self.rotation_std  # M = H R R_link R_stdᵀ, (3, 3, 4, n)
        links = sum(links[:, c, None] * standard[:, :, c].T[None, :, :, None] for c in range(3))
        rpy = matrix_rpy_columns(links)  # (3, 4, n)
        theta = np.concatenate([np.stack([rpy[1], -rpy[0]]) - batch.theta_t[..., rows],
                                np.stack([at[2] - body[:, 4], -(at[3] - body[:, 3])])[:, None]], axis=1)
        total = batch.upper[:, rows] + sum(moments[side][:, 0] for side in self.legs)  # root frame
        total_mass = self.kinematics.total_mass
        e15 = delta.sum(axis=1)
        e16 = (self.height[:, None] * delta).sum(axis=1) + (self.inertia.T[:, :, None] * theta).sum(axis=1)
        e15z = self.robot.mass * ((rotation[2] * total).sum(axis=0) / total_mass + position[2] - body[:, 2])
        residual = np.concatenate([e15, e16, e15z[None]]).T - self.constant
        parts = (rotation, at, local, rpy, first, total, poses, moments, legs) if jacobian else None
        return Evaluation(residual, self, parts, errors)

    def _jacobian(self, rotation, at, local, rpy, first, total, poses, moments, legs, errors: dict | None = None
                  ) -> tuple[np.ndarray, dict, dict | None, np.ndarray | None]:
        """The Jacobian of :meth:`equations_many`, analytic (the arguments are its intermediates, samples last),
        and with the legs' sole pose ``errors`` (side to (6, n)) their IK steps and the residual's change by
        them (:meth:`Evaluation.derivative`): the errors ride along as one more right-hand side of the legs'
        solve, ``J_s⁻¹ [T_s | e_s]``, and the change is ``Σ_s L_s J_s⁻¹ e_s``.

        A body motion (``δp``, ``δω`` in the root frame; per unknown: the rows of ``R`` for x, y, z,
        ``Rxᵀ e_y`` for pitch, ``e_x`` for roll) with the soles held moves each leg's sole target in the
        root frame by the twist ``−(δp + δω × p_s, δω)``, so its joints by ``δq = J⁻¹ T``, ``J`` the sole's
        LOCAL Jacobian and ``T`` that twist in the sole frame. A group's first moment (root frame) changes by

            m δp + δω × Fᵇ + Σ_k δq_k a_k × (F_k^in − M_k^in o_k)

        where joint k (axis ``a_k`` through ``o_k``) turns the part of the group it carries (first moment
        ``F^in``, mass ``M^in``; a prismatic joint shifts it by ``M^in a_k``); a link's rotation by
        ``δω + Σ_{k ≤ link} a_k δq_k``, whose plane angles (pitch, −roll) change at the rates of its
        roll-pitch-yaw ``(r, p, y)`` under a rotation ``w`` (heading frame): ``ṗ = −s_y w_x + c_y w_y``,
        ``ṙ = (c_y w_x + s_y w_y) / c_p``. So each leg adds ``L δq``, ``L`` (5, 6) the five equations'
        rates by its joints' angles.
        """
        n, mass, ratio = at.shape[1], self.mass, self.robot.mass / self.kinematics.total_mass
        spin = np.zeros((3, 2, n))  # δω of the unknowns pitch, roll (root frame)
        spin[1, 0], spin[2, 0], spin[0, 1] = np.cos(at[3]), -np.sin(at[3]), 1.0
        jacobian = np.zeros((5, 5, n))
        # the body moving rigidly: δp moves a first moment by m δp (world: H e_u in the heading frame)
        shifted = (0, 1, 4)
        heading = times_columns(local, rotation.transpose(1, 0, 2))  # H = (H R) Rᵀ
        jacobian[0:2, shifted] = mass.sum() * heading[:2]
        jacobian[2:4, shifted] = (self.height @ mass) * heading[:2]
        jacobian[4, 4] = ratio * self.kinematics.total_mass
        jacobian[0:2, 2:4] = times_columns(local, cross_columns(spin, first.sum(axis=1)[:, None]))[:2]
        jacobian[2:4, 2:4] = times_columns(local, cross_columns(spin, (self.height[:, None] * first).sum(axis=1)[:, None]))[:2]
        jacobian[4, 2:4] = ratio * (rotation[2, :, None] * cross_columns(spin, total[:, None])).sum(axis=0)
        # the links' plane-angle rates as row vectors (heading frame), weighted by their inertias
        sy, cy = np.sin(rpy[2]), np.cos(rpy[2])
        rows = np.stack([self.inertia[:4, 0, None] * (-sy * local[0, :, None] + cy * local[1, :, None]),
                         -self.inertia[:4, 1, None] * (cy * local[0, :, None] + sy * local[1, :, None]) / np.cos(rpy[1])],
                        axis=1)  # (3, 2, 4, n): component (root frame), plane, link
        jacobian[2:4, 2:4] += (rows.sum(axis=2)[:, :, None] * spin[:, None]).sum(axis=0)
        jacobian[2, 2] += self.inertia[4, 0]  # the upper body turns with the body
        jacobian[3, 3] -= self.inertia[4, 1]
        twists = {}
        for side, pose in poses.items():
            twist = twists[side] = np.zeros((6, 5, n))  # the sole target's motion in the sole frame, per unknown
            twist[:3, shifted] = -times_columns(rotation, pose.frame_rotation).transpose(1, 0, 2)  # −(R R_s)ᵀ e_u
            twist[:3, 2:4] = -transposed_times(pose.frame_rotation, cross_columns(spin, pose.frame_origin[:, None]))
            twist[3:, 2:4] = -transposed_times(pose.frame_rotation, spin)
            if errors is not None:
                twist = twists[side] = np.concatenate([twist, errors[side][:, None]], axis=1)
        solved = legs_solve(self.robot, legs if legs is not None else LegPoses(poses, None), twists)  # (6, 5|6, n)
        rates = {side: x[:, :5] for side, x in solved.items()}
        steps = None if errors is None else {side: x[:, 5] for side, x in solved.items()}
        change = None if errors is None else np.zeros((5, n))
        for i, (side, leg) in enumerate(self.legs.items()):
            pose, carried, dq = poses[side], moments[side], rates[side]
            hip, knee, foot = (self.masses.rates(side, pose, carried, of) for of in (0, leg.knee, carried.shape[1] - 1))
            height_thigh, height_shin = self.height[2 * i], self.height[2 * i + 1]
            weighted = height_thigh * (hip - knee) + height_shin * (knee - foot)
            axes = pose.axes * self.masses.revolute[side][:, None]  # (3, 6, n)
            turns = np.zeros((2, axes.shape[1], n))  # the thigh turns with the joints before the knee, the shin also with it
            thigh, shin = rows[:, :, 2 * i], rows[:, :, 2 * i + 1]
            turns[:, :leg.knee] = ((thigh + shin)[:, :, None] * axes[:, None, :leg.knee]).sum(axis=0)
            turns[:, leg.knee] = (shin * axes[:, None, leg.knee]).sum(axis=0)
            functional = np.concatenate([times_columns(local, hip - foot)[:2],
                                         times_columns(local, weighted)[:2] + turns,
                                         ratio * (rotation[2, :, None] * hip).sum(axis=0)[None]])  # L (5, 6, n)
            jacobian += np.einsum("akn,kun->aun", functional, dq)
            if steps is not None:
                change += np.einsum("akn,kn->an", functional, steps[side])
        return jacobian.transpose(2, 0, 1), rates, steps, None if change is None else change.T

    def _legs(self, batch: Samples, rows, targets: dict) -> dict:
        """Side to the leg angles (n, 6) reaching the sole poses in the body (``targets``: side to rotation
        (n, 3, 3), translation (n, 3) [m] and guess (n, 6), :func:`~gaitfix.robot.both_legs.solve_legs`);
        UnreachableError if none."""
        out = {}
        for side, solution in solve_legs(self.robot, targets).items():
            (rotation, translation, guess), ik = targets[side], self.iks[side]
            angles = solution.angles
            bent = knee_bent_as_standard(self.robot, side, angles)
            for i in np.flatnonzero(~(solution.converged & bent)):  # alone, as the trajectory does
                k = int(rows[i])
                angles[i] = ik.solve_bent(pin.SE3(rotation[i], translation[i]), guess[i], batch.source,
                                          float(batch.t[k]), int(batch.rows[k]))
            out[side] = angles
        return out

    def solve_many(self, batch: Samples, rows: np.ndarray, tolerance: float, legs: np.ndarray | None = None,
                   together: bool = True):
        """The samples ``rows`` (n,) solved from the pattern's pose (module docstring); the legs' IK starts
        from ``legs`` (n, nq) if given (e.g. the pattern's joint trajectory), else from the standard posture.

        ``together``: the first :data:`SOLVED_FIRST` evaluations solve the legs' IK; after them each Newton
        step moves the body and the legs together, ``δq_s = J_s⁻¹ (e_s + T_s δu)`` with the sole pose
        error ``e_s`` at the current legs and ``δu`` from the residual those legs give corrected by
        their step, ``r + Σ_s (∂r/∂q_s) J_s⁻¹ e_s`` (Newton's method on the body and both legs, the legs
        eliminated: one chain pass and one solve per step, no inner IK). A sample within the tolerance
        takes one more step, after which its legs must be on their soles within :data:`ON_SOLES`.
        Otherwise (and for a sample whose knee ends bent the other way) every evaluation solves the
        legs' IK, started from the previous iterate's legs moved by their linearisation, ``q + (∂q/∂u) Δu``.

        Returns ``(u (n, 5), residual (n, 5) [kg·m, kg·m²], steps (n,), legs, held)``, ``legs`` per side
        the angles (n, 6) at ``u``, their soles within :data:`ON_SOLES` of the pattern's, and ``held``
        their rates with the CoM height held (:attr:`KneeResult.held`, (13, 4, n)).

        Raises:
            InputError: a sample not within ``tolerance`` after :data:`MAX_ITERATIONS` steps (naming the first).
        """
        norm = np.array([self.scale[0]] * 2 + [self.scale[1]] * 2 + [self.scale[0]])
        guesses = {side: np.tile(self.robot.standard.q[leg.idx_q], (len(rows), 1)) if legs is None
                   else legs[:, leg.idx_q] for side, leg in self.robot.legs.items()}
        rates = {side: np.zeros((6, 5, len(rows))) for side in guesses}
        moves = {side: np.zeros((6, len(rows))) for side in guesses}  # the legs' IK steps J⁻¹ e
        last = batch.body[rows][:, [0, 1, 4, 3, 2]]
        solved = np.zeros(len(rows), dtype=int)  # evaluations that solved the legs' IK, per sample
        off = np.zeros(len(rows), dtype=bool)  # legs off their soles after the last step (solved again)
        jacobians = np.zeros((len(rows), 5, 5))  # the last ∂r/∂u of each sample

        def evaluate(local: np.ndarray, at: np.ndarray, threshold: float | None):
            step = (at - last[local]).T
            start = {side: guess[local] + (moves[side][:, local] + (rates[side][..., local] * step).sum(axis=1)).T
                     for side, guess in guesses.items()}
            solve = not (together and (solved[local] >= SOLVED_FIRST).all())
            evaluation = self.equations_many(batch, rows[local], at, start, threshold is not None, solve)
            last[local] = at
            solved[local] += solve
            for side, legs_of_side in start.items():
                guesses[side][local], moves[side][:, local] = legs_of_side, 0.0  # the moves are taken
            r = evaluation.residual / norm
            if threshold is None:  # the final one: legs moved with the body must be on their soles to rounding
                if evaluation.errors is not None:
                    off[local] = np.max([np.abs(e).max(axis=0) for e in evaluation.errors.values()], axis=0) > ON_SOLES
                return r, None
            if together:  # every Jacobian: the step needs the legs' IK steps and their change of r
                jacobian, leg_rates, leg_moves, change = evaluation.derivative()
                jacobians[local] = jacobian
                if leg_moves is not None:
                    r = r + change / norm
                for side in guesses:
                    rates[side][..., local] = leg_rates[side]
                    if leg_moves is not None:
                        moves[side][:, local] = leg_moves[side]
                return r, jacobian / norm[:, None]
            jacobian, wanted = np.zeros((len(local), 5, 5)), np.abs(r).max(axis=1) > threshold
            if wanted.any():
                jacobian[wanted], leg_rates, _, _ = evaluation.derivative(None if wanted.all() else wanted)
                jacobians[local[wanted]] = jacobian[wanted]
                for side, rate in leg_rates.items():
                    rates[side][..., local[wanted]] = rate
            return r, jacobian / norm[:, None]

        def stuck(i: int, r: np.ndarray, steps: int) -> None:
            k = int(rows[i])
            raise InputError(f"{batch.source}: row {batch.rows[k]} (t={batch.t[k]:.6g} s): knee compensation did not "
                             f"converge (relative residual {np.max(np.abs(r)):.3g} after {steps} Newton steps)")

        u, r, steps = solve_all(evaluate, last.copy(), NewtonSettings(tolerance, MAX_ITERATIONS), stuck)
        step = (u - last).T
        predicted = {side: guess + (moves[side] + (rates[side] * step).sum(axis=1)).T for side, guess in guesses.items()}
        if together:  # legs off their soles or a knee bent the other way: solved with the legs' IK every time
            bent = np.logical_and.reduce([knee_bent_as_standard(self.robot, side, q) for side, q in predicted.items()])
            if off.any() or not bent.all():
                again = np.flatnonzero(off | ~bent)
                redone = self.solve_many(batch, rows[again], tolerance, None if legs is None else legs[again], False)
                u[again], r[again], steps[again] = redone[0], redone[1] / norm, redone[2]
                for side, q in predicted.items():
                    q[again] = redone[3][side]
                held = _held(jacobians, rates)
                held[..., again] = redone[4]
                return u, r * norm, steps, predicted, held
        return u, r * norm, steps, predicted, _held(jacobians, rates)


def _held(jacobian: np.ndarray, rates: dict) -> np.ndarray:
    """:attr:`KneeResult.held` (13, 4, n) from the Jacobians ``∂r/∂u`` (n, 5, 5) and the legs' rates ``∂q/∂u``
    (side to (6, 5, n)), ``u = (x, y, pitch, roll, z)``: the vertical equation's row is ``m ∂c_z/∂u``, so
    holding the CoM height takes ``δz = −Σ_d (∂c_z/∂u_d) δu_d / (∂c_z/∂z)`` and moves the legs by
    ``∂q/∂u_d + (∂q/∂z) ∂z/∂u_d`` (``d`` = x, y, roll, pitch; samples without a Jacobian: zero)."""
    directions = [0, 1, 3, 2]  # x, y, roll, pitch of u
    vertical = jacobian[:, 4]
    slope = np.where(vertical[:, 4] != 0.0, vertical[:, 4], np.inf)
    z = -vertical[:, directions].T / slope  # (4, n)
    legs = [rate[:, directions] + rate[:, 4:5] * z[None] for rate in rates.values()]
    return np.concatenate([z[None]] + legs)


def _columns(value, where):
    """``value``'s samples ``where``: the last axis of its arrays, through tuples, dicts and the arrays of
    dataclasses (:class:`~gaitfix.robot.batch_kinematics.ChainPose`)."""
    if isinstance(value, np.ndarray):
        return value[..., where]
    if isinstance(value, tuple):
        return tuple(_columns(v, where) for v in value)
    if isinstance(value, dict):
        return {k: _columns(v, where) for k, v in value.items()}
    return replace(value, **{f.name: getattr(value, f.name)[..., where] for f in fields(value)
                             if isinstance(getattr(value, f.name), np.ndarray)})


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


@lru_cache(maxsize=8)
def knee_model(robot) -> KneeModel:
    """The (cached) :class:`KneeModel` of a robot: ~10 ms to build, and a long pattern's windows each
    compensate their knees."""
    return KneeModel(robot)


def compensate_knee(robot, pattern: GaitPattern, tolerance: float = 1e-9, legs: np.ndarray | None = None
                    ) -> KneeResult:
    """The knee-compensated pattern (Takenaka 2009, Eq. 15/16; see the module docstring).

    Args:
        robot: The :class:`~gaitfix.robot.model.Robot`.
        pattern: The gait pattern (desired ZMP, feet and everything but the four body columns is kept).
        tolerance: Relative residual tolerance: Eq. 15 in units of ``m L`` [kg·m], Eq. 16 of ``m L²`` [kg·m²].
        legs: Configurations (N, nq) to start the legs' IK from (the pattern's joint trajectory, if known).

    Samples repeating the one before (:meth:`~gaitfix.pattern.GaitPattern.distinct`, ``legs`` included)
    are solved once (the rest after a padded pattern: a quarter of the samples).

    Raises:
        UnreachableError: a sole is out of its leg's reach for a body pose tried, naming time and foot.
        InputError: Newton's method did not converge at a sample (naming its time).
    """
    first, inverse = pattern.distinct() if legs is None else pattern.distinct(legs)
    if len(first) < len(pattern):  # a sample repeating the one before has its solution (a padded end's rest)
        solved = compensate_knee(robot, pattern.take(first), tolerance, None if legs is None else legs[first])
        body = {name: solved.pattern.columns[name][inverse] for name in UNKNOWNS}
        per_sample = {f.name: getattr(solved, f.name)[inverse] for f in fields(solved)
                      if isinstance(getattr(solved, f.name), np.ndarray) and f.name != "held"}
        return replace(solved, pattern=pattern.replaced(**body), **per_sample, held=solved.held[..., inverse],
                       legs={side: angles[inverse] for side, angles in solved.legs.items()})
    knee = knee_model(robot)
    batch = knee.batch(pattern)
    parts = [knee.solve_many(batch, rows, tolerance, None if legs is None else legs[rows])
             for rows in np.array_split(np.arange(len(pattern)), -(-len(pattern) // CHUNK))]  # samples apart
    solution, residual, iterations = (np.concatenate(arrays) for arrays in list(zip(*parts))[:3])
    predicted = {side: np.concatenate([part[3][side] for part in parts]) for side in robot.legs}
    held = np.concatenate([part[4] for part in parts], axis=-1)
    rz = _rz(batch.body[:, 5])
    delta = solution - batch.body[:, [0, 1, 4, 3, 2]]
    shift = np.einsum("nji,nj->ni", rz[:, :2, :2], delta[:, :2])  # into the heading frame
    correction = np.concatenate([shift, delta[:, 2:3], -delta[:, 3:4], delta[:, 4:5]], axis=1)
    out = pattern.replaced(**{name: solution[:, i] for i, name in enumerate(UNKNOWNS)})  # computed: no checks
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
        legs=predicted,
        held=held,
    )
