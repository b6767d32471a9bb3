"""Models and random states shared by the kinematics tests (tests/kinematics/test_tree.py, test_joint_stacks.py,
test_chain.py)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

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
