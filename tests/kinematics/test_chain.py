"""One chain's pose and LOCAL Jacobian (the legs' IK) against Pinocchio, sample by sample, to 1e-12; stacked
chains and the batched IK built on them, bit for bit."""

from __future__ import annotations

import copy

import numpy as np
import pinocchio as pin
import pytest
from kinematic_models import SAMPLES, odd_axes_model
from references import forward

from gaitfix.kinematics.chain import ChainKinematics, stack_chains
from gaitfix.kinematics.ik import LegIK, leg_ik
from gaitfix.kinematics.standard_posture import standard_posture
from gaitfix.kinematics.tree import BatchKinematics


@pytest.fixture(scope="module")
def odd_model():
    return odd_axes_model()


@pytest.mark.slow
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
        rotation, origin, jacobian = forward(chain, angles)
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
    start = standard_posture(biped130).q[leg.idx_q]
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


def test_a_samples_pose_does_not_depend_on_the_others(biped130):
    """Bit for bit, whatever the batch around a sample (the pipeline's windows rely on it)."""
    rng = np.random.default_rng(6)
    leg = biped130.legs["left"]
    chain = LegIK(biped130, "left").chain()
    angles = np.ascontiguousarray((standard_posture(biped130).q[leg.idx_q] + rng.uniform(-0.3, 0.3, (997, 6))).T)
    whole = chain.pose(angles)
    for part in (slice(0, 1), slice(7, 8), slice(1, 500), slice(990, 997)):
        some = chain.pose(np.ascontiguousarray(angles[:, part]))
        for name in ("rotations", "origins", "axes", "frame_rotation", "frame_origin", "jacobian"):
            np.testing.assert_array_equal(getattr(some, name), getattr(whole, name)[..., part], err_msg=name)


def test_stacked_legs_pose_each_column_as_its_own_leg(biped130):
    """Mirrored legs stack (they differ in the hips' placements only); any column order, bit for bit."""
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
