"""Batched kinematics of the whole tree (placements, CoM, centroidal momentum) against Pinocchio, sample by
sample, to 1e-12."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from kinematic_models import centred_model, odd_axes_model, random_states, twin_chains_model
from references import frame_placement, placements

from gaitfix.kinematics.tree import BatchKinematics, UnsupportedModel, for_robot


@pytest.fixture(scope="module")
def odd_model():
    return odd_axes_model()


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


@pytest.mark.slow
def test_joint_and_frame_placements_match_pinocchio(biped130, odd_model):
    rng = np.random.default_rng(2)
    for model in (biped130.model, odd_model, twin_chains_model()):
        data, batch = model.createData(), BatchKinematics(model)
        q, _ = random_states(model, rng)
        rotations, origins = placements(batch, q)
        frame = model.nframes - 1
        frame_rotation, frame_origin = frame_placement(batch, rotations, origins, frame)
        for k, qk in enumerate(q):
            pin.framesForwardKinematics(model, data, qk)
            for j in range(1, model.njoints):
                np.testing.assert_allclose(rotations[j][k], data.oMi[j].rotation, rtol=0, atol=1e-12)
                np.testing.assert_allclose(origins[j][k], data.oMi[j].translation, rtol=0, atol=1e-12)
            np.testing.assert_allclose(frame_rotation[k], data.oMf[frame].rotation, rtol=0, atol=1e-12)
            np.testing.assert_allclose(frame_origin[k], data.oMf[frame].translation, rtol=0, atol=1e-12)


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
    for model in (biped130.model, odd_model, twin_chains_model()):
        batch = BatchKinematics(model)
        q, v = random_states(model, rng, 97)
        com, angular = batch.centroidal(q, v)
        for part in (slice(0, 1), slice(3, 4), slice(5, 38), slice(90, 97)):
            part_com, part_angular = batch.centroidal(q[part], v[part])
            np.testing.assert_array_equal(part_com, com[part])
            np.testing.assert_array_equal(part_angular, angular[part])
