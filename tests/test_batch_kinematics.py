"""Batched kinematics against Pinocchio, sample by sample, to 1e-12."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from gaitfix.robot.batch_kinematics import BatchKinematics, ChainKinematics, UnsupportedModel, for_robot
from gaitfix.robot.ik import LegIK
from gaitfix.robot.lie import sin_cos

SAMPLES = 60


def random_states(model: pin.Model, rng, n: int = SAMPLES) -> tuple[np.ndarray, np.ndarray]:
    """Configurations (n, nq) with unit quaternions (and unit (cos, sin) of continuous joints), velocities (n, nv)."""
    q = np.array([pin.randomConfiguration(model, -1.5 * np.ones(model.nq), 1.5 * np.ones(model.nq))
                  for _ in range(n)])
    return q, rng.normal(size=(n, model.nv))


def odd_axes_model() -> pin.Model:
    """A free-flying tree with unaligned revolute, prismatic and continuous joints, rotated placements, branches."""
    rng = np.random.default_rng(7)
    model = pin.Model()
    root = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "root")
    joints = [root]
    kinds = [lambda a: pin.JointModelRevoluteUnaligned(*a), lambda a: pin.JointModelPrismaticUnaligned(*a),
             lambda a: pin.JointModelRY(), lambda a: pin.JointModelRUBZ()]
    for i in range(9):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        parent = joints[[0, 1, 2, 1, 4, 0, 6, 7, 3][i]]
        placement = pin.SE3(pin.rpy.rpyToMatrix(rng.uniform(-1, 1, 3)), rng.uniform(-0.3, 0.3, 3))
        joint = model.addJoint(parent, kinds[i % 4](axis), placement, f"j{i}")
        inertia = pin.Inertia(rng.uniform(0.5, 2.0), rng.uniform(-0.1, 0.1, 3),
                              np.diag(rng.uniform(0.01, 0.1, 3)) + 0.002)
        model.appendBodyToJoint(joint, inertia, pin.SE3.Identity())
        joints.append(joint)
    model.appendBodyToJoint(root, pin.Inertia.Random(), pin.SE3.Identity())
    return model


@pytest.fixture(scope="module")
def odd_model():
    return odd_axes_model()


def twin_chains_model() -> pin.Model:
    """A free flyer with two chains alike but for their first placements' translations (mirrored: stacked, as one
    joint over both chains' samples side by side) of unaligned revolute, prismatic and continuous joints."""
    rng = np.random.default_rng(9)
    model = pin.Model()
    root = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "root")
    model.appendBodyToJoint(root, pin.Inertia.Random(), pin.SE3.Identity())
    kinds = [lambda a: pin.JointModelRevoluteUnaligned(*a), lambda a: pin.JointModelPrismaticUnaligned(*a),
             lambda a: pin.JointModelRUBZ(), lambda a: pin.JointModelRX()]
    axes = [a / np.linalg.norm(a) for a in rng.normal(size=(4, 3))]
    placements = [pin.SE3(pin.rpy.rpyToMatrix(rng.uniform(-1, 1, 3)), rng.uniform(-0.3, 0.3, 3)) for _ in range(4)]
    inertias = [pin.Inertia(rng.uniform(0.5, 2.0), rng.uniform(-0.1, 0.1, 3), np.diag(rng.uniform(0.01, 0.1, 3)))
                for _ in range(4)]
    for side in (1.0, -1.0):
        parent = root
        for i in range(4):
            placement = pin.SE3(placements[i].rotation, placements[i].translation * [1.0, side, 1.0] if i == 0
                                else placements[i].translation)
            parent = model.addJoint(parent, kinds[i](axes[i]), placement, f"j{i}_{side:+.0f}")
            model.appendBodyToJoint(parent, inertias[i], pin.SE3.Identity())
    return model


def centred_model() -> pin.Model:
    """:func:`odd_axes_model` with every body's CoM at its joint's origin and diagonal inertias (the
    batched sums leave out the terms that are zero in every body: here all the levers')."""
    model = odd_axes_model()
    for j in range(1, model.njoints):
        inertia = model.inertias[j]
        model.inertias[j] = pin.Inertia(inertia.mass, np.zeros(3), np.diag(np.diag(inertia.inertia)))
    return model


def test_centre_of_mass_and_centroidal_momentum_match_pinocchio(biped130, odd_model):
    rng = np.random.default_rng(1)
    for model in (biped130.model, odd_model, centred_model(), twin_chains_model()):
        data, batch = model.createData(), BatchKinematics(model)
        q, v = random_states(model, rng)
        com, angular = batch.centroidal(q, v)
        expected = [pin.computeCentroidalMomentum(model, data, qk, vk).angular.copy() for qk, vk in zip(q, v)]
        expected_com = [pin.centerOfMass(model, data, qk).copy() for qk in q]
        np.testing.assert_allclose(angular, expected, rtol=0, atol=1e-12)
        np.testing.assert_allclose(com, expected_com, rtol=0, atol=1e-12)
        np.testing.assert_allclose(batch.com(q), expected_com, rtol=0, atol=1e-12)


def test_joint_and_frame_placements_match_pinocchio(biped130, odd_model):
    rng = np.random.default_rng(2)
    for model in (biped130.model, odd_model, twin_chains_model()):
        data, batch = model.createData(), BatchKinematics(model)
        q, _ = random_states(model, rng)
        rotations, origins = batch.placements(q)
        frame = model.nframes - 1
        frame_rotation, frame_origin = batch.frame_placement(rotations, origins, frame)
        for k, qk in enumerate(q):
            pin.framesForwardKinematics(model, data, qk)
            for j in range(1, model.njoints):
                np.testing.assert_allclose(rotations[j][k], data.oMi[j].rotation, rtol=0, atol=1e-12)
                np.testing.assert_allclose(origins[j][k], data.oMi[j].translation, rtol=0, atol=1e-12)
            np.testing.assert_allclose(frame_rotation[k], data.oMf[frame].rotation, rtol=0, atol=1e-12)
            np.testing.assert_allclose(frame_origin[k], data.oMf[frame].translation, rtol=0, atol=1e-12)


def test_chain_pose_and_local_jacobian_match_pinocchio(biped130, odd_model):
    """The biped's legs, and a chain of unaligned revolute and prismatic joints below a fixed one."""
    rng = np.random.default_rng(3)
    chains = [(biped130.model, leg.joint_ids, leg.sole_frame, biped130.nominal_q) for leg in biped130.legs.values()]
    odd_frame = odd_model.addFrame(pin.Frame("tip", 8, 0, pin.SE3.Random(), pin.FrameType.OP_FRAME))
    chains.append((odd_model, (7, 8), odd_frame, pin.neutral(odd_model)))
    for model, ids, frame, reference in chains:
        data = model.createData()
        chain = ChainKinematics(BatchKinematics(model), ids, frame, reference)
        angles = rng.uniform(-1.2, 1.2, size=(SAMPLES, len(ids)))
        rotation, origin, jacobian = chain.forward(angles)
        vectors = rng.normal(size=(3, len(ids)))
        pose = chain.pose(np.ascontiguousarray(angles.T), vectors=vectors)  # samples last
        some = chain.pose(np.ascontiguousarray(angles.T), rotations=(len(ids) - 1,))
        idx_q = [model.idx_qs[j] for j in ids]
        idx_v = [model.idx_vs[j] for j in ids]
        for k in range(SAMPLES):
            q = reference.copy()
            q[:7] = (0, 0, 0, 0, 0, 0, 1)
            q[idx_q] = angles[k]
            pin.computeJointJacobians(model, data, q)
            pin.updateFramePlacements(model, data)
            expected = pin.getFrameJacobian(model, data, frame, pin.LOCAL)[:, idx_v]
            np.testing.assert_allclose(rotation[k], data.oMf[frame].rotation, rtol=0, atol=1e-12)
            np.testing.assert_allclose(origin[k], data.oMf[frame].translation, rtol=0, atol=1e-12)
            np.testing.assert_allclose(jacobian[k], expected, rtol=0, atol=1e-12)
            for i, j in enumerate(ids):
                placement = data.oMi[j]
                np.testing.assert_allclose(pose.rotations[:, :, i, k], placement.rotation, rtol=0, atol=1e-12)
                np.testing.assert_allclose(pose.origins[:, i, k], placement.translation, rtol=0, atol=1e-12)
                np.testing.assert_allclose(pose.vectors[:, i, k], placement.rotation @ vectors[:, i], rtol=0, atol=1e-12)
                axis = pin.getJointJacobian(model, data, j, pin.WORLD)[:, model.idx_vs[j]]
                np.testing.assert_allclose(pose.axes[:, i, k], axis[3:] if np.any(axis[3:]) else axis[:3],
                                           rtol=0, atol=1e-12)
            assert some.kept == (len(ids) - 1,)
            np.testing.assert_array_equal(some.rotations[:, :, 0, k], pose.rotations[:, :, -1, k])


def test_batched_ik_takes_the_same_newton_steps_as_one_sample_at_a_time(biped130):
    """Same guesses, same iterations and angles as LegIK.solve; polished, the residual is at rounding."""
    ik, leg = LegIK(biped130, "left"), biped130.legs["left"]
    rng = np.random.default_rng(4)
    start = biped130.standard.q[leg.idx_q]
    guesses = start + rng.uniform(-0.3, 0.3, size=(40, 6))
    targets = [biped130.sole_in_body(_with_leg(biped130, leg, start + rng.uniform(-0.4, 0.4, 6)), "left")
               for _ in range(40)]
    rotation = np.array([t.rotation for t in targets])
    translation = np.array([t.translation for t in targets])
    plain = ik.solve_many(rotation, translation, guesses, polish=False)
    for k, target in enumerate(targets):
        one = ik.solve(target, guesses[k])
        assert plain.iterations[k] == one.iterations
        # each step solves J Δθ = e: rounding (1e-16) grows by the condition of J over the steps
        np.testing.assert_allclose(plain.angles[k], one.angles, rtol=0, atol=1e-10)
    polished = ik.solve_many(rotation, translation, guesses)
    assert polished.converged.all()
    for k, target in enumerate(targets):
        assert ik.solve(target, polished.angles[k]).residual < 1e-13


def _with_leg(robot, leg, angles) -> np.ndarray:
    q = robot.nominal_q.copy()
    q[leg.idx_q] = angles
    return q


def test_models_with_other_joints_are_refused_and_supported_ones_cached(biped130):
    model = pin.Model()
    root = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "root")
    model.addJoint(root, pin.JointModelSpherical(), pin.SE3.Identity(), "ball")
    with pytest.raises(UnsupportedModel, match="ball"):
        BatchKinematics(model)
    with pytest.raises(UnsupportedModel, match="free flyer"):
        BatchKinematics(pin.buildSampleModelManipulator())
    assert for_robot(biped130) is for_robot(biped130)


def test_a_samples_result_does_not_depend_on_the_others(biped130, odd_model):
    """Bit for bit, whatever the batch around a sample (the pipeline's windows rely on it)."""
    rng = np.random.default_rng(6)
    leg = biped130.legs["left"]
    chain = LegIK(biped130, "left").chain()
    angles = np.ascontiguousarray((biped130.standard.q[leg.idx_q] + rng.uniform(-0.3, 0.3, (997, 6))).T)
    whole = chain.pose(angles)
    for model in (biped130.model, odd_model, twin_chains_model()):
        batch = BatchKinematics(model)
        q, v = random_states(model, rng, 97)
        com, angular = batch.centroidal(q, v)
        for part in (slice(0, 1), slice(3, 4), slice(5, 38), slice(90, 97)):
            part_com, part_angular = batch.centroidal(q[part], v[part])
            np.testing.assert_array_equal(part_com, com[part])
            np.testing.assert_array_equal(part_angular, angular[part])
    for part in (slice(0, 1), slice(7, 8), slice(1, 500), slice(990, 997)):
        some = chain.pose(np.ascontiguousarray(angles[:, part]))
        for name in ("rotations", "origins", "axes", "frame_rotation", "frame_origin", "jacobian"):
            np.testing.assert_array_equal(getattr(some, name), getattr(whole, name)[..., part], err_msg=name)


def test_joints_alike_are_stacked_and_give_the_same_bits_as_one_by_one(biped130):
    """The whole-tree passes stack the mirrored legs and arms (and the twin chains), slots in breadth-first
    order, and every joint's placement is the one the joint-by-joint recursion gives, bit for bit."""
    stacks = for_robot(biped130)._stacks
    assert [s.members for s in stacks.stacks][:4] == [(2, 8), (14,), (15, 18), (3, 9)]
    twin = BatchKinematics(twin_chains_model())
    assert [s.members for s in twin._stacks.stacks] == [(2, 6), (3, 7), (4, 8), (5, 9)]
    for batch in (for_robot(biped130), twin):
        q, _ = random_states(batch.model, np.random.default_rng(10), 50)
        rotations, origins = batch.placements_columns(q)
        columns = np.ascontiguousarray(q.T)
        for j in range(2, batch.njoints):  # each joint alone from its parent's placement
            angle = batch.angle(columns.T, j)
            parent, out = batch.parents[j], (np.empty((3, 3, len(q))), np.empty((3, len(q))))
            alone = batch.child_columns(j, rotations[:, :, parent], origins[:, parent], angle, out, sin_cos(angle))
            np.testing.assert_array_equal(alone[0], rotations[:, :, j])
            np.testing.assert_array_equal(alone[1], origins[:, j])


def test_stacked_legs_pose_each_column_as_its_own_leg(biped130):
    """Mirrored legs stack (they differ in the hips' placements only); any column order, bit for bit."""
    import copy

    from gaitfix.robot.batch_kinematics import stack_chains
    from gaitfix.robot.ik import leg_ik

    chains = [leg_ik(biped130, side).chain() for side in biped130.legs]
    stacked = stack_chains(chains)
    assert stacked is not None and stacked.parts == 2 and list(stacked.translations) == [0]
    rng = np.random.default_rng(8)
    which = rng.integers(0, 2, 300)
    angles = rng.uniform(-0.6, 0.6, (6, 300))
    pose = stacked.pose(angles, chains=which)
    for p, chain in enumerate(chains):
        alone = chain.pose(angles[:, which == p])
        for field in ("rotations", "origins", "axes", "frame_rotation", "frame_origin", "jacobian"):
            np.testing.assert_array_equal(getattr(pose, field)[..., which == p], getattr(alone, field))
    other = copy.copy(chains[1])
    other.frame_translation = other.frame_translation + 0.01  # a different sole frame: no stack
    assert stack_chains([chains[0], other]) is None
