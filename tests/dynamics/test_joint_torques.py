"""Joint torques: the batched inverse dynamics against Pinocchio sample by sample, the double-support split."""

import numpy as np
import pinocchio as pin
import pytest
from robots import PLACO

from gaitfix.dynamics.joint_torques import (
    _per_sample,
    contact_flags,
    inverse_dynamics,
    joint_torques,
    split_wrench,
    split_wrenches,
    stretch_torques,
)
from gaitfix.kinematics.com_input import load_pattern
from gaitfix.kinematics.trajectory import joint_trajectory
from gaitfix.model.config import SIDES


def reference_torques(robot, q: np.ndarray, contact: np.ndarray, dt: float) -> np.ndarray:
    """``pin.rnea − Σ Jᵀ f`` per sample, written out here: velocities and accelerations by ``pin.difference``
    of the trajectory padded at rest by one sample, each foot's wrench by :func:`split_wrench`."""
    model = robot.model
    data = model.createData()
    padded = np.concatenate([q[:1], q, q[-1:]])
    out = np.zeros((len(q), model.nv))
    for k in range(len(q)):
        before = pin.difference(model, padded[k], padded[k + 1])
        after = pin.difference(model, padded[k + 1], padded[k + 2])
        full = pin.rnea(model, data, padded[k + 1], (before + after) / (2 * dt), (after - before) / dt**2).copy()
        pin.computeJointJacobians(model, data, padded[k + 1])
        pin.updateFramePlacements(model, data)
        sides = [side for side, flag in zip(SIDES, contact[k]) if flag]
        if sides:
            wrench = data.oMi[1].act(pin.Force(full[:6]))
            soles = [data.oMf[robot.legs[side].sole_frame].translation for side in sides]
            for side, foot in zip(sides, split_wrench(wrench.linear, wrench.angular, soles)):
                full -= pin.getFrameJacobian(model, data, robot.legs[side].sole_frame, pin.LOCAL_WORLD_ALIGNED).T @ foot
        np.testing.assert_allclose(full[:6], 0.0, atol=1e-8 * max(1.0, np.abs(full).max()))
        full[:6] = 0.0
        out[k] = full
    return out


def assert_relative(actual: np.ndarray, expected: np.ndarray, rtol: float) -> None:
    """Each sample's torques within ``rtol`` of its largest |τ|."""
    scale = np.maximum(np.abs(expected).max(axis=1, keepdims=True), 1e-9)
    assert np.max(np.abs(actual - expected) / scale) < rtol


def test_the_batched_torques_are_pinocchio_per_sample_on_the_sample_walk(biped130, walk_pattern):
    """Single and double support and the flags' changes: every sample of the first 2 s."""
    pattern = walk_pattern.rows(0, 400)
    q = joint_trajectory(biped130, pattern)
    contact = contact_flags(pattern)
    assert np.any(contact.all(axis=1)) and np.any(contact.sum(axis=1) == 1)
    assert_relative(joint_torques(biped130, q, contact, pattern.dt), reference_torques(biped130, q, contact, pattern.dt),
                    1e-9)


def test_the_batched_torques_hold_in_flight_and_in_any_pose(biped130, walk_pattern):
    """Random configurations, velocities and accelerations (no rest, the root turned): the recursion itself."""
    rng = np.random.default_rng(3)
    model = biped130.model
    n = 40
    q = np.array([pin.randomConfiguration(model, -np.ones(model.nq), np.ones(model.nq)) for _ in range(n)])
    v, a = rng.normal(size=(n, model.nv)), rng.normal(size=(n, model.nv)) * 10
    contact = rng.integers(0, 2, size=(n, 2)).astype(bool)
    batched = inverse_dynamics(biped130, q, v, a, contact)
    assert_relative(batched, _per_sample(biped130, q, v, a, contact), 1e-9)
    assert np.count_nonzero(~contact.any(axis=1)) > 0


def test_a_stretch_is_the_whole_trajectorys_rows(biped130, walk_pattern):
    pattern = walk_pattern.rows(0, 300)
    q = joint_trajectory(biped130, pattern)
    contact = contact_flags(pattern)
    whole = joint_torques(biped130, q, contact, pattern.dt)
    np.testing.assert_array_equal(stretch_torques(biped130, q, contact[100:200], pattern.dt, 100, 200), whole[100:200])
    np.testing.assert_array_equal(stretch_torques(biped130, q[:11], contact[:10], pattern.dt, 0, 10), whole[:10])
    np.testing.assert_array_equal(stretch_torques(biped130, q[289:], contact[290:], pattern.dt, 1, 11), whole[290:])


@pytest.mark.slow
@pytest.mark.parametrize("name", ["talos_straight_com", "g1_turning_com"])
def test_the_batched_torques_are_pinocchio_per_sample_on_talos_and_g1(tmp_path, name):
    """PlaCo's walks of Talos and G1 (example-robot-data): 1e-9 relative to each sample's largest torque."""
    from test_other_robots import example_robot_data_dir, g1_toml, talos_toml

    from gaitfix.model import load_robot

    robots_dir = example_robot_data_dir()
    if robots_dir is None:
        pytest.skip("example-robot-data is not installed: no Talos/G1 URDFs")

    robot_name = name.split("_")[0]
    config = tmp_path / f"{robot_name}.toml"
    config.write_text({"talos": talos_toml, "g1": g1_toml}[robot_name](robots_dir))
    robot = load_robot(config)
    pattern = load_pattern(PLACO / f"{name}.csv", robot).rows(0, 600)
    q = joint_trajectory(robot, pattern)
    contact = contact_flags(pattern)
    assert_relative(joint_torques(robot, q, contact, pattern.dt), reference_torques(robot, q, contact, pattern.dt), 1e-9)


def test_the_batched_split_is_the_per_sample_split():
    rng = np.random.default_rng(5)
    n = 30
    force, moment = rng.normal(size=(n, 3)) * 100 + [0, 0, 500], rng.normal(size=(n, 3)) * 20
    soles = [rng.normal(size=(n, 3)), rng.normal(size=(n, 3))]
    contact = rng.integers(0, 2, size=(n, 2)).astype(bool)
    feet = split_wrenches(force, moment, soles, contact)
    for k in range(n):
        sides = [i for i in range(2) if contact[k, i]]
        expected = split_wrench(force[k], moment[k], [soles[i][k] for i in sides]) if sides else []
        for i in range(2):
            wanted = expected[sides.index(i)] if i in sides else np.zeros(6)
            np.testing.assert_allclose(np.concatenate([feet[i][0][k], feet[i][1][k]]), wanted, rtol=1e-12, atol=1e-9)


def test_split_wrench_adds_up_and_keeps_each_centre_of_pressure_under_its_sole():
    soles = [np.array([0.0, 0.08, 0.0]), np.array([0.0, -0.08, 0.0])]
    force = np.array([10.0, -5.0, 500.0])
    for zmp_y in (0.0, 0.05):
        moment = np.cross([0.0, zmp_y, 0.0], force)  # ground reaction through the ZMP
        parts = split_wrench(force, moment, soles)
        np.testing.assert_allclose(sum(p[:3] for p in parts), force)
        np.testing.assert_allclose(sum(p[3:] + np.cross(s, p[:3]) for p, s in zip(parts, soles)), moment, atol=1e-9)
        for part in parts:
            assert abs(part[3] / part[2]) < 0.01  # roll moment / f_z: CoP within 1 cm of the sole frame
    assert parts[0][2] > 0.75 * force[2]  # the ZMP near the left foot loads it
    single = split_wrench(force, np.cross([0.01, 0.08, 0.0], force), soles[:1])[0]
    np.testing.assert_allclose(single[3:], np.cross([0.01, 0.0, 0.0], force), atol=1e-9)


