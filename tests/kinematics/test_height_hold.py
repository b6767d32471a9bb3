"""Leg masses (first moments by the legs' chains) and the joint Newton on body height and legs."""

import numpy as np
import pinocchio as pin
import pytest

from gaitfix.kinematics.height_hold import DIRECTIONS, hold_height
from gaitfix.kinematics.ik import TOLERANCE, leg_ik
from gaitfix.kinematics.leg_masses import leg_masses
from gaitfix.kinematics.trajectory import joint_templates, joint_trajectory
from gaitfix.kinematics.tree import for_robot


@pytest.fixture(scope="module")
def padded_robot(tmp_path_factory):
    """biped130 with a 0.9 kg pad on a joint of its own hanging from the left thigh (a branch of the leg)."""
    from robots import add_thigh_pad, copy_biped130

    from gaitfix.model import load_robot

    return load_robot(copy_biped130(tmp_path_factory.mktemp("pad"), add_thigh_pad))


def _swinging_pad(robot, pattern):
    """``pattern`` with the pad's joint (if the robot has one) swinging, a different angle per sample."""
    if "l_thigh_pad_joint" not in robot.actuated_joints:
        return pattern
    return pattern.with_columns(q_l_thigh_pad_joint=0.6 * np.sin(np.linspace(0.0, 6.0, len(pattern))))


def _first_moment(robot, q):
    """Root-frame first moment of the whole robot about the root origin and its parts, from LegMasses."""
    masses = leg_masses(robot)
    still = masses.still_bodies(q)
    total, carried = still.upper.copy(), {}
    for side, leg in robot.legs.items():
        pose = leg_ik(robot, side).chain().pose(np.ascontiguousarray(q[:, leg.idx_q].T))
        carried[side] = (pose, masses.carried(side, pose, still.first[side]))
        total += carried[side][1][:, 0]
    return total, carried


@pytest.mark.parametrize("name", ["biped130", "padded_robot"])
def test_leg_masses_give_pinocchios_centre_of_mass_and_its_rates(name, request, walk_pattern):
    """c = p + R F / m against pin.centerOfMass; ∂F/∂q against central differences (step 1e-6 rad)."""
    robot = request.getfixturevalue(name)
    rows = np.arange(0, len(walk_pattern), 61)
    pattern = _swinging_pad(robot, walk_pattern).take(rows)
    q = joint_trajectory(robot, pattern)
    rng = np.random.default_rng(11)
    for leg in robot.legs.values():  # legs away from the IK solution: any configuration
        q[:, leg.idx_q] += rng.uniform(-0.2, 0.2, (len(q), 6))
    moment, carried = _first_moment(robot, q)
    rotation = np.array([pin.Quaternion(qk[3:7]).toRotationMatrix() for qk in q])
    com = q[:, :3] + np.einsum("nij,jn->ni", rotation, moment) / robot.mass
    data = robot.model.createData()
    expected = np.array([pin.centerOfMass(robot.model, data, qk) for qk in q])
    np.testing.assert_allclose(com, expected, rtol=0, atol=1e-13)
    masses = leg_masses(robot)
    for side, leg in robot.legs.items():
        pose, moments = carried[side]
        rates = masses.rates(side, pose, moments)
        for k in range(6):
            ends = []
            for sign in (1.0, -1.0):
                moved = q.copy()
                moved[:, leg.idx_q[k]] += sign * 1e-6
                ends.append(_first_moment(robot, moved)[0])
            np.testing.assert_allclose(rates[:, k], (ends[0] - ends[1]) / 2e-6, rtol=0, atol=1e-9)


def _problem(robot, pattern, rows, shift=0.006):
    """Samples ``rows`` of ``pattern`` with the body moved (x, y a few mm, roll, pitch a few mrad), the soles
    and the CoM height held at the pattern's: the inputs of :func:`hold_height` and the pattern's legs."""
    pattern = _swinging_pad(robot, pattern).take(rows)
    q = joint_trajectory(robot, pattern)
    data = robot.model.createData()
    target = np.array([pin.centerOfMass(robot.model, data, qk)[2] for qk in q])
    phase = np.linspace(0.0, 5.0, len(rows))
    position, rpy = pattern.body_position, pattern.body_rpy
    position[:, 0] += shift * np.sin(phase)
    position[:, 1] += shift * np.cos(phase)
    rpy[:, 0] += 0.004 * np.sin(2 * phase)
    rpy[:, 1] += 0.003 * np.cos(3 * phase)
    soles = {side: (pattern.foot(side).position, pattern.foot(side).rpy) for side in robot.legs}
    legs = {side: q[:, leg.idx_q] for side, leg in robot.legs.items()}
    return position, rpy, soles, joint_templates(robot, pattern), target, legs


def test_still_bodies_ignore_the_roots_entries(padded_robot, walk_pattern):
    """Template rows differing only in their root entries are one run of equal rows."""
    pattern = _swinging_pad(padded_robot, walk_pattern.head(30))
    templates = joint_templates(padded_robot, pattern)
    masses = leg_masses(padded_robot)
    plain = masses.still_bodies(templates)
    moved = templates.copy()
    moved[:, :7] = np.random.default_rng(3).normal(size=(len(moved), 7))  # the root's entries
    still = masses.still_bodies(moved)
    np.testing.assert_array_equal(still.upper, plain.upper)
    for side in padded_robot.legs:
        np.testing.assert_array_equal(still.first[side], plain.first[side])
    constant = np.tile(templates[0], (len(templates), 1))
    constant[:, :7] = moved[:, :7]
    assert masses.still_bodies(constant).upper.strides[-1] == 0  # one run: a broadcast view of one column


@pytest.mark.parametrize("name", ["biped130", "padded_robot"])
def test_the_soles_reach_their_targets_and_the_centre_of_mass_its_height(name, request, walk_pattern):
    """Checked by Pinocchio: sole poses and CoM height exact to rounding (the tolerance is 1e-9)."""
    robot = request.getfixturevalue(name)
    position, rpy, soles, templates, target, legs = _problem(robot, walk_pattern, np.arange(0, len(walk_pattern), 7))
    held = hold_height(robot, position, rpy, soles, templates, target, legs)
    assert held.converged().all() and held.rates is None
    assert held.iterations.max() <= 3
    model, data = robot.model, robot.model.createData()
    for k in range(len(target)):
        q = templates[k].copy()
        q[:3] = (position[k, 0], position[k, 1], held.z[k])
        q[3:7] = pin.Quaternion(pin.rpy.rpyToMatrix(rpy[k])).coeffs()
        for side, leg in robot.legs.items():
            q[leg.idx_q] = held.legs[side][k]
        assert abs(pin.centerOfMass(model, data, q)[2] - target[k]) < 1e-13
        pin.framesForwardKinematics(model, data, q)
        for side, leg in robot.legs.items():
            wanted = pin.SE3(pin.rpy.rpyToMatrix(soles[side][1][k]), soles[side][0][k])
            assert np.abs(pin.log6(data.oMf[leg.sole_frame].actInv(wanted)).vector).max() < 1e-13


def test_the_rates_are_the_solutions_derivatives(biped130, walk_pattern):
    """:attr:`HeldPose.rates` by x, y, roll, pitch against central differences of the solution (step 1e-6)."""
    rows = np.arange(0, len(walk_pattern), 97)
    position, rpy, soles, templates, target, legs = _problem(biped130, walk_pattern, rows)
    held = hold_height(biped130, position, rpy, soles, templates, target, legs, rates=True)
    assert held.rates.shape == (13, len(DIRECTIONS), len(target))

    def solution(position, rpy):
        out = hold_height(biped130, position, rpy, soles, templates, target, held.legs)
        return np.concatenate([out.z[None], *(out.legs[side].T for side in biped130.legs)])

    for j in range(len(DIRECTIONS)):
        ends = []
        for sign in (1.0, -1.0):
            moved_position, moved_rpy = position.copy(), rpy.copy()
            if j < 2:
                moved_position[:, j] += sign * 1e-6
            else:
                moved_rpy[:, j - 2] += sign * 1e-6
            ends.append(solution(moved_position, moved_rpy))
        np.testing.assert_allclose(held.rates[:, j], (ends[0] - ends[1]) / 2e-6, rtol=0, atol=1e-8)


def test_the_rates_riding_along_leave_the_solution_as_it_is(biped130, walk_pattern):
    """The rates' twists ride along in the step's solve where most samples stop (else those get a solve of their
    own): with or without them the solution is the same bit for bit, and each sample gets the rates of its own last
    step, as alone with the samples stopping with it. An eighth of the samples start at their solution (they stop
    at once: a solve of their own), five eighths 1 µrad off it, the rest at the pattern's legs."""
    position, rpy, soles, templates, target, legs = _problem(biped130, walk_pattern, np.arange(0, len(walk_pattern), 4))
    solved = hold_height(biped130, position, rpy, soles, templates, target, legs)
    group = np.arange(len(target)) % 8
    near = group < 6
    position = position.copy()
    position[near, 2] = solved.z[near]
    legs = {side: np.where(near[:, None], solved.legs[side] + 1e-6 * (group[:, None] > 0), q) for side, q in legs.items()}
    without = hold_height(biped130, position, rpy, soles, templates, target, legs)
    held = hold_height(biped130, position, rpy, soles, templates, target, legs, rates=True)
    assert len(np.unique(held.iterations)) >= 3
    np.testing.assert_array_equal(held.z, without.z)
    np.testing.assert_array_equal(held.residual, without.residual)
    np.testing.assert_array_equal(held.iterations, without.iterations)
    for side in biped130.legs:
        np.testing.assert_array_equal(held.legs[side], without.legs[side])
    for stop in np.unique(held.iterations):  # alone with its iteration's samples: the same rates
        rows = np.flatnonzero(held.iterations == stop)
        some = hold_height(biped130, position[rows], rpy[rows], {s: (p[rows], r[rows]) for s, (p, r) in soles.items()},
                           templates[rows], target[rows], {s: q[rows] for s, q in legs.items()}, rates=True)
        np.testing.assert_array_equal(some.rates, held.rates[..., rows])


def test_a_start_moved_by_the_rates_converges_at_once(biped130, walk_pattern):
    """From the solution moved by its rates, a body moved by 10 µm (an FB pass's change) needs only the last
    step (the start is within O(δu²) ~ 1e-10); from the solution as it was, one more."""
    position, rpy, soles, templates, target, legs = _problem(biped130, walk_pattern, np.arange(0, len(walk_pattern), 5))
    held = hold_height(biped130, position, rpy, soles, templates, target, legs, rates=True)
    moved = position.copy()
    moved[:, 0] += 1e-5
    moved[:, 2] = held.z + held.rates[0, 0] * 1e-5
    start = {side: held.legs[side] + held.rates[1 + 6 * i:7 + 6 * i, 0].T * 1e-5
             for i, side in enumerate(biped130.legs)}
    again = hold_height(biped130, moved, rpy, soles, templates, target, start)
    assert again.converged().all() and again.iterations.max() == 0
    unpredicted = position.copy()
    unpredicted[:, 0] += 1e-5
    unpredicted[:, 2] = held.z
    assert hold_height(biped130, unpredicted, rpy, soles, templates, target, held.legs).iterations.min() >= 1


@pytest.mark.parametrize("name", ["biped130", "padded_robot"])
def test_a_samples_result_does_not_depend_on_the_other_samples(name, request, walk_pattern):
    """Bit for bit, alone or in any batch (the pipeline's windows rely on it); its start taken from its own row."""
    robot = request.getfixturevalue(name)
    position, rpy, soles, templates, target, legs = _problem(robot, walk_pattern, np.arange(0, len(walk_pattern), 3))
    inputs = [position.copy(), rpy.copy(), templates.copy(), target.copy(), *(q.copy() for q in legs.values())]
    whole = hold_height(robot, position, rpy, soles, templates, target, legs, rates=True)
    for part in (slice(0, 1), slice(17, 18), slice(5, 300), slice(len(target) - 1, None)):
        some = hold_height(robot, position[part], rpy[part], {s: (p[part], r[part]) for s, (p, r) in soles.items()},
                           templates[part], target[part], {s: q[part] for s, q in legs.items()}, rates=True)
        np.testing.assert_array_equal(some.z, whole.z[part])
        np.testing.assert_array_equal(some.residual, whole.residual[part])
        np.testing.assert_array_equal(some.iterations, whole.iterations[part])
        np.testing.assert_array_equal(some.rates, whole.rates[..., part])
        for side in robot.legs:
            np.testing.assert_array_equal(some.legs[side], whole.legs[side][part])
    for before, after in zip(inputs, [position, rpy, templates, target, *legs.values()]):
        np.testing.assert_array_equal(before, after)  # the inputs are left as they were


def test_a_sample_out_of_reach_is_reported_not_converged(biped130, walk_pattern):
    position, rpy, soles, templates, target, legs = _problem(biped130, walk_pattern, np.arange(0, 40))
    target = target.copy()
    target[7] += 0.2  # the CoM 20 cm higher: beyond the straight legs
    held = hold_height(biped130, position, rpy, soles, templates, target, legs)
    assert not held.converged()[7]
    assert held.converged()[np.arange(40) != 7].all()
    assert held.residual[7] > TOLERANCE


def test_models_without_batched_kinematics_are_refused(biped130, monkeypatch):
    from gaitfix.kinematics import leg_masses as module
    from gaitfix.kinematics.tree import UnsupportedModel

    assert for_robot(biped130) is not None
    monkeypatch.setattr(module, "for_robot", lambda robot: None)
    with pytest.raises(UnsupportedModel, match="no batched kinematics"):
        module.LegMasses(biped130)
