"""Batched rotations and rigid motions against Pinocchio's one-at-a-time functions."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from references import free_flyer_difference, log3, log6, matrix_rpy, quaternion_matrix

from gaitfix.geometry.lie import free_flyer_steps_columns, matrix_quaternion, rpy_matrix, sin_cos

EPS = np.finfo(float).eps  # 2.2e-16


@pytest.mark.parametrize("scale", [1.0, 1e-2, 1e-4, 1e-6, 1e-9, 0.0])
def test_log6_matches_pinocchio_from_large_to_zero_motions(scale):
    rng = np.random.default_rng(int(scale * 1e9) % 1000)
    motions = [pin.exp6(pin.Motion(rng.normal(size=6) * scale)) for _ in range(50)]
    rotation = np.array([m.rotation for m in motions])
    translation = np.array([m.translation for m in motions])
    expected = [pin.log6(m).vector for m in motions]
    np.testing.assert_allclose(log6(rotation, translation), expected, rtol=0, atol=1e-12)
    np.testing.assert_allclose(log3(rotation)[0], [pin.log3(r) for r in rotation], rtol=0, atol=1e-12)


def test_free_flyer_difference_is_pinocchios():
    rng = np.random.default_rng(0)
    model = pin.Model()
    model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "root")
    q0 = np.array([pin.SE3ToXYZQUAT(pin.SE3.Random()) for _ in range(50)])
    q1 = np.array([pin.integrate(model, q, rng.normal(size=6) * 0.05) for q in q0])
    expected = [pin.difference(model, a, b) for a, b in zip(q0, q1)]
    np.testing.assert_allclose(free_flyer_difference(q0, q1), expected, rtol=0, atol=1e-12)
    steps = free_flyer_steps_columns(np.ascontiguousarray(np.concatenate([q0, q1]).T), len(q0))  # q0[k] to q1[k]
    np.testing.assert_allclose(steps.T, expected, rtol=0, atol=1e-12)


def test_rpy_and_quaternion_conversions_are_pinocchios():
    rng = np.random.default_rng(1)
    rpy = rng.uniform(-3.1, 3.1, size=(200, 3))
    rpy[:20] *= 1e-3  # near the identity (the positive-trace branch)
    matrices = np.array([pin.rpy.rpyToMatrix(r) for r in rpy])
    np.testing.assert_allclose(rpy_matrix(rpy), matrices, rtol=0, atol=1e-14)
    quaternions = matrix_quaternion(matrices)
    np.testing.assert_allclose(quaternions, [pin.Quaternion(m).coeffs() for m in matrices], rtol=0, atol=1e-14)
    np.testing.assert_allclose(quaternion_matrix(quaternions), matrices, rtol=0, atol=1e-14)
    upright = matrices[np.abs(rpy_of(matrices)[:, 1]) < 1.5]  # away from gimbal lock
    np.testing.assert_allclose(matrix_rpy(upright), rpy_of(upright), rtol=0, atol=1e-14)
    np.testing.assert_allclose(rpy_matrix(matrix_rpy(upright)), upright, rtol=0, atol=1e-14)


def rpy_of(matrices: np.ndarray) -> np.ndarray:
    return np.array([pin.rpy.matrixToRpy(m) for m in matrices])


def test_sin_cos_is_numpys_to_rounding_and_elementwise():
    rng = np.random.default_rng(11)
    angles = np.concatenate([rng.uniform(-7.0, 7.0, 20000), rng.uniform(-1e-6, 1e-6, 1000),
                             [0.0, -0.0, np.pi, -np.pi, 0.5 * np.pi, -0.5 * np.pi, 2 * np.pi]])
    sin, cos = sin_cos(angles)
    # The half-angle formula's three roundings and tan's error (< 1 ulp) keep it within 2.5 ε of the exact
    # values, np.sin and np.cos are within 1 ulp of them (1 ε at |value| < 1): 4 ε. Measured: 1 ε, with and
    # without numpy's AVX2 code (NPY_DISABLE_CPU_FEATURES); a float32 tan would be 1e-8 away.
    np.testing.assert_allclose(sin, np.sin(angles), rtol=0, atol=4 * EPS)
    np.testing.assert_allclose(cos, np.cos(angles), rtol=0, atol=4 * EPS)
    assert (sin[-7], cos[-7]) == (0.0, 1.0)
    for start, length in ((0, 1), (3, 5), (17, 100), (5, 1001)):  # a value's result, whatever the array around it
        part = sin_cos(angles[start:start + length].copy())
        np.testing.assert_array_equal(part[0], sin[start:start + length])
        np.testing.assert_array_equal(part[1], cos[start:start + length])
    np.testing.assert_array_equal(sin_cos(angles.reshape(-1, 7))[0], sin.reshape(-1, 7))
