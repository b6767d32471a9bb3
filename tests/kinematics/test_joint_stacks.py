"""Joints alike stacked (the mirrored legs and arms) in the whole-tree passes: the same bits as joint by joint."""

from __future__ import annotations

import numpy as np
from kinematic_models import random_states, twin_chains_model

from gaitfix.geometry.lie import sin_cos
from gaitfix.kinematics.tree import BatchKinematics, for_robot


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
