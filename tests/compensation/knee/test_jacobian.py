"""The knee equations' analytic Jacobian (gaitfix.compensation.knee.jacobian) against central differences,
and the legs' IK steps it carries for legs taken as given."""

from __future__ import annotations

import numpy as np

from gaitfix.compensation.knee.model import KneeModel
from gaitfix.kinematics.body_coordinates import KNEE_FROM_POSE
from tests.compensation.knee.test_stage import OFFSET


def test_the_jacobian_is_the_equations_derivative(biped130, walk_pattern):
    """Analytic Jacobian and the legs' rates against central differences (step 1e-6 m / rad)."""
    from gaitfix.kinematics.trajectory import joint_trajectory

    knee = KneeModel(biped130)
    batch = knee.batch(walk_pattern)
    rows = np.arange(0, len(walk_pattern), 61)
    legs = joint_trajectory(biped130, walk_pattern)[rows]
    u = batch.body[rows][:, KNEE_FROM_POSE] + OFFSET

    def evaluate(at, jacobian=False):
        guesses = {side: legs[:, leg.idx_q].copy() for side, leg in biped130.legs.items()}
        return knee.equations_many(batch, rows, at, guesses, jacobian), guesses

    evaluation, _ = evaluate(u, jacobian=True)
    jacobian, leg_rates, moves, change = evaluation.derivative()
    assert moves is None and change is None  # the legs solved: no IK step left
    h = 1e-6
    for j in range(5):
        (plus, legs_plus), (minus, legs_minus) = (evaluate(u + sign * h * np.eye(5)[j]) for sign in (1, -1))
        difference = (plus.residual - minus.residual) / (2 * h)
        scale = np.abs(difference).max(axis=0) + np.abs(jacobian[:, :, j]).max(axis=0)
        np.testing.assert_allclose(jacobian[:, :, j] / scale, difference / scale, rtol=0, atol=1e-7, err_msg=f"u_{j}")
        for side in biped130.legs:
            rate = (legs_plus[side] - legs_minus[side]) / (2 * h)
            np.testing.assert_allclose(leg_rates[side][:, j].T, rate, rtol=0, atol=1e-7 * np.abs(rate).max())
    subset = np.array([1, 4, 7])
    np.testing.assert_array_equal(evaluation.derivative(subset)[0], jacobian[subset])


def _off_the_pattern(robot, pattern):
    """The knee model, the walk's samples, every 97th, the body ``OFFSET`` from its pose there, and side to the
    legs' angles (n, 6) of the pattern's joint trajectory (a start for their IK at that body)."""
    from gaitfix.kinematics.trajectory import joint_trajectory

    knee = KneeModel(robot)
    batch = knee.batch(pattern)
    rows = np.arange(0, len(pattern), 97)
    start = joint_trajectory(robot, pattern)[rows]
    legs = {side: start[:, leg.idx_q].copy() for side, leg in robot.legs.items()}
    return knee, batch, rows, batch.body[rows][:, KNEE_FROM_POSE] + OFFSET, legs


def test_legs_taken_as_given_carry_their_ik_step(biped130, walk_pattern):
    """``solve=False``: the residual of the legs as given, their sole errors, and to first order their
    IK step and what it changes the residual by (against the legs solved: the remainder is second order)."""
    knee, batch, rows, u, solved = _off_the_pattern(biped130, walk_pattern)
    exact = knee.equations_many(batch, rows, u, solved)
    for size in (1e-4, 1e-5):
        rng = np.random.default_rng(3)
        given = {side: q + size * rng.normal(size=q.shape) for side, q in solved.items()}
        evaluation = knee.equations_many(batch, rows, u, {side: q.copy() for side, q in given.items()}, True, False)
        assert set(evaluation.errors) == set(biped130.legs)
        assert all(np.abs(e).max() > 0.1 * size for e in evaluation.errors.values())  # off their soles
        _, _, moves, change = evaluation.derivative()
        for side in given:  # the IK step moves the legs onto the solution, to first order
            np.testing.assert_allclose(given[side] + moves[side].T, solved[side], rtol=0, atol=30 * size**2)
        remainder = np.abs(evaluation.residual + change - exact.residual).max()
        assert remainder < 1e-3 * np.abs(change).max() and np.abs(change).max() > 0.0


def test_legs_given_take_one_ik_step_first(biped130, walk_pattern):
    """``step=True``: the legs move by one Newton step of their IK before the evaluation (errors squared),
    and the evaluation is that of the moved legs taken as given."""
    knee, batch, rows, u, solved = _off_the_pattern(biped130, walk_pattern)
    knee.equations_many(batch, rows, u, solved)  # the legs' IK at u
    rng = np.random.default_rng(4)
    given = {side: q + 1e-3 * rng.normal(size=q.shape) for side, q in solved.items()}
    before = knee.equations_many(batch, rows, u, {side: q.copy() for side, q in given.items()}, solve=False)
    moved = {side: q.copy() for side, q in given.items()}
    stepped = knee.equations_many(batch, rows, u, moved, solve=False, step=True)
    for side in given:
        error_before, error_after = (np.abs(e[side]).max() for e in (before.errors, stepped.errors))
        assert error_after < 1e-3 * error_before and error_before > 1e-4
        np.testing.assert_allclose(moved[side], solved[side], rtol=0, atol=1e-5)
    again = knee.equations_many(batch, rows, u, {side: q.copy() for side, q in moved.items()}, solve=False)
    np.testing.assert_array_equal(stepped.residual, again.residual)
