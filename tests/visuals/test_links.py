"""gaitfix.visuals.links and the /robot/tf channel: every URDF link, composed from world, is Pinocchio's FK."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest
from foxglove_messages import decoded_messages

from gaitfix.kinematics.trajectory import joint_trajectory
from gaitfix.visuals.channels import ROBOT_TF_TOPIC, write_visual_pattern
from gaitfix.visuals.links import WORLD, link_tree


@pytest.fixture(scope="module")
def walk_file(biped130, walk_pattern, tmp_path_factory):
    path = tmp_path_factory.mktemp("visuals") / "walk.mcap"
    write_visual_pattern(walk_pattern, path, biped130, {"robot": biped130.name})
    return path


def test_links_are_the_urdf_links(biped130):
    tree = link_tree(biped130)
    urdf = ET.parse(biped130.config.urdf).getroot()
    assert set(tree.names) == {link.get("name") for link in urdf.iter("link")}
    assert tree.parents.count(WORLD) == 1
    children = {joint.find("child").get("link"): joint.find("parent").get("link") for joint in urdf.iter("joint")}
    for name, parent in zip(tree.names, tree.parents):
        assert children.get(name, WORLD) == parent  # the URDF's own tree
        if parent != WORLD:
            assert tree.names.index(parent) < tree.names.index(name)


def test_transforms_equal_pinocchio_fk(biped130, walk_pattern, walk_file):
    messages = decoded_messages(walk_file)[ROBOT_TF_TOPIC]
    assert len(messages) == len(walk_pattern)
    q = joint_trajectory(biped130, walk_pattern)  # the same leg IK as everything else
    tree, data = link_tree(biped130), biped130.model.createData()
    rows = np.random.default_rng(19).choice(len(walk_pattern), 40, replace=False)
    for k in rows.tolist():
        log_time, message = messages[k]
        assert log_time == round(walk_pattern.t[k] * 1e9)
        pin.framesForwardKinematics(biped130.model, data, q[k])
        world = {WORLD: pin.SE3.Identity()}
        for transform in message.transforms:
            t, r = transform.translation, transform.rotation
            assert transform.timestamp.seconds * 10**9 + transform.timestamp.nanos == log_time
            world[transform.child_frame_id] = world[transform.parent_frame_id] * pin.XYZQUATToSE3(
                np.array([t.x, t.y, t.z, r.x, r.y, r.z, r.w]))
        for name, frame in zip(tree.names, tree.frames):
            assert np.abs(world[name].translation - data.oMf[frame].translation).max() < 1e-9
            assert np.abs(world[name].rotation - data.oMf[frame].rotation).max() < 1e-9


def test_joint_steps_equal_relative_world_poses(biped130, walk_pattern):
    """The joints' transforms (the batched path) and the relative world poses (the fallback) agree."""
    from gaitfix.geometry.lie import quaternion_matrix_columns
    from gaitfix.visuals.links import _from_world_poses, link_steps, link_transforms

    assert link_steps(biped130) is not None
    q = joint_trajectory(biped130, walk_pattern.rows(0, 300))
    (t1, q1), (t2, q2) = link_transforms(biped130, q), _from_world_poses(biped130, q)
    np.testing.assert_allclose(t1, t2, atol=1e-12)
    for link in range(t1.shape[1]):
        np.testing.assert_allclose(quaternion_matrix_columns(q1[:, link].T), quaternion_matrix_columns(q2[:, link].T),
                                   atol=1e-12)
