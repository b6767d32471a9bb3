"""Where the legs' IK starts: the standard posture bent in the sagittal plane, the pattern's leg columns
(gaitfix.kinematics.leg_start)."""

from __future__ import annotations

import numpy as np
import pytest
from references import forward

from gaitfix.kinematics import leg_start as policy
from gaitfix.kinematics import trajectory
from gaitfix.kinematics.ik import leg_ik
from gaitfix.kinematics.leg_start import sagittal_start
from gaitfix.kinematics.standard_posture import standard_posture


def _targets(robot, pattern, side):
    """The pattern's sole targets in the root frame, and the IK's solutions there (N, 6)."""
    q = trajectory.joint_trajectory(robot, pattern)
    leg = robot.legs[side]
    angles = q[:, leg.idx_q]
    rotation, translation, _ = forward(leg_ik(robot, side).chain(), angles, False)
    return rotation, translation, angles


def test_the_table_and_the_standard_posture(biped130):
    """Distances increasing; the standard posture's own target gives the standard posture back."""
    for side in biped130.legs:
        start = sagittal_start(biped130, side)
        assert start is not None and np.all(np.diff(start.distance) > 0)
        rotation, translation, _ = forward(leg_ik(biped130, side).chain(), start.standard[None], False)
        np.testing.assert_allclose(start.angles(rotation, translation)[0], start.standard, rtol=0, atol=1e-6)


def test_the_start_is_near_the_solution_over_a_walk(biped130, walk_pattern):
    """Within 0.1 rad of the IK's solution everywhere on the walk (the standard posture is up to ~0.7
    rad away on a swing leg), the knee within 0.03 rad."""
    for side, leg in biped130.legs.items():
        rotation, translation, solution = _targets(biped130, walk_pattern, side)
        start = sagittal_start(biped130, side).angles(rotation, translation)
        assert np.abs(start - solution).max() < 0.1
        assert np.abs(start[:, leg.knee_index] - solution[:, leg.knee_index]).max() < 0.03
        assert np.abs(standard_posture(biped130).q[leg.idx_q] - solution).max() > 0.5


def test_fewer_newton_steps_to_the_same_solution(biped130, walk_pattern, monkeypatch):
    """The joint trajectory from the bent start and from the standard posture: the same, in fewer steps."""
    iterations = {}
    original = policy.solve_legs

    def counting(robot, targets, *args):
        solutions = original(robot, targets, *args)
        iterations[current] = max(int(s.iterations.max()) for s in solutions.values())
        return solutions

    monkeypatch.setattr(policy, "solve_legs", counting)
    current = "bent"
    bent = trajectory.joint_trajectory(biped130, walk_pattern)
    current = "standard"
    monkeypatch.setattr(policy, "sagittal_start", lambda robot, side: None)
    standard = trajectory.joint_trajectory(biped130, walk_pattern)
    np.testing.assert_allclose(bent, standard, rtol=0, atol=1e-12)
    assert iterations["bent"] <= 3 < iterations["standard"]


def test_leg_columns_in_the_pattern_are_the_start(biped130, walk_pattern):
    """A pattern giving a leg's joint angles starts there, not from the bent posture."""
    leg = biped130.legs["left"]
    pattern = walk_pattern.with_columns(**{f"q_{name}": np.full(len(walk_pattern), 0.1)
                                           for name in leg.joint_names})
    np.testing.assert_array_equal(policy.start_angles(biped130, pattern, leg, (None, None)), 0.1)


def test_no_start_where_the_joints_around_the_knee_are_not_parallel_to_it(biped130, monkeypatch):
    """A hip whose joint before the knee turns about another axis (G1's pitch–roll–yaw): None."""
    chain = leg_ik(biped130, "left").chain()
    pose = chain.pose
    sagittal_start.cache_clear()

    def turned(angles, jacobian=True, **options):
        out = pose(angles, jacobian, **options)
        out.axes[:, biped130.legs["left"].knee_index - 1] = np.array([0.0, 0.0, 1.0])[:, None]
        return out

    monkeypatch.setattr(chain, "pose", turned)
    try:
        assert sagittal_start(biped130, "left") is None
    finally:
        sagittal_start.cache_clear()


@pytest.mark.parametrize("side", ["left", "right"])
def test_targets_beyond_reach_give_the_straight_leg(biped130, side):
    """A target farther than the straight leg reaches: the knee at the table's straightest."""
    start = sagittal_start(biped130, side)
    rotation, translation, _ = forward(leg_ik(biped130, side).chain(), start.standard[None], False)
    far = translation.copy()
    far[:, 2] -= 1.0
    angles = start.angles(rotation, far)
    assert angles[0, start.knee_index] == start.knee[-1]


def test_the_standard_legs_constants_are_the_standard_posture_s(biped130):
    """Hip centre in the root frame, ankle point in the sole frame, thigh + shin: as the posture's kinematics
    give them."""
    import pinocchio as pin

    from gaitfix.model.robot import hip_centre

    posture = standard_posture(biped130)
    data = biped130.model.createData()
    pin.framesForwardKinematics(biped130.model, data, posture.q)
    for side, leg in biped130.legs.items():
        hip = hip_centre(biped130, leg, data)
        np.testing.assert_array_equal(posture.hip_in_body[side], hip - posture.body_position)
        ankle = data.oMi[leg.joint_ids[-1]].translation
        np.testing.assert_allclose(data.oMf[leg.sole_frame].act(posture.ankle_in_sole[side]), ankle, rtol=0, atol=1e-15)
        knee = data.oMi[leg.joint_ids[leg.knee_index]].translation
        assert posture.leg_length[side] == pytest.approx(np.linalg.norm(knee - hip) + np.linalg.norm(ankle - knee))


@pytest.mark.parametrize("consecutive", [True, False])
def test_a_sample_solved_with_the_knee_backwards_falls_back_bent_the_standard_way(biped130, walk_pattern, consecutive):
    """Started with the knee bent the other way, the batch converges there; the fallback solves those samples
    alone, warm-started from the previous sample or their own start, to the standard side's solution."""
    q = trajectory.joint_trajectory(biped130, walk_pattern.head(40))
    targets, wanted = {}, {}
    for side, leg in biped130.legs.items():
        rotation, translation, _ = forward(leg_ik(biped130, side).chain(), q[:, leg.idx_q], False)
        start, k, sign = q[:, leg.idx_q].copy(), leg.knee_index, standard_posture(biped130).knee_sign[side]
        start[5::6, k] = -0.5 * sign  # a few samples from the knee backwards, the thigh and foot turned to match
        start[5::6, k - 1] += 0.25 * sign
        start[5::6, k + 1] += 0.25 * sign
        batch = policy.solve_legs(biped130, {side: (rotation, translation, start)})[side]
        assert not policy.knee_bent_as_standard(biped130, side, batch.angles).all()  # the batch alone: backwards
        targets[side], wanted[side] = (rotation, translation, start), q[:, leg.idx_q]
    solved = policy.solve_legs_bent(biped130, targets, "test", walk_pattern.t[:40], np.arange(1, 41), consecutive)
    for side in biped130.legs:
        assert policy.knee_bent_as_standard(biped130, side, solved[side]).all()
        np.testing.assert_allclose(solved[side], wanted[side], rtol=0, atol=1e-7)
