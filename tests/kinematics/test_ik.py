"""Leg IK: round trips, knee side, unreachable poses."""

import numpy as np
import pinocchio as pin
import pytest
from references import poses_to_se3

from gaitfix.errors import UnreachableError
from gaitfix.kinematics.ik import TOLERANCE, LegIK
from gaitfix.kinematics.leg_start import knee_bent_as_standard
from gaitfix.kinematics.standard_posture import standard_posture
from gaitfix.kinematics.trajectory import joint_trajectory


def sole_world_poses(robot, q, side):
    data = robot.model.createData()
    poses = []
    for qk in q:
        pin.forwardKinematics(robot.model, data, qk)
        poses.append(pin.updateFramePlacement(robot.model, data, robot.legs[side].sole_frame).copy())
    return poses


def test_round_trip_over_the_sample_walk(biped130, walk_pattern):
    """FK(IK(pose)) = pose for both soles over every sample of a walk."""
    q = joint_trajectory(biped130, walk_pattern)
    for side in ("left", "right"):
        foot = walk_pattern.foot(side)
        targets = poses_to_se3(foot.position, foot.rpy)
        for reached, target in zip(sole_world_poses(biped130, q, side), targets):
            assert np.abs(pin.log6(reached.actInv(target)).vector).max() < 10 * TOLERANCE


@pytest.mark.parametrize("side", ["left", "right"])
def test_random_reachable_poses_are_found_from_the_standard_posture(biped130, side):
    rng = np.random.default_rng(7)
    ik = LegIK(biped130, side)
    leg = biped130.legs[side]
    standard = standard_posture(biped130).q[leg.idx_q]
    for _ in range(20):
        angles = standard + rng.uniform(-0.25, 0.25, 6)
        q = biped130.nominal_q.copy()
        q[leg.idx_q] = angles
        target = biped130.sole_in_body(q, side)
        solution = ik.solve(target, standard)
        assert solution.converged
        q[leg.idx_q] = solution.angles
        assert np.abs(pin.log6(biped130.sole_in_body(q, side).actInv(target)).vector).max() <= TOLERANCE


def test_knee_stays_bent_to_the_standard_side(biped130, walk_pattern):
    q = joint_trajectory(biped130, walk_pattern)
    for side, leg in biped130.legs.items():
        knee = q[:, leg.idx_q[leg.knee_index]]
        assert np.all(knee * standard_posture(biped130).knee_sign[side] > 0)
        angles = q[:, leg.idx_q]
        assert knee_bent_as_standard(biped130, side, angles).all()
        angles[::3, leg.knee_index] = 0.0  # straight counts as bent to the standard side
        angles[1::3, leg.knee_index] *= -1.0
        np.testing.assert_array_equal(knee_bent_as_standard(biped130, side, angles), np.arange(len(q)) % 3 != 1)


def test_unreachable_foot_names_time_foot_and_distance(biped130, standing_pattern):
    n = len(standing_pattern)
    body_z = standing_pattern.columns["body_z"].copy()
    body_z[n // 2 :] += 0.15  # 15 cm higher than the standard height: 50 mm beyond the straight leg
    pattern = standing_pattern.with_columns(body_z=body_z)
    with pytest.raises(UnreachableError) as info:
        joint_trajectory(biped130, pattern)
    error = info.value
    assert error.t == pytest.approx(pattern.t[n // 2])
    assert error.foot == "left"
    reach = biped130.straight_leg_height
    expected = standard_posture(biped130).body_position[2] + 0.15 - reach
    assert error.excess == pytest.approx(expected, abs=2e-3)
    assert "out of the leg's reach" in str(error) and f"row {n // 2 + 1}" in str(error)
    assert "move the foot closer to the body" in str(error)  # a step too high, not a pattern of another scale


def test_a_body_far_beyond_the_legs_asks_for_the_unit(biped130, standing_pattern):
    """Every position doubled (a pattern for a robot twice as tall): the hip-to-ankle distance against the straight
    leg says so, at the first row."""
    from gaitfix.pattern.columns import POINT_COLUMNS

    doubled = standing_pattern.with_columns(**{name: 2.0 * v for name, v in standing_pattern.columns.items()
                                               if name in POINT_COLUMNS})
    with pytest.raises(UnreachableError) as info:
        joint_trajectory(biped130, doubled)
    error = info.value
    assert error.row == 1 and error.exit_code == 2
    assert error.excess > 0.5 * error.leg_length
    assert f"the straight leg is {error.leg_length:.3g} m long: is this pattern for another robot, or not in " \
           "metres?" in str(error)


def test_the_leg_ik_is_built_once_per_leg_and_solves_as_a_new_one(biped130, walk_pattern):
    """joint_trajectory uses the cached leg_ik (its chain and pivots built once); it solves bit for bit as a
    LegIK built afresh."""
    from gaitfix.kinematics.ik import leg_ik

    assert leg_ik(biped130, "left") is leg_ik(biped130, "left")
    assert leg_ik(biped130, "left") is not leg_ik(biped130, "right")
    pattern = walk_pattern.head(300)
    q = joint_trajectory(biped130, pattern)
    for side, leg in biped130.legs.items():
        targets = [biped130.sole_in_body(qk, side) for qk in q]
        rotation = np.array([t.rotation for t in targets])
        translation = np.array([t.translation for t in targets])
        guess = np.tile(standard_posture(biped130).q[leg.idx_q], (len(q), 1))
        cached = leg_ik(biped130, side).solve_many(rotation, translation, guess)
        fresh = LegIK(biped130, side).solve_many(rotation, translation, guess)
        np.testing.assert_array_equal(cached.angles, fresh.angles)
        np.testing.assert_array_equal(cached.iterations, fresh.iterations)
