"""Newton's method on the knee equations of many samples (Takenaka 2009, Eq. 15/16; :mod:`gaitfix.compensation.knee.stage`).

:func:`solve_samples` solves each sample's five equations for the body's ``(x, y, pitch, roll, z)``
with :func:`~gaitfix.numerics.newton.solve_all`, all samples at once and each on its own, the
body and the legs moved together (one chain pass and one solve per step; after the first step, which
moves the body by centimetres, the legs take one step of their IK too).
"""

from __future__ import annotations

import numpy as np

from gaitfix.errors import InputError
from gaitfix.kinematics.body_coordinates import HELD_FROM_KNEE, KNEE_FROM_POSE, KneeUnknown
from gaitfix.kinematics.leg_start import knee_bent_as_standard, standard_angles
from gaitfix.numerics.newton import NewtonSettings, solve_all

MAX_ITERATIONS = 30
"""Newton steps per sample before giving up."""
STEPPED_AT = 1
"""The evaluation of :func:`solve_samples` (0: the first) whose legs take a Newton step of their IK before
it: the one after the first body step, the largest (why that one: docs/performance.md, "Kinematics")."""
ON_SOLES = 1e-12
"""[m, rad] How close to their soles the legs moved with the body must end (else solved again): the
solution's legs are then the pattern's joint trajectory, as the IK's polished solution would be."""


def solve_samples(model, batch, rows: np.ndarray, tolerance: float, legs: np.ndarray | None = None,
                  together: bool = True):
    """The samples ``rows`` (n,) of ``batch`` (:class:`~gaitfix.compensation.knee.model.Samples`) solved by
    ``model`` (:class:`~gaitfix.compensation.knee.model.KneeModel`) from the pattern's pose (module
    docstring); the legs start from ``legs`` (n, nq) if given (the pattern's joint trajectory), else
    from the standard posture.

    ``together``: the first evaluation takes the given legs as they are (without ``legs``, it solves
    their IK), at evaluation :data:`STEPPED_AT` the legs take a Newton step of their IK first, and
    every Newton step moves the body and the legs together, ``δq_s = J_s⁻¹ (e_s + T_s δu)`` with the sole pose
    error ``e_s`` at the current legs and ``δu`` from the residual those legs give corrected by
    their step, ``r + Σ_s (∂r/∂q_s) J_s⁻¹ e_s`` (Newton's method on the body and both legs, the legs
    eliminated: one chain pass and one solve per step, no inner IK). A sample within the tolerance
    takes one more step, after which its legs must be on their soles within :data:`ON_SOLES`.
    Otherwise (and for a sample whose knee ends bent the other way) every evaluation solves the
    legs' IK, started from the previous iterate's legs moved by their linearisation, ``q + (∂q/∂u) Δu``.

    Returns ``(u (n, 5), residual (n, 5) [kg·m, kg·m²], steps (n,), legs, held)``, ``legs`` per side
    the angles (n, 6) at ``u``, their soles within :data:`ON_SOLES` of the pattern's, and ``held``
    their rates with the CoM height held (:attr:`~gaitfix.compensation.knee.stage.KneeResult.held`, (13, 4, n)).

    Raises:
        InputError: a sample not within ``tolerance`` after :data:`MAX_ITERATIONS` steps (naming the first).
    """
    norm = np.array([model.scale[0]] * 2 + [model.scale[1]] * 2 + [model.scale[0]])
    guesses = {side: standard_angles(model.robot, side, len(rows)) if legs is None else legs[:, leg.idx_q]
               for side, leg in model.robot.legs.items()}
    rates = {side: np.zeros((6, 5, len(rows))) for side in guesses}
    moves = {side: np.zeros((6, len(rows))) for side in guesses}  # the legs' IK steps J⁻¹ e
    last = batch.body[rows][:, KNEE_FROM_POSE]
    count = np.zeros(len(rows), dtype=int)  # evaluations per sample
    off = np.zeros(len(rows), dtype=bool)  # legs off their soles after the last step (solved again)
    jacobians = np.zeros((len(rows), 5, 5))  # the last ∂r/∂u of each sample

    def evaluate(local: np.ndarray, at: np.ndarray, threshold: float | None):
        step = (at - last[local]).T
        start = {side: guess[local] + (moves[side][:, local] + (rates[side][..., local] * step).sum(axis=1)).T
                 for side, guess in guesses.items()}
        done = count[local]  # the same for all but the final evaluation's, which does not solve (all ≥ 2)
        solve = not together or (legs is None and bool(np.any(done == 0)))
        evaluation = model.equations_many(batch, rows[local], at, start, threshold is not None, solve,
                                          step=bool(np.any(done == STEPPED_AT)))
        last[local] = at
        count[local] += 1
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
    held = _held(jacobians, rates)
    bent = np.logical_and.reduce([knee_bent_as_standard(model.robot, side, q) for side, q in predicted.items()])
    if together and (off.any() or not bent.all()):  # solved again with the legs' IK in every evaluation
        again = np.flatnonzero(off | ~bent)
        redone = solve_samples(model, batch, rows[again], tolerance, None if legs is None else legs[again], False)
        u[again], r[again], steps[again], held[..., again] = redone[0], redone[1] / norm, redone[2], redone[4]
        for side, q in predicted.items():
            q[again] = redone[3][side]
    return u, r * norm, steps, predicted, held


def _held(jacobian: np.ndarray, rates: dict) -> np.ndarray:
    """:attr:`~gaitfix.compensation.knee.stage.KneeResult.held` (13, 4, n) from the Jacobians ``∂r/∂u`` (n, 5, 5) and
    the legs' rates ``∂q/∂u`` (side to (6, 5, n)), ``u = (x, y, pitch, roll, z)``: the vertical equation's
    row is ``m ∂c_z/∂u``, so
    holding the CoM height takes ``δz = −Σ_d (∂c_z/∂u_d) δu_d / (∂c_z/∂z)`` and moves the legs by
    ``∂q/∂u_d + (∂q/∂z) ∂z/∂u_d`` (``d`` = x, y, roll, pitch,
    :class:`~gaitfix.kinematics.body_coordinates.HeldDirection`; samples without a Jacobian: zero)."""
    vertical = jacobian[:, 4]  # the vertical equation's row
    slope = np.where(vertical[:, KneeUnknown.Z] != 0.0, vertical[:, KneeUnknown.Z], np.inf)
    z = -vertical[:, HELD_FROM_KNEE].T / slope  # (4, n)
    legs = [rate[:, HELD_FROM_KNEE] + rate[:, KneeUnknown.Z, None] * z[None] for rate in rates.values()]
    return np.concatenate([z[None]] + legs)
