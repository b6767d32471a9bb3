"""Body height and legs that put the soles on their targets and the CoM at a height, solved together.

Per sample the body's x, y, roll, pitch and yaw are given, and the soles' world poses; the
unknowns are the body height ``z`` and both legs' angles ``q_s`` (6 each), the equations

    e_s = log6(T_s(q_s)⁻¹ T*_s(z)) = 0        each sole on its target (as :class:`~gaitfix.kinematics.ik.LegIK`),
    h   = c_z(q, z) − c* = 0                  the detailed model's CoM at the height ``c*`` [m],

with ``T*_s(z)`` the sole's target in the root frame — rotation ``Rᵀ R_s*``, translation
``Rᵀ (f_s − p) = t_s − n z``, ``n = Rᵀ e_z`` the world's vertical in the root frame — and
``c_z = z + n · F(q) / m`` (:mod:`gaitfix.kinematics.leg_masses`). Newton's method on all 13 together,
each iteration one chain pass (pose, LOCAL Jacobian ``J_s``, first moments) for both legs where
they stack (:mod:`gaitfix.kinematics.both_legs`), else one per leg. Linearised,

    J_s δq_s = e_s + τ_s δz,        τ_s = (−R_sᵀ n, 0)  the target's motion per unit z, sole frame,
    h + δz + Σ_s g_s · δq_s = 0,    g_s = n · ∂F/∂q_s / m,

so ``δq_s = a_s + b_s δz`` with ``J_s [a_s b_s] = [e_s τ_s]`` (:func:`~gaitfix.numerics.batch_solve.solve`)
and ``δz = −(h + Σ_s g_s · a_s) / (1 + Σ_s g_s · b_s)``: quadratic convergence. A sample within
the tolerance (every ``|e_s|`` and ``|h|`` ≤ ``tol``) takes one more step, which squares its
residual (the solution is exact to rounding, whatever the start), and stops on its own: a
sample's result does not depend on the other samples (products term by term, no BLAS).

With ``rates``, each sample's solution also comes with its derivatives by the body's world
``x, y`` and its ``roll, pitch`` (:data:`DIRECTIONS`), for a next solve to start from the solution
moved by them (a body moved by δu then starts within O(δu²)). A body motion ``(δp, δω)`` (root
frame: the rows of ``R`` for x, y; ``e_x`` for roll, ``Rx(roll)ᵀ e_y`` for pitch) with the soles
held moves a target by the twist ``−(R_sᵀ (δp + δω × t_s), R_sᵀ δω)`` and the CoM height by
``d = n · (δω × F) / m``; the solution moves by ``δq_s = x_s + b_s δz``, ``J_s x_s`` = the twist,
``δz = −(d + Σ_s g_s · x_s) / (1 + Σ_s g_s · b_s)``. The twists ride along with ``[e_s τ_s]`` in the
step's solve (``J_s [a_s b_s x_s]``, the same solve per column) at an iteration where most samples
stop (those going on overwrite theirs later); where only a few stop, theirs are solved on their own.
A sample's rates are those of its last step's point.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gaitfix.geometry.columns import cross_columns, dot, transposed_times
from gaitfix.geometry.lie import log6_columns, relative_columns, rpy_matrix_columns
from gaitfix.kinematics.body_coordinates import HeldDirection, columns
from gaitfix.kinematics.both_legs import legs_pose, legs_solve
from gaitfix.kinematics.ik import TOLERANCE, step_scale
from gaitfix.kinematics.leg_masses import leg_masses
from gaitfix.numerics.chunks import chunks
from gaitfix.timing import timed

DIRECTIONS = columns(HeldDirection)
"""The body coordinates :attr:`HeldPose.rates` are derivatives by, in order (:class:`HeldDirection`)."""
MAX_ITERATIONS = 30
"""Newton steps per sample before it counts as not converged."""
CHUNK = 8192
"""Samples solved together at most: bounds a pass's per-joint temporaries (3, 3, 6, N) per leg."""


@dataclass(frozen=True)
class HeldPose:
    """Result of :func:`hold_height` for N samples.

    Attributes:
        z: Body height [m], shape (N,).
        legs: Side to the leg's joint angles [rad], shape (N, 6).
        residual: Largest of the soles' pose errors [m, rad] and the CoM height error [m] before the
            last step, shape (N,).
        iterations: Newton steps before the last one, shape (N,).
        rates: ``∂(z, q_left, q_right)/∂u`` of ``u`` = :data:`DIRECTIONS` [m or rad per m or rad],
            shape (13, 4, N) (samples last, legs in ``robot.legs`` order), or None if not asked for.
    """

    z: np.ndarray
    legs: dict
    residual: np.ndarray
    iterations: np.ndarray
    rates: np.ndarray | None

    def converged(self, tolerance: float = TOLERANCE) -> np.ndarray:
        """Per sample, whether the residual is within ``tolerance``, shape (N,)."""
        return self.residual <= tolerance


@timed("ik")
def hold_height(robot, position: np.ndarray, rpy: np.ndarray, soles: dict, templates: np.ndarray,
                target: np.ndarray, legs: dict, tolerance: float = TOLERANCE, rates: bool = False) -> HeldPose:
    """Body heights and legs (module docstring) for N samples.

    Args:
        robot: The :class:`~gaitfix.model.robot.Robot` (its model batched: else UnsupportedModel).
        position: Body positions [m] (N, 3); their z is where each sample's height starts.
        rpy: Body roll, pitch, yaw [rad] (N, 3).
        soles: Side to the sole's world position [m] (N, 3) and roll-pitch-yaw [rad] (N, 3).
        templates: Configurations (N, nq) giving the non-leg joints.
        target: CoM height to reach [m] (N,).
        legs: Side to the leg angles to start from [rad] (N, 6).
        tolerance: Largest pose error [m, rad] and height error [m] at convergence.
        rates: Also compute :attr:`HeldPose.rates`.

    Raises:
        UnsupportedModel: the model is not one :mod:`gaitfix.kinematics.tree` handles.
    """
    parts = [_Solver(robot, position[rows], rpy[rows], {s: (p[rows], r[rows]) for s, (p, r) in soles.items()},
                     templates[rows], target[rows], tolerance).solve({s: q[rows] for s, q in legs.items()}, rates)
             for rows in chunks(len(target), CHUNK)]
    if len(parts) == 1:
        return parts[0]
    return HeldPose(np.concatenate([p.z for p in parts]),
                    {s: np.concatenate([p.legs[s] for p in parts]) for s in legs},
                    np.concatenate([p.residual for p in parts]), np.concatenate([p.iterations for p in parts]),
                    np.concatenate([p.rates for p in parts], axis=-1) if rates else None)


def _every(a: np.ndarray) -> np.ndarray:
    """The selection of all samples."""
    return a


class _Solver:
    """:func:`hold_height` of one chunk: the samples' constants, samples last."""

    def __init__(self, robot, position, rpy, soles, templates, target, tolerance):
        self.robot, self.tolerance = robot, tolerance
        self.masses = leg_masses(robot)
        rotation = rpy_matrix_columns(np.ascontiguousarray(rpy.T))  # (3, 3, N)
        self.spin = self._spin(rpy[:, 0])  # the body's angular velocity per unit roll and pitch (3, 2, N)
        self.normal = np.ascontiguousarray(rotation[2])  # Rᵀ e_z, (3, N)
        self.rows = np.ascontiguousarray(rotation[[2, 0, 1]].swapaxes(0, 1))  # Rᵀ e_z, Rᵀ e_x, Rᵀ e_y (3, 3, N)
        level = np.array(position.T, order="C")  # a copy: its z is cleared
        level[2] = 0.0
        self.targets = {}
        for side, (sole_position, sole_rpy) in soles.items():
            sole_rotation = rpy_matrix_columns(np.ascontiguousarray(sole_rpy.T))
            self.targets[side] = relative_columns(rotation, level, sole_rotation, np.ascontiguousarray(sole_position.T))
        still = self.masses.still_bodies(templates)
        self.upper, self.first = still.upper, still.first
        self.start = np.array(position[:, 2], dtype=float)
        self.target = np.asarray(target, dtype=float)

    def solve(self, legs: dict, rates: bool) -> HeldPose:
        n, sides = len(self.target), tuple(self.robot.legs)
        z = self.start.copy()
        angles = {side: np.array(legs[side], dtype=float).T.copy() for side in sides}  # (6, N)
        residual, iterations = np.full(n, np.inf), np.zeros(n, dtype=int)
        out_rates = np.zeros((1 + 6 * len(sides), len(DIRECTIONS), n)) if rates else None
        active = np.arange(n)
        for iteration in range(MAX_ITERATIONS + 1):
            every = len(active) == n
            pick = _every if every else (lambda a, rows=active: a[..., rows])
            at = self._evaluate(pick, {side: pick(angles[side]) for side in sides}, pick(z))
            residual[active], iterations[active] = at.residual, iteration
            going = at.residual > self.tolerance
            if iteration == MAX_ITERATIONS:
                break
            done = ~going
            fold = rates and 2 * np.count_nonzero(done) >= len(done)  # most stop: the rates ride along
            steps, dz, slopes, moves = self._step(at, fold)
            if fold:  # at every sample of ``at``: those that go on overwrite theirs later
                out_rates[..., active] = self._rates(at, slopes, moves)
            elif rates and done.any():  # a few: a solve of their own
                out_rates[..., active[done]] = self._rates_at(at, slopes, done)
            if every:
                z += dz
                for side in sides:
                    angles[side] += steps[side]
            else:
                z[active] += dz
                for side in sides:
                    angles[side][:, active] += steps[side]
            active = active[going]
            if not len(active):
                break
        return HeldPose(z, {side: angles[side].T.copy() for side in sides}, residual, iterations, out_rates)

    def _evaluate(self, pick, angles: dict, z: np.ndarray) -> _Point:
        """Poses, errors, height error and their rates at the samples ``pick`` selects."""
        normal, masses = pick(self.normal), self.masses
        moment = pick(self.upper).copy()  # F, root frame
        legs, worst = {}, None
        poses = legs_pose(self.robot, angles)  # both legs in one pass where they stack
        for side, pose in poses.sides.items():
            rotation, level = self.targets[side]
            error = log6_columns(*relative_columns(pose.frame_rotation, pose.frame_origin, pick(rotation),
                                                   pick(level) - normal * z))
            carried = masses.carried(side, pose, pick(self.first[side]))
            moment += carried[:, 0]
            gradient = dot(normal[:, None], masses.rates(side, pose, carried)) / masses.total_mass
            largest = np.abs(error).max(axis=0)
            worst = largest if worst is None else np.maximum(worst, largest)
            legs[side] = error, gradient
        height = z + dot(normal, moment) / masses.total_mass
        height -= pick(self.target)
        return _Point(legs, moment, normal, height, np.maximum(worst, np.abs(height)), pick, poses)

    def _step(self, at: _Point, rates: bool = False) -> tuple[dict, np.ndarray, tuple, dict | None]:
        """The Newton step ``(δq_s (6, n) per side, δz (n,))`` at ``at``, scaled to
        :data:`~gaitfix.kinematics.ik.MAX_STEP`, the slopes ``(b_s (6, n) per side, 1 + Σ_s g_s · b_s (n,))``
        and, with ``rates``, side to ``x_s`` (6, 4, n) of ``J_s x_s`` = the twists of :data:`DIRECTIONS`
        (:meth:`_twists`, extra right-hand sides of the same solve; else None), for :meth:`_rates`."""
        n = len(at.height)
        numerator, denominator, rhs = at.height.copy(), np.ones(n), {}
        for side, (error, _) in at.legs.items():
            rhs[side] = np.empty((6, 2 + rates * len(DIRECTIONS), n))  # [e, τ, twists]
            rhs[side][:, 0] = error
        self._twists(at, {side: b[:, 1:] for side, b in rhs.items()})
        solved = legs_solve(self.robot, at.poses, rhs)
        for side, (_, gradient) in at.legs.items():
            x = solved[side]
            numerator += dot(gradient, x[:, 0])
            denominator += dot(gradient, x[:, 1])
        dz = -numerator / denominator
        steps = {side: x[:, 0] + x[:, 1] * dz for side, x in solved.items()}
        largest = np.max([np.abs(step).max(axis=0) for step in steps.values()], axis=0)
        scale = step_scale(largest)  # with its δz
        slopes = ({side: x[:, 1] for side, x in solved.items()}, denominator)
        moves = {side: x[:, 2:] for side, x in solved.items()} if rates else None
        return {side: step * scale for side, step in steps.items()}, dz * scale, slopes, moves

    def _twists(self, at: _Point, out: dict, sub=_every) -> None:
        """Into ``out[side]`` (6, 1 or 5, k) at the samples ``sub`` selects of ``at``: ``τ_s = (−R_sᵀ n, 0)``
        and, with 5 columns, the target's twists ``−(R_sᵀ (δp + δω × t_s), R_sᵀ δω)`` per unit of
        :data:`DIRECTIONS` (module docstring). The linear parts of ``τ_s`` and of x, y are ``−R_sᵀ`` of the
        rows 2, 0, 1 of ``R``: one product."""
        rates = next(iter(out.values())).shape[1] > 1
        rows = sub(at.pick(self.rows))[:, :1 + 2 * rates]  # (3, 1 or 3, k)
        spin = sub(at.pick(self.spin)) if rates else None
        for side, pose in at.poses.sides.items():
            frame, b = sub(pose.frame_rotation), out[side]
            transposed_times(frame, rows, out=b[:3, :1 + 2 * rates])
            if rates:
                transposed_times(frame, cross_columns(spin, sub(pose.frame_origin)[:, None]), out=b[:3, 3:])
                transposed_times(frame, spin, out=b[3:, 3:])
            np.negative(b, out=b)
            b[3:, :1 + 2 * rates] = 0.0

    def _rates_at(self, at: _Point, slopes: tuple, done: np.ndarray) -> np.ndarray:
        """:meth:`_rates` at the samples ``done`` (a mask) of ``at`` alone, their twists solved on their own."""
        def sub(a):
            return a[..., done]

        rhs = {side: np.empty((6, 1 + len(DIRECTIONS), np.count_nonzero(done))) for side in at.legs}  # [τ, twists]
        self._twists(at, rhs, sub)  # τ (its b_s the step's) solved again with them, for one _twists
        moves = legs_solve(self.robot, at.poses, rhs, done)  # both legs in one solve where they stack
        return self._rates(at, ({side: sub(b) for side, b in slopes[0].items()}, sub(slopes[1])),
                           {side: x[:, 1:] for side, x in moves.items()}, sub)

    def _rates(self, at: _Point, slopes: tuple, moves: dict, sub=_every) -> np.ndarray:
        """:attr:`HeldPose.rates` (13, 4, k) at the samples ``sub`` selects of ``at``, with the :meth:`_step`'s
        ``slopes`` and the ``moves`` ``x_s`` there: ``δz = −(d + Σ_s g_s · x_s) / (1 + Σ_s g_s · b_s)``,
        ``δq_s = x_s + b_s δz``."""
        spin = sub(at.pick(self.spin))
        count, k = len(DIRECTIONS), spin.shape[-1]
        numerator = np.zeros((count, k))  # −d: x, y do not move the CoM height, roll and pitch turn F
        turned = slice(HeldDirection.ROLL, HeldDirection.PITCH + 1)
        numerator[turned] = dot(sub(at.normal)[:, None], cross_columns(spin, sub(at.moment)[:, None]))
        numerator[turned] /= -self.masses.total_mass
        for side, (_, gradient) in at.legs.items():
            numerator -= dot(sub(gradient)[:, None], moves[side])
        out = np.empty((1 + 6 * len(moves), count, k))
        out[0] = numerator / slopes[1]
        for i, (side, x) in enumerate(moves.items()):
            out[1 + 6 * i:7 + 6 * i] = x + slopes[0][side][:, None] * out[0]
        return out

    @staticmethod
    def _spin(roll: np.ndarray) -> np.ndarray:
        """The body's angular velocity (root frame) per unit roll and pitch, shape (3, 2, n)."""
        spin = np.zeros((3, 2, len(roll)))
        spin[0, 0] = 1.0
        spin[1, 1], spin[2, 1] = np.cos(roll), -np.sin(roll)
        return spin


@dataclass(frozen=True)
class _Point:
    """An iterate of :class:`_Solver` at n samples: per side ``(error (6, n), gradient (6, n))``, the first
    moment ``F`` (3, n), ``n`` (3, n), the height error (n,), the residual (n,), the selection of the
    chunk's samples it is at, and the legs' :class:`~gaitfix.kinematics.both_legs.LegPoses` (each side's
    sole Jacobian, rotation and position in the root frame)."""

    legs: dict
    moment: np.ndarray
    normal: np.ndarray
    height: np.ndarray
    residual: np.ndarray
    pick: object
    poses: object

