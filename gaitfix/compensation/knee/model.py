"""The knee equations' models: telescopic and detailed, their constants, and the equations of many
samples (Takenaka 2009, Sec. V, Fig. 12, Eq. 15/16; the method: :mod:`gaitfix.compensation.knee.stage`).
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace

import numpy as np
import pinocchio as pin

from gaitfix.compensation.knee.jacobian import equations_jacobian
from gaitfix.compensation.knee.solve import solve_samples
from gaitfix.errors import ConfigError
from gaitfix.geometry.columns import times_columns
from gaitfix.geometry.lie import (
    log6_columns,
    matrix_rpy_columns,
    relative_columns,
    rpy_matrix,
    rpy_matrix_columns,
)
from gaitfix.kinematics.body_coordinates import KNEE_FROM_POSE, Pose
from gaitfix.kinematics.body_coordinates import KneeUnknown as Unknown
from gaitfix.kinematics.both_legs import legs_pose, legs_solve
from gaitfix.kinematics.ik import leg_ik, step_scale
from gaitfix.kinematics.leg_masses import leg_masses
from gaitfix.kinematics.leg_start import solve_legs_bent, standard_angles
from gaitfix.kinematics.standard_posture import standard_posture
from gaitfix.kinematics.trajectory import joint_templates
from gaitfix.kinematics.tree import apply, for_robot
from gaitfix.pattern.columns import FOOT_PREFIX, REQUIRED_COLUMNS
from gaitfix.pattern.contract import MAX_TIME_STEP
from gaitfix.pattern.gait_pattern import GaitPattern


def yaw_rotations(yaw: np.ndarray) -> np.ndarray:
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
            (:attr:`gaitfix.kinematics.leg_masses.StillBodies.upper`).
        leg_first: Side to the first moment of each leg joint's own bodies (with any branch hanging from
            it, held at the pattern's angles) about the joint origin, in the joint frame [kg·m], shape (3, 6, N)
            (:attr:`gaitfix.kinematics.leg_masses.StillBodies.first`).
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

    def derivative(self, where: np.ndarray | None = None
                   ) -> tuple[np.ndarray, dict, dict | None, np.ndarray | None]:
        """The Jacobian ``∂r/∂u`` of the samples ``where`` (mask or indices, k of them; all if None) by
        ``u = (x, y, pitch, roll, z)`` [kg, kg·m, kg·m², kg·m per rad], shape (k, 5, 5), the legs' angle
        rates ``∂q/∂u`` with the soles held [rad per m, rad per rad], side to (6, 5, k) (samples last),
        and with :attr:`errors` the legs' IK steps ``J_s⁻¹ e_s`` [rad] (side to (6, k)) and what they
        change the residual by, ``Σ_s (∂r/∂q_s) J_s⁻¹ e_s`` (k, 5) (else None, None)."""
        if where is None:
            return equations_jacobian(self.model, *self.parts, errors=self.errors)
        errors = None if self.errors is None else _columns(self.errors, where)
        return equations_jacobian(self.model, *_columns(self.parts[:-1], where), None, errors=errors)  # legs one by one


@dataclass(frozen=True)
class _Leg:
    """One leg's chain as the equations use it (its masses: :class:`~gaitfix.kinematics.leg_masses.LegMasses`).

    Attributes:
        knee: The knee's index in the chain.
        branches: Per chain joint, the other joints whose nearest chain ancestor it is
            (:attr:`LegMasses.branches <gaitfix.kinematics.leg_masses.LegMasses>` of the side, for inspection).
    """

    knee: int
    branches: tuple


class KneeModel:
    """Constants of the telescopic and detailed models of ``robot`` and the equations (Eq. 15/16)."""

    def __init__(self, robot):
        self.robot, model = robot, robot.model
        standard = standard_posture(robot)
        self.kinematics = for_robot(robot)
        if self.kinematics is None:
            raise ConfigError(f"robot {robot.name}: the knee compensation needs a free-flying root and 1-DoF "
                              "joints", str(robot.config.source), "robot.urdf")
        self.iks = {side: leg_ik(robot, side) for side in robot.legs}
        self.masses = masses = leg_masses(robot)
        self.guess = {side: standard_angles(robot, side, 1)[0] for side in robot.legs}
        data = model.createData()
        pin.forwardKinematics(model, data, standard.q)
        subtrees = {j: list(model.subtrees[j]) for j in range(1, model.njoints)}
        groups, lines, self.links, self.hip, self.ankle, self.legs = [], [], [], {}, {}, {}
        for side, leg in robot.legs.items():
            ids, kn = leg.joint_ids, leg.knee_index
            groups += [[j for j in subtrees[ids[0]] if j not in subtrees[ids[kn]]],
                       [j for j in subtrees[ids[kn]] if j not in subtrees[ids[-1]]]]
            self.links += [ids[kn - 1], ids[kn]]
            hip = standard.hip_in_body[side] + standard.body_position  # the standard body is upright
            lines.append((hip, data.oMi[ids[-1]].translation - hip))
            self.hip[side], self.ankle[side] = standard.hip_in_body[side], standard.ankle_in_sole[side]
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
        self.constant = self.equations(rest, rest.samples.body[0, KNEE_FROM_POSE])

    def batch(self, pattern: GaitPattern) -> Samples:
        """The samples of ``pattern``: the telescopic model, and the detailed model's bodies that do not
        move in the knee stage (upper body, branches of the legs) as first moments in their frames."""
        body = np.hstack([pattern.body_position, pattern.body_rpy])
        rotation, heading = rpy_matrix(pattern.body_rpy), np.swapaxes(yaw_rotations(body[:, Pose.YAW]), 1, 2)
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
                       jacobian: bool = False, solve: bool = True, step: bool = False) -> Evaluation:
        """:meth:`equations` of the samples ``rows`` (n,) of ``batch`` at unknowns ``u`` (n, 5), and with
        ``jacobian`` what its derivative needs (:class:`Evaluation`).

        ``guesses`` maps each side to the legs' starting angles (n, 6); they are replaced by the solutions.
        Without ``solve`` the legs are taken at ``guesses`` as they are (a step of Newton's method on the
        body and the legs together, :meth:`solve_many`), or with ``step`` moved by one Newton step of
        their IK first (``guesses`` then replaced by them): the residual is that of those legs, and the
        evaluation carries their sole pose errors (:attr:`Evaluation.errors`).
        Only the legs move in this stage: their joints' poses in the root frame give each group's first
        moment there (the upper body's and the branches' are :class:`Samples`' constants), and

            first moment of a group (world) = R Fᵇ + m p,     Fᵇ = Σ_j m_j o_j + R_j f_j  (root frame)

        with ``(R, p)`` the body pose, ``o_j, R_j`` the leg joints' poses in the root frame and ``f_j`` their
        bodies' first moments in their own frames. The Jacobian: :func:`~gaitfix.compensation.knee.jacobian.equations_jacobian`. (Inside, arrays
        carry the samples last.)

        Raises:
            UnreachableError: a sole is out of its leg's reach, naming its time and row.
        """
        body, at = batch.body[rows], u.T
        rotation = rpy_matrix_columns(np.stack([at[Unknown.ROLL], at[Unknown.PITCH], body[:, Pose.YAW]]))
        position = np.stack([at[Unknown.X], at[Unknown.Y], at[Unknown.Z]])
        poses, moments, first = {}, {}, []  # first: the groups' first moments in the root frame
        targets = {}  # side to the sole's pose in the root frame, samples last
        for side in self.legs:
            sole_rotation, sole_position = (a[..., rows] for a in batch.soles[side])
            targets[side] = relative_columns(rotation, position, sole_rotation, sole_position)
        if solve:
            guesses.update(self._legs(batch, rows, {side: (np.moveaxis(target[0], -1, 0), target[1].T, guesses[side])
                                                    for side, target in targets.items()}))
        elif step:
            start = legs_pose(self.robot, {side: np.ascontiguousarray(guesses[side].T) for side in self.legs})
            moves = legs_solve(self.robot, start, _sole_errors(start, targets))
            scale = step_scale(np.max([np.abs(move).max(axis=0) for move in moves.values()], axis=0))
            guesses.update({side: guesses[side] + (move * scale).T for side, move in moves.items()})
        legs = legs_pose(self.robot, {side: np.ascontiguousarray(guesses[side].T) for side in self.legs}, jacobian)
        errors = None if solve else _sole_errors(legs, targets)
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
        tilt = np.stack([at[Unknown.PITCH] - body[:, Pose.PITCH], -(at[Unknown.ROLL] - body[:, Pose.ROLL])])  # the root's
        theta = np.concatenate([np.stack([rpy[1], -rpy[0]]) - batch.theta_t[..., rows], tilt[:, None]], axis=1)
        total = batch.upper[:, rows] + sum(moments[side][:, 0] for side in self.legs)  # root frame
        total_mass = self.kinematics.total_mass
        e15 = delta.sum(axis=1)
        e16 = (self.height[:, None] * delta).sum(axis=1) + (self.inertia.T[:, :, None] * theta).sum(axis=1)
        e15z = self.robot.mass * ((rotation[2] * total).sum(axis=0) / total_mass + position[2] - body[:, Pose.Z])
        residual = np.concatenate([e15, e16, e15z[None]]).T - self.constant
        parts = (rotation, at, local, rpy, first, total, poses, moments, legs) if jacobian else None
        return Evaluation(residual, self, parts, errors)
    def _legs(self, batch: Samples, rows, targets: dict) -> dict:
        """Side to the leg angles (n, 6) reaching the sole poses in the body (``targets``: side to rotation
        (n, 3, 3), translation (n, 3) [m] and guess (n, 6)), a sample solved alone starting from its guess
        (:func:`~gaitfix.kinematics.leg_start.solve_legs_bent`); UnreachableError if none."""
        return solve_legs_bent(self.robot, targets, batch.source, batch.t[rows], batch.rows[rows], consecutive=False)

    def solve_many(self, batch: Samples, rows: np.ndarray, tolerance: float, legs: np.ndarray | None = None,
                   together: bool = True):
        """The samples ``rows`` (n,) of ``batch`` solved (:func:`~gaitfix.compensation.knee.solve.solve_samples`)."""
        return solve_samples(self, batch, rows, tolerance, legs, together)


def _sole_errors(legs, targets: dict) -> dict:
    """Side to the sole pose error ``log6(T_s(q)⁻¹ T*_s)`` [m, rad] (6, n) of the legs' poses ``legs``
    (:class:`~gaitfix.kinematics.both_legs.LegPoses`) against their ``targets`` (side to rotation (3, 3, n),
    translation (3, n) in the root frame), as the IK measures it."""
    return {side: log6_columns(*relative_columns(pose.frame_rotation, pose.frame_origin, *targets[side]))
            for side, pose in legs.sides.items()}


def _columns(value, where):
    """``value``'s samples ``where``: the last axis of its arrays, through tuples, dicts and the arrays of
    dataclasses (:class:`~gaitfix.kinematics.chain.ChainPose`)."""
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
    standard = standard_posture(robot)
    cols = {name: np.zeros(2) for name in REQUIRED_COLUMNS}
    cols["t"] = np.array([0.0, MAX_TIME_STEP])  # at rest: any valid step
    for a, value in zip("xyz", standard.body_position):
        cols[f"body_{a}"] = np.full(2, value)
    for side, prefix in FOOT_PREFIX.items():
        for a, value in zip("xyz", standard.feet[side]):
            cols[f"{prefix}_{a}"] = np.full(2, value)
        cols[f"{prefix}_contact"] = np.ones(2)
    return GaitPattern.from_columns(cols, "standard posture")
