"""Knee bending compensation (Takenaka 2009, Sec. V, Eq. 15/16): gaitfix.compensation.knee.stage."""

from __future__ import annotations

import math

import numpy as np
import pytest
from robots import moved_pattern
from scipy.optimize import least_squares

from gaitfix.compensation.knee import solve as knee_solve
from gaitfix.compensation.knee import stage as knee_module
from gaitfix.compensation.knee.model import KneeModel
from gaitfix.compensation.knee.stage import compensate_knee
from gaitfix.errors import InputError, PatternError, UnreachableError
from gaitfix.kinematics.body_coordinates import KNEE_FROM_POSE
from gaitfix.kinematics.standard_posture import standard_posture
from gaitfix.pattern.gait_pattern import GaitPattern

BODY = knee_module.UNKNOWNS
ROTATION = math.radians(30.0)


def _unknowns(pattern: GaitPattern, k: int) -> np.ndarray:
    return np.array([pattern.columns[name][k] for name in BODY])


def _sample(knee: KneeModel, pattern: GaitPattern, k: int):
    return next(s for s in knee.samples(pattern) if s.k == k)


def test_standard_posture_is_its_own_solution(biped130, standing_pattern):
    result = compensate_knee(biped130, standing_pattern)
    np.testing.assert_allclose(result.shift, 0.0, atol=1e-12)
    np.testing.assert_allclose(result.tilt, 0.0, atol=1e-12)
    assert np.all(result.iterations == 0)
    for name, values in standing_pattern.columns.items():
        np.testing.assert_allclose(result.pattern.columns[name], values, rtol=0, atol=1e-12)


def test_only_the_body_pose_changes(knee_walk, walk_pattern):
    out = knee_walk.pattern
    assert list(out.columns) == list(walk_pattern.columns)
    for name, values in walk_pattern.columns.items():
        if name not in BODY:
            assert np.array_equal(out.columns[name], values), name  # desired ZMP, z, yaw, feet, fz, … untouched
    assert np.max(np.abs(knee_walk.shift[:, 0])) > 1e-3  # the sagittal correction is millimetres, not noise
    assert np.max(np.abs(knee_walk.tilt[:, 0])) > 1e-3


@pytest.mark.slow
def test_residuals_below_the_tolerance_over_the_walk(biped130, walk_pattern, knee_walk):
    tol, (unit15, unit16) = knee_walk.tolerance, knee_walk.scale
    assert tol == 1e-9 and unit15 == pytest.approx(biped130.mass * standard_posture(biped130).com[2])
    assert np.max(np.abs(knee_walk.translational)) <= tol * unit15
    assert np.max(np.abs(knee_walk.rotational)) <= tol * unit16
    # The output pattern's own pose satisfies Eq. 15/16, evaluated afresh (IK from other starts).
    knee, out = KneeModel(biped130), knee_walk.pattern
    for s in knee.samples(walk_pattern):
        if s.k % 40 == 0:
            residual = knee.equations(s, _unknowns(out, s.k))
            assert np.all(np.abs(residual[:2]) <= 2 * tol * unit15), (s.t, residual)
            assert np.all(np.abs(residual[2:4]) <= 2 * tol * unit16), (s.t, residual)
            assert abs(residual[4]) <= 2 * tol * unit15, (s.t, residual)


@pytest.mark.slow
def test_matches_a_brute_force_solve(biped130, walk_pattern, knee_walk):
    """scipy's Levenberg–Marquardt from the uncompensated pose (+ an offset) finds the same body pose."""
    knee = KneeModel(biped130)
    norm = np.array([knee.scale[0]] * 2 + [knee.scale[1]] * 2 + [knee.scale[0]])
    biggest = int(np.argmax(np.abs(knee_walk.shift[:, 0])))
    for k in sorted({0, 400, 650, 900, 1150, biggest}):
        s = _sample(knee, walk_pattern, k)
        start = _unknowns(walk_pattern, k) + np.array([0.005, -0.005, 0.02, -0.02, 0.003])
        brute = least_squares(lambda u: knee.equations(s, u) / norm, start, method="lm",
                              xtol=1e-15, ftol=1e-15, gtol=1e-15)
        assert brute.success and np.max(np.abs(brute.fun)) < 1e-9, brute.message
        np.testing.assert_allclose(brute.x, _unknowns(knee_walk.pattern, k), rtol=0, atol=1e-7, err_msg=f"sample {k}")


def test_corrections_rotate_with_the_walk(biped130, walk_pattern, knee_walk):
    """Rotating the walk by 30° about z rotates the output; the heading-frame corrections stay.

    To 1e-7 m / rad: the residual tolerance fixes the pose to ~2e-8 (lateral |J⁻¹| ≈ 0.5 m per kg·m).
    """
    rotated = compensate_knee(biped130, moved_pattern(walk_pattern, ROTATION))
    np.testing.assert_allclose(rotated.shift, knee_walk.shift, rtol=0, atol=1e-7)
    np.testing.assert_allclose(rotated.tilt, knee_walk.tilt, rtol=0, atol=1e-7)
    expected = moved_pattern(knee_walk.pattern, ROTATION)
    for name in BODY:
        np.testing.assert_allclose(rotated.pattern.columns[name], expected.columns[name], rtol=0, atol=1e-7)


def test_knee_compensation_reduces_the_zmp_error(biped130, walk_pattern, knee_walk):
    """Takenaka 2009, Sec. VI: 110 → 90 mm on their robot; biped130 at 4 km/h: 145.1 → 107.8 mm."""
    from gaitfix.reporting import report

    before = report(walk_pattern, biped130).summary["zmp_error"]
    after = report(knee_walk.pattern, biped130).summary["zmp_error"]
    print(f"knee compensation, max equivalent ZMP error {before['max_mm']:.1f} → {after['max_mm']:.1f} mm, "
          f"rms {before['rms_mm']:.1f} → {after['rms_mm']:.1f} mm")
    assert after["max_mm"] < 0.8 * before["max_mm"]
    assert after["rms_mm"] < 0.9 * before["rms_mm"]
    assert after["max_x_mm"] < before["max_x_mm"] and after["max_y_mm"] < before["max_y_mm"]


def test_nominal_joint_columns_change_nothing_and_unknown_joints_are_named(biped130, walk_pattern, knee_walk):
    head = walk_pattern.head(60)
    elbow = biped130.nominal_q[biped130.model.idx_qs[biped130.model.getJointId("l_elbow")]]
    with_column = compensate_knee(biped130, head.with_columns(q_l_elbow=np.full(len(head), elbow)))
    np.testing.assert_allclose(with_column.shift, knee_walk.shift[:60], rtol=0, atol=1e-10)
    # An arm swung forward moves the upper-body CoM in both models alike horizontally; it raises the CoM,
    # which the vertical equation takes back by lowering the body (so the legs, and the shift, change a little).
    moved = compensate_knee(biped130, head.with_columns(q_l_shoulder_pitch=np.full(len(head), -0.5)))
    assert np.max(np.abs(moved.translational)) <= moved.tolerance * moved.scale[0]
    assert 1e-8 < np.max(np.abs(moved.shift - with_column.shift)) < 1e-3
    assert np.all(moved.lift < with_column.lift)
    with pytest.raises(PatternError, match="q_no_such_joint"):
        compensate_knee(biped130, head.with_columns(q_no_such_joint=np.zeros(len(head))))


def test_unreachable_foot_names_time_and_foot(biped130, standing_pattern):
    x = standing_pattern.columns["lfoot_x"].copy()
    x[7] = 0.6
    with pytest.raises(UnreachableError) as error:
        compensate_knee(biped130, standing_pattern.with_columns(lfoot_x=x))
    assert error.value.foot == "left" and error.value.row == 8
    assert error.value.t == pytest.approx(standing_pattern.t[7])


def test_non_convergence_names_the_time(biped130, walk_pattern, monkeypatch):
    monkeypatch.setattr(knee_solve, "MAX_ITERATIONS", 0)
    with pytest.raises(InputError, match=r"row 1 \(t=0 s\): knee compensation did not converge"):
        compensate_knee(biped130, walk_pattern.head(5))


@pytest.mark.slow
def test_each_sample_is_solved_on_its_own(biped130, walk_pattern, knee_walk, monkeypatch):
    """In chunks (memory) or started from other legs, the samples give the same poses; polished far below tol."""
    from gaitfix.kinematics.trajectory import joint_trajectory

    monkeypatch.setattr(knee_module, "CHUNK", 97)
    chunked = compensate_knee(biped130, walk_pattern, legs=joint_trajectory(biped130, walk_pattern))
    for name in BODY:
        np.testing.assert_allclose(chunked.pattern.columns[name], knee_walk.pattern.columns[name], rtol=0, atol=1e-12)
    moved = knee_walk.iterations > 0
    assert np.max(np.abs(knee_walk.translational[moved])) < 1e-2 * knee_walk.tolerance * knee_walk.scale[0]


# -- the equations against an independent evaluation, and their Jacobian --------------------------
OFFSET = np.array([0.004, -0.003, 0.02, -0.015, 0.003])  # [m, m, rad, rad, m] away from the pattern's pose


def _pinocchio_residual(robot, knee: KneeModel, pattern: GaitPattern, k: int, u: np.ndarray) -> np.ndarray:
    """Eq. 15/16 and the vertical equation of sample ``k`` at ``u``, the detailed model by Pinocchio: the
    legs by :meth:`LegIK.solve` (one sample, Pinocchio's kinematics), every joint by ``forwardKinematics``,
    the groups by their joints' subtrees. The telescopic model and constants are the knee model's."""
    import pinocchio as pin

    from gaitfix.kinematics.ik import LegIK
    from gaitfix.kinematics.trajectory import joint_templates

    model, data, batch = robot.model, robot.model.createData(), knee.batch(pattern)
    x, y, pitch, roll, z = u
    yaw = pattern.columns["body_yaw"][k]
    body = pin.SE3(pin.rpy.rpyToMatrix(roll, pitch, yaw), np.array([x, y, z]))
    q = joint_templates(robot, pattern)[k]
    q[:7] = pin.SE3ToXYZQUAT(body)
    for side, leg in robot.legs.items():
        foot = pattern.foot(side)
        sole = pin.SE3(pin.rpy.rpyToMatrix(*foot.rpy[k]), foot.position[k])
        q[leg.idx_q] = LegIK(robot, side).solve(body.actInv(sole), standard_posture(robot).q[leg.idx_q]).angles
    pin.forwardKinematics(model, data, q)

    def carried(j):
        return set(model.subtrees[j])

    groups = []
    for leg in robot.legs.values():
        ids, kn = leg.joint_ids, leg.knee_index
        groups += [carried(ids[0]) - carried(ids[kn]), carried(ids[kn]) - carried(ids[-1])]
    groups.append(set(range(1, model.njoints)).difference(*(carried(leg.joint_ids[0]) for leg in robot.legs.values())))
    first = [sum(model.inertias[j].mass * data.oMi[j].act(model.inertias[j].lever) for j in g) for g in groups]
    heading = pin.rpy.rpyToMatrix(0.0, 0.0, yaw).T
    delta = np.array([(heading @ (f - m * c))[:2] for f, m, c in zip(first, knee.mass, batch.c_t[:, :, k].T)])
    theta = [pin.rpy.matrixToRpy(heading @ data.oMi[j].rotation @ r.T) for j, r in zip(knee.links, knee.rotation_std)]
    theta = [np.array([a[1], -a[0]]) - batch.theta_t[:, g, k] for g, a in enumerate(theta)]
    theta.append(np.array([pitch - pattern.columns["body_pitch"][k], -(roll - pattern.columns["body_roll"][k])]))
    e16 = knee.height @ delta + (knee.inertia * np.array(theta)).sum(axis=0)
    e15z = robot.mass * (pin.centerOfMass(model, data, q)[2] - pattern.columns["body_z"][k])
    return np.concatenate([delta.sum(axis=0), e16, [e15z]]) - knee.constant


def _check_equations(robot, pattern: GaitPattern, samples) -> None:
    knee = KneeModel(robot)
    unit = np.array([knee.scale[0]] * 2 + [knee.scale[1]] * 2 + [knee.scale[0]])
    for s in knee.samples(pattern):
        if s.k in samples:
            u = _unknowns(pattern, s.k) + OFFSET
            expected = _pinocchio_residual(robot, knee, pattern, s.k, u)
            assert np.max(np.abs(expected) / unit) > 1e-4  # away from the solution: the terms are not small
            # LegIK.solve stops within 1e-9 m / rad: that much difference in the legs' moments
            np.testing.assert_allclose(knee.equations(s, u) / unit, expected / unit, rtol=0, atol=1e-8,
                                       err_msg=f"sample {s.k}")


def test_equations_are_those_of_the_whole_model(biped130, walk_pattern):
    """The legs' poses in the root frame and the still bodies' moments give Pinocchio's whole-model terms."""
    _check_equations(biped130, walk_pattern, {0, 333, 777, 1200})


def test_a_branch_hanging_from_a_leg_moves_with_it(tmp_path, walk_pattern):
    """A joint hanging from the left thigh (a rotated placement, its own angle per sample) is part of the
    thigh group, carried by the hip's and knee's motions but held at the pattern's angle."""
    from robots import add_thigh_pad, copy_biped130

    from gaitfix.model import load_robot

    robot = load_robot(copy_biped130(tmp_path, add_thigh_pad))
    knee = KneeModel(robot)
    left = robot.legs["left"]
    assert knee.legs["left"].branches[left.knee_index - 1] == (robot.model.getJointId("l_thigh_pad_joint"),)
    head = walk_pattern.head(400)
    swing = head.with_columns(q_l_thigh_pad_joint=0.6 * np.sin(np.linspace(0.0, 6.0, len(head))))
    _check_equations(robot, swing, {0, 150, 399})
    result = compensate_knee(robot, swing)
    assert np.max(np.abs(result.translational)) <= result.tolerance * result.scale[0]


def test_a_samples_equations_do_not_depend_on_the_batch_around_it(biped130, walk_pattern):
    """Bit for bit: a sample evaluated alone or among others (the pipeline's windows rely on it)."""
    from gaitfix.kinematics.trajectory import joint_trajectory

    knee = KneeModel(biped130)
    batch = knee.batch(walk_pattern)
    rows = np.arange(100, 400, 3)
    legs = joint_trajectory(biped130, walk_pattern)[rows]
    u = batch.body[rows][:, KNEE_FROM_POSE] + OFFSET

    def evaluate(part):
        guesses = {side: legs[part][:, leg.idx_q].copy() for side, leg in biped130.legs.items()}
        evaluation = knee.equations_many(batch, rows[part], u[part], guesses, True)
        jacobian, rates, _, _ = evaluation.derivative()
        return evaluation.residual, jacobian, guesses, rates

    whole = evaluate(slice(None))
    for part in (slice(0, 1), slice(7, 8), slice(10, 41), slice(99, 100)):
        residual, jacobian, guesses, rates = evaluate(part)
        np.testing.assert_array_equal(residual, whole[0][part])
        np.testing.assert_array_equal(jacobian, whole[1][part])
        for side in guesses:
            np.testing.assert_array_equal(guesses[side], whole[2][side][part])
            np.testing.assert_array_equal(rates[side], whole[3][side][..., part])
