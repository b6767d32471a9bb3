"""gaitfix.visuals.urdf_primitives: a mesh URDF travels as boxes of its meshes' bounds."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pytest
import trimesh
from robots import copy_biped130

from gaitfix.geometry.lie import rpy_matrix
from gaitfix.model import load_robot
from gaitfix.visuals.urdf_primitives import primitive_urdf


def test_a_urdf_without_meshes_is_kept(biped130):
    assert primitive_urdf(biped130) == biped130.config.urdf.read_text()


def test_meshes_become_their_bounding_boxes(tmp_path):
    mesh = trimesh.creation.box(extents=(0.1, 0.2, 0.3))
    mesh.apply_translation((0.05, -0.02, 0.1))
    mesh.export(tmp_path / "part.stl")

    def edit(tree):
        link = next(link for link in tree.getroot().iter("link") if link.get("name") == "torso")
        visual = link.find("visual")
        visual.find("origin").set("rpy", "0 0 1.5707963267948966")
        geometry = visual.find("geometry")
        for child in list(geometry):
            geometry.remove(child)
        ET.SubElement(geometry, "mesh", filename="part.stl", scale="2 2 2")
        ET.SubElement(ET.SubElement(ET.SubElement(link, "collision"), "geometry"), "mesh", filename="part.stl")
        missing = ET.SubElement(ET.SubElement(link, "visual"), "geometry")
        ET.SubElement(missing, "mesh", filename="package://nowhere/gone.stl")

    robot = load_robot(copy_biped130(tmp_path, edit))
    original = ET.parse(robot.config.urdf).getroot()
    before = next(v for v in next(l for l in original.iter("link") if l.get("name") == "torso").findall("visual"))
    xyz = np.array([float(v) for v in before.find("origin").get("xyz").split()])
    before_collisions = next(l for l in original.iter("link") if l.get("name") == "torso").findall("collision")
    text = primitive_urdf(robot)
    torso = next(link for link in ET.fromstring(text).iter("link") if link.get("name") == "torso")
    assert "<mesh" not in text
    [visual] = torso.findall("visual")  # the missing mesh's visual dropped
    assert len(torso.findall("collision")) == len(before_collisions) - 1  # the mesh one dropped
    size = [float(v) for v in visual.find("geometry/box").get("size").split()]
    np.testing.assert_allclose(size, [0.2, 0.4, 0.6], atol=1e-12)
    centre = xyz + rpy_matrix(np.array([[0.0, 0.0, np.pi / 2]]))[0] @ (np.array([0.05, -0.02, 0.1]) * 2)
    np.testing.assert_allclose([float(v) for v in visual.find("origin").get("xyz").split()], centre, atol=1e-12)


@pytest.mark.slow
def test_talos_travels_without_meshes(tmp_path):
    from test_other_robots import example_robot_data_dir, talos_toml

    robots = example_robot_data_dir()
    if robots is None:
        pytest.skip("example-robot-data is not installed")
    config = tmp_path / "talos.toml"
    config.write_text(talos_toml(robots))
    text = primitive_urdf(load_robot(config))
    assert "<mesh" not in text and text.count("<box") > 20
