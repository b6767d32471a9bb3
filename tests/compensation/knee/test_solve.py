"""Newton's method on the knee equations (gaitfix.compensation.knee.solve): body and legs together against
the nested solve, the check of the legs at the end, and the rates handed to the CoM height hold."""

from __future__ import annotations

import numpy as np
import pytest

from gaitfix.compensation.knee import solve as knee_solve
from gaitfix.compensation.knee.model import KneeModel


@pytest.mark.slow
@pytest.mark.parametrize("name", ["biped130_walk_4kmh", "biped130_run_6kmh"])
def test_body_and_legs_together_is_the_nested_solve(biped130, name):
    """Newton on the body and the legs together gives the nested solve's poses (the IK in every
    evaluation), its legs on their soles to rounding and residuals at rounding, in no more steps."""
    from pathlib import Path

    from gaitfix.io import read_pattern
    from gaitfix.kinematics.trajectory import joint_trajectory

    pattern = read_pattern(Path(__file__).parents[3] / "samples" / "patterns" / f"{name}.csv")
    knee = KneeModel(biped130)
    batch = knee.batch(pattern)
    rows = np.arange(len(pattern))
    legs = joint_trajectory(biped130, pattern)
    together = knee.solve_many(batch, rows, 1e-9, legs)
    nested = knee.solve_many(batch, rows, 1e-9, legs, together=False)
    np.testing.assert_allclose(together[0], nested[0], rtol=0, atol=1e-12)
    scale = np.array([knee.scale[0]] * 2 + [knee.scale[1]] * 2 + [knee.scale[0]])
    assert np.abs(together[1] / scale).max() < 1e-13
    assert together[2].max() <= nested[2].max()
    exact = knee.equations_many(batch, rows, together[0], {side: q.copy() for side, q in together[3].items()},
                                False, False)
    assert max(np.abs(e).max() for e in exact.errors.values()) < 1e-14 < knee_solve.ON_SOLES


def test_legs_off_their_soles_at_the_end_are_solved_nested(biped130, walk_pattern, monkeypatch):
    """The check after the last step: a sample whose legs are not on their soles within ON_SOLES (here:
    every sample, with ON_SOLES 0) is solved again with the IK in every evaluation."""
    knee = KneeModel(biped130)
    batch = knee.batch(walk_pattern.head(60))
    rows = np.arange(60)
    nested = knee.solve_many(batch, rows, 1e-9, together=False)
    monkeypatch.setattr(knee_solve, "ON_SOLES", 0.0)
    redone = knee.solve_many(batch, rows, 1e-9)
    for got, expected in zip(redone[:3], nested[:3]):
        np.testing.assert_array_equal(got, expected)
    for side in biped130.legs:
        np.testing.assert_array_equal(redone[3][side], nested[3][side])


def test_held_rates_are_those_of_the_height_hold(biped130, knee_walk):
    """KneeResult.held, the solution's rates with the CoM height held, against the height hold's own
    rates at the knee-compensated pattern (the knee's are from its last Jacobian, an iterate before)."""
    from gaitfix.compensation.apply import hold_com_height
    from gaitfix.dynamics.centroidal import center_of_mass
    from gaitfix.kinematics.trajectory import configurations

    rows = np.arange(0, len(knee_walk.pattern), 37)
    pattern = knee_walk.pattern.take(rows)
    legs = {side: q[rows] for side, q in knee_walk.legs.items()}
    q = configurations(biped130, pattern, legs)
    _, _, hold = hold_com_height(biped130, pattern, center_of_mass(biped130, q)[:, 2], guess=q)
    held = knee_walk.held[..., rows]
    assert held.shape == hold.rates.shape == (13, 4, len(rows))
    assert np.abs(hold.lift).max() < 1e-9  # the pattern's own CoM height: nothing to lift
    scale = np.abs(hold.rates).max(axis=(0, 2), keepdims=True)
    np.testing.assert_allclose(held / scale, hold.rates / scale, rtol=0, atol=1e-6)
    assert np.abs(held[0]).max() > 1e-3  # the height moves with roll and pitch
