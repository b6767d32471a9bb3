"""Leg inverse kinematics: the six leg joints that put a sole frame on its target.

For one leg with joint angles ``θ`` (6,) and the sole frame pose relative
to the root link ``T(θ)``, find ``θ`` with ``T(θ) = T*``. Newton's method on
the pose error expressed in the sole frame,

    e = log6(T(θ)⁻¹ T*),        J(θ) Δθ = e,        θ ← θ + Δθ,

where ``J`` is the sole frame's 6×6 Jacobian in its own (LOCAL) frame
restricted to the leg's joints. Near the solution ``log6`` is linear, so
the iteration converges quadratically; warm-started from the previous
sample it needs one or two steps. The axes of the joints may be anything.
:meth:`LegIK.solve_many` takes the same steps for N targets at once, samples
last (:meth:`~gaitfix.kinematics.chain.ChainKinematics.pose`,
:func:`~gaitfix.geometry.lie.log6_columns`, :func:`~gaitfix.numerics.batch_solve.solve`
in the pivot order of a bent-knee posture's Jacobian).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import pinocchio as pin

from gaitfix.geometry.lie import log6_columns, relative_columns
from gaitfix.kinematics.chain import ChainKinematics
from gaitfix.kinematics.tree import UnsupportedModel, for_robot
from gaitfix.numerics import batch_solve
from gaitfix.numerics.chunks import chunks
from gaitfix.timing import timed

TOLERANCE = 1e-9
"""[m, rad] Largest component of the pose error at convergence."""
MAX_ITERATIONS = 60
MAX_STEP = 0.5
"""[rad] A Newton step moving a leg joint more than this is scaled down (:func:`step_scale`)."""
CHUNK = 8192
"""Targets solved together by :meth:`LegIK.solve_many` at most: bounds a pass's per-joint temporaries (3, 3, N)."""
KNEE_GUESS = 0.6
"""[rad] Magnitude of the knee bend used to start from a non-singular posture."""


@dataclass(frozen=True)
class LegSolution:
    """Result of one leg's IK.

    Attributes:
        angles: Leg joint angles [rad], shape (6,).
        residual: Largest component of the final pose error [m, rad].
        iterations: Newton steps taken.
    """

    angles: np.ndarray
    residual: float
    iterations: int

    @property
    def converged(self) -> bool:
        return self.residual <= TOLERANCE


@dataclass(frozen=True)
class LegSolutions:
    """Result of :meth:`LegIK.solve_many` for N targets.

    Attributes:
        angles: Leg joint angles [rad], shape (N, 6).
        residual: Largest component of each final pose error [m, rad], shape (N,).
        iterations: Newton steps taken per target, shape (N,).
    """

    angles: np.ndarray
    residual: np.ndarray
    iterations: np.ndarray

    @property
    def converged(self) -> np.ndarray:
        """Per target, whether the residual is within :data:`TOLERANCE`, shape (N,)."""
        return self.residual <= TOLERANCE

    def rows(self, start: int, stop: int) -> "LegSolutions":
        """The targets ``start … stop − 1``."""
        return LegSolutions(self.angles[start:stop], self.residual[start:stop], self.iterations[start:stop])

    @staticmethod
    def joined(parts: list) -> "LegSolutions":
        """The solutions of consecutive target blocks as one (the one block itself if there is one)."""
        if len(parts) == 1:
            return parts[0]
        return LegSolutions(*(np.concatenate([getattr(p, f) for p in parts]) for f in ("angles", "residual", "iterations")))


class LegIK:
    """Newton IK for one leg of a robot, with the root link at the origin.

    Args:
        robot: The :class:`~gaitfix.model.robot.Robot`.
        side: ``"left"`` or ``"right"``.
    """

    def __init__(self, robot, side: str):
        self.robot = robot
        self.leg = robot.legs[side]
        self.model = robot.model
        self.data = robot.model.createData()
        self.q = robot.nominal_q.copy()
        self.q[:7] = (0, 0, 0, 0, 0, 0, 1)
        self._chain, self._order = None, None

    def solve(self, target_in_body: pin.SE3, guess: np.ndarray) -> LegSolution:
        """Leg angles putting the sole frame at ``target_in_body`` (pose in the root frame).

        Args:
            target_in_body: Desired sole frame pose relative to the root link.
            guess: Starting leg angles [rad], shape (6,).
        """
        leg, model, data, q = self.leg, self.model, self.data, self.q
        q[leg.idx_q] = guess
        for iteration in range(MAX_ITERATIONS + 1):
            pin.forwardKinematics(model, data, q)
            sole = pin.updateFramePlacement(model, data, leg.sole_frame)
            error = pin.log6(sole.actInv(target_in_body)).vector
            residual = float(abs(error).max())
            if residual <= TOLERANCE or iteration == MAX_ITERATIONS:
                break
            pin.computeJointJacobians(model, data, q)
            jacobian = pin.getFrameJacobian(model, data, leg.sole_frame, pin.LOCAL)[:, leg.idx_v]
            try:
                step = np.linalg.solve(jacobian, error)
            except np.linalg.LinAlgError:  # singular (a straight knee): least squares
                step = np.linalg.lstsq(jacobian, error, rcond=1e-10)[0]
            q[leg.idx_q] += _limit_step(step)
        return LegSolution(q[leg.idx_q].copy(), residual, iteration)

    @timed("ik")
    def solve_many(self, rotation: np.ndarray, translation: np.ndarray, guess: np.ndarray,
                   polish: bool = True) -> LegSolutions:
        """:meth:`solve` for N targets at once (the same Newton iteration, batched in numpy).

        With ``polish``, a target that has converged takes one more Newton step (its residual,
        at most :data:`TOLERANCE`, becomes its square: the angles are exact to rounding, and do
        not depend on the guess); ``residual`` is the one before that step.

        Args:
            rotation: Target sole rotations relative to the root link, shape (N, 3, 3).
            translation: Target sole positions relative to the root link [m], shape (N, 3).
            guess: Starting leg angles [rad], shape (N, 6).

        Raises:
            UnsupportedModel: the model is not one :mod:`gaitfix.kinematics.tree` handles.
        """
        chain, pivots = self.chain(), self.pivots
        return LegSolutions.joined([newton_many(chain, pivots, rotation[rows], translation[rows], guess[rows], polish)
                                    for rows in chunks(len(guess), CHUNK)])

    @property
    def pivots(self) -> np.ndarray:
        """Pivot order (6,) of the sole Jacobian for :func:`~gaitfix.numerics.batch_solve.solve` (UnsupportedModel
        if the model has no batched kinematics)."""
        self.chain()
        return self._order

    def chain(self):
        """The leg's :class:`~gaitfix.kinematics.chain.ChainKinematics` (UnsupportedModel if none)."""
        if self._chain is None:

            batch = for_robot(self.robot)
            if batch is None:
                raise UnsupportedModel(f"robot {self.robot.name}: no batched kinematics")
            self._chain = ChainKinematics(batch, self.leg.joint_ids, self.leg.sole_frame, self.robot.nominal_q)
            bent = knee_bent_guess(self.robot, self.leg.side)[:, None]  # a non-singular posture
            self._order = batch_solve.pivot_order(self._chain.pose(bent).jacobian[:, :, 0])
        return self._chain

    def reach(self, target_in_body: pin.SE3) -> tuple[float, float]:
        """How far [m] the ankle target lies beyond the straight leg's hip–ankle distance (≤ 0: within reach),
        and that distance [m]."""
        leg, model, data = self.leg, self.model, self.data
        q = self.robot.nominal_q.copy()
        q[:7] = (0, 0, 0, 0, 0, 0, 1)
        pin.forwardKinematics(model, data, q)
        sole = pin.updateFramePlacement(model, data, leg.sole_frame)
        hip = data.oMi[leg.joint_ids[0]].translation
        ankle = data.oMi[leg.joint_ids[-1]].translation
        ankle_in_sole = sole.actInv(ankle)
        target_ankle = target_in_body.act(ankle_in_sole)
        length = float(np.linalg.norm(ankle - hip))
        return float(np.linalg.norm(target_ankle - hip)) - length, length


def newton_many(chain, order: np.ndarray, rotation: np.ndarray, translation: np.ndarray, guess: np.ndarray,
                polish: bool = True, chains: np.ndarray | None = None) -> LegSolutions:
    """The Newton iteration of :meth:`LegIK.solve_many` on ``chain`` (a leg's, or a stack of legs' with
    each target's leg in ``chains`` (N,), :func:`~gaitfix.kinematics.both_legs.solve_legs`), pivots in
    ``order``; arguments as there."""
    n = len(guess)
    target_rotation = np.ascontiguousarray(np.moveaxis(rotation, 0, -1))  # samples last (3, 3, N)
    target_translation = np.ascontiguousarray(translation.T)
    angles = np.array(guess, dtype=float).T.copy()  # (6, N)
    residual, iterations = np.full(n, np.inf), np.zeros(n, dtype=int)
    active = np.arange(n)
    for iteration in range(MAX_ITERATIONS + 1):
        every = len(active) == n
        pose = chain.pose(angles if every else angles[:, active], rotations=(),
                          chains=chains if every or chains is None else chains[active])
        target = ((target_rotation, target_translation) if every
                  else (target_rotation[:, :, active], target_translation[:, active]))
        error = log6_columns(*relative_columns(pose.frame_rotation, pose.frame_origin, *target))
        residual[active] = np.abs(error).max(axis=0)
        iterations[active] = iteration
        going = residual[active] > TOLERANCE
        if iteration == MAX_ITERATIONS:
            break
        jacobian = pose.jacobian
        if not polish:
            active, jacobian, error = active[going], jacobian[:, :, going], error[:, going]
        step = _limit_steps(batch_solve.solve(jacobian, error, order))
        if len(active) == n:
            angles += step
        else:
            angles[:, active] += step
        active = active[going] if polish else active
        if not len(active):
            break
    return LegSolutions(angles.T.copy(), residual, iterations)


@lru_cache(maxsize=16)
def leg_ik(robot, side: str) -> LegIK:
    """The (cached) :class:`LegIK` of a robot's leg: its chain kinematics and pivot order are built once, not
    per call."""
    return LegIK(robot, side)


def step_scale(largest: np.ndarray, max_step: float = MAX_STEP) -> np.ndarray:
    """The factor (shape of ``largest``) scaling Newton steps whose largest joint motion is ``largest`` [rad]
    so that no joint moves more than ``max_step`` at once: 1 within it, else ``max_step / largest``."""
    return np.where(largest <= max_step, 1.0, max_step / np.maximum(largest, max_step))


def _limit_step(step: np.ndarray, max_step: float = MAX_STEP) -> np.ndarray:
    """Scale a Newton step so no joint moves more than ``max_step`` [rad] at once."""
    return step * step_scale(float(abs(step).max()), max_step)


def _limit_steps(steps: np.ndarray, max_step: float = MAX_STEP) -> np.ndarray:
    """:func:`_limit_step` of each column of ``steps`` (6, N)."""
    return steps * step_scale(np.abs(steps).max(axis=0), max_step)


def knee_bent_guess(robot, side: str) -> np.ndarray:
    """Leg angles [rad] with only the knee bent, to the side that bends it naturally.

    The side comes from the knee's joint limits when they allow only one
    sign; otherwise it is the sign that moves the ankle backward (−x) in
    the root frame, as a knee that points forward does.
    """
    leg, model = robot.legs[side], robot.model
    knee_id = leg.joint_ids[leg.knee_index]
    lower = model.lowerPositionLimit[model.idx_qs[knee_id]]
    upper = model.upperPositionLimit[model.idx_qs[knee_id]]
    if lower >= -1e-6 and upper > lower:
        sign = 1.0
    elif upper <= 1e-6 and upper > lower:
        sign = -1.0
    else:
        ankle_x = []
        for s in (1.0, -1.0):
            q = robot.nominal_q.copy()
            q[leg.idx_q[leg.knee_index]] = s * KNEE_GUESS
            ankle_x.append(robot.sole_in_body(q, side).translation[0])
        sign = 1.0 if ankle_x[0] < ankle_x[1] else -1.0
    guess = np.zeros(6)
    guess[leg.knee_index] = sign * KNEE_GUESS
    return guess
