"""Both legs in one pass: each sample's result is its own leg's, bit for bit."""

import numpy as np

from gaitfix.kinematics.standard_posture import standard_posture
from gaitfix.kinematics.trajectory import joint_trajectory


def test_both_legs_in_one_pass_solve_as_each_leg_alone(biped130, walk_pattern):
    """solve_legs stacks the mirrored legs into one Newton iteration: each target's angles, residual and
    steps are those of its own leg's solve_many, bit for bit, whatever the chunks."""
    from gaitfix.kinematics import both_legs as module
    from gaitfix.kinematics.both_legs import legs_stack, solve_legs
    from gaitfix.kinematics.ik import leg_ik

    assert legs_stack(biped130) is not None  # biped130's legs stack
    q = joint_trajectory(biped130, walk_pattern.head(400))
    rng = np.random.default_rng(4)
    targets = {}
    for side, leg in biped130.legs.items():
        poses = [biped130.sole_in_body(qk, side) for qk in q]
        guess = q[:, leg.idx_q] + rng.normal(scale=0.05, size=(len(q), 6))  # a few steps from each target
        guess[::7] = standard_posture(biped130).q[leg.idx_q]  # and some from the standard posture
        targets[side] = (np.array([p.rotation for p in poses]), np.array([p.translation for p in poses]), guess)
    alone = {side: leg_ik(biped130, side).solve_many(*target) for side, target in targets.items()}
    for chunk in (module.CHUNK, 256):
        original, module.CHUNK = module.CHUNK, chunk
        try:
            together = solve_legs(biped130, targets)
        finally:
            module.CHUNK = original
        for side in targets:
            np.testing.assert_array_equal(together[side].angles, alone[side].angles)
            np.testing.assert_array_equal(together[side].residual, alone[side].residual)
            np.testing.assert_array_equal(together[side].iterations, alone[side].iterations)
    assert {int(s.iterations.max()) for s in alone.values()} != {0}  # the iteration ran


def test_legs_of_different_target_counts_are_solved_apart(biped130, walk_pattern):
    from gaitfix.kinematics.both_legs import solve_legs

    q = joint_trajectory(biped130, walk_pattern.head(20))
    targets = {}
    for k, (side, leg) in enumerate(biped130.legs.items()):
        poses = [biped130.sole_in_body(qk, side) for qk in q[:10 + 5 * k]]
        targets[side] = (np.array([p.rotation for p in poses]), np.array([p.translation for p in poses]),
                         q[:10 + 5 * k, leg.idx_q])
    solved = solve_legs(biped130, targets)
    assert [len(s.angles) for s in solved.values()] == [10, 15]
    for side, leg in biped130.legs.items():
        np.testing.assert_allclose(solved[side].angles, q[:len(solved[side].angles), leg.idx_q], atol=1e-12)


def test_both_legs_posed_and_solved_in_one_pass_as_each_alone(biped130):
    from gaitfix.kinematics.both_legs import legs_pose, legs_solve
    from gaitfix.kinematics.ik import leg_ik
    from gaitfix.numerics import batch_solve

    rng = np.random.default_rng(9)
    angles = {side: rng.uniform(-0.5, 0.5, (6, 200)) for side in biped130.legs}
    poses = legs_pose(biped130, angles)
    assert poses.stacked is not None
    rhs = {side: rng.normal(size=(6, 3, 200)) for side in biped130.legs}
    solved = legs_solve(biped130, poses, rhs)
    for side, leg_angles in angles.items():
        alone = leg_ik(biped130, side).chain().pose(leg_angles)
        for field in ("rotations", "origins", "axes", "frame_rotation", "frame_origin", "jacobian"):
            np.testing.assert_array_equal(getattr(poses.sides[side], field), getattr(alone, field))
        np.testing.assert_array_equal(solved[side], batch_solve.solve(alone.jacobian, rhs[side],
                                                                      leg_ik(biped130, side).pivots))


def test_legs_solved_at_some_columns_as_each_leg_alone(biped130):
    """legs_solve with ``where`` (a mask or indices over a leg's columns) solves those columns of each
    leg's Jacobian: each leg's result is batch_solve.solve on them, bit for bit, stacked or not."""
    from gaitfix.kinematics.both_legs import LegPoses, legs_pose, legs_solve
    from gaitfix.kinematics.ik import leg_ik
    from gaitfix.numerics import batch_solve

    rng = np.random.default_rng(11)
    angles = {side: rng.uniform(-0.5, 0.5, (6, 200)) for side in biped130.legs}
    poses = legs_pose(biped130, angles)
    assert poses.stacked is not None
    apart = LegPoses(poses.sides, None)  # the same poses, solved one leg after the other
    mask = rng.random(200) < 0.3
    for where in (mask, np.flatnonzero(mask)[::-1].copy()):
        count = int(mask.sum())
        rhs = {side: rng.normal(size=(6, 4, count)) for side in biped130.legs}
        for legs in (poses, apart):
            solved = legs_solve(biped130, legs, rhs, where)
            for side, pose in poses.sides.items():
                alone = batch_solve.solve(pose.jacobian[..., where], rhs[side], leg_ik(biped130, side).pivots)
                assert solved[side].shape == (6, 4, count)
                np.testing.assert_array_equal(solved[side], alone)
