"""The URDF that travels with an MCAP: as it is, or with each mesh visual replaced by its bounding box.

Foxglove's URDF layer, given the URDF on a topic, cannot open ``package://`` or relative mesh files
that are not on the viewer's machine. So a URDF whose visuals are meshes travels mesh-free: each
``<visual>``'s ``<mesh>`` becomes the ``<box>`` of the mesh's axis-aligned bounds ``[lo, hi]`` (its
``scale`` applied, in the mesh's own frame), centred by moving the visual's origin:

    size = (hi − lo) · scale,     xyz' = xyz + R(rpy) ((hi + lo) / 2 · scale),     rpy' = rpy

A mesh that cannot be found or read is left out (its visual dropped); collision meshes are dropped
(the layer draws visuals). A URDF without meshes is kept byte for byte.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from functools import lru_cache
from pathlib import Path

import numpy as np

from gaitfix.errors import ConfigError
from gaitfix.geometry.lie import rpy_matrix
from gaitfix.model.config import resolve_package_uri


def mesh_path(filename: str, urdf: Path, package_dirs: tuple[Path, ...]) -> Path | None:
    """Where a ``<mesh filename>`` is (``package://``, ``file://`` or relative to the URDF), or None."""
    if filename.startswith("package://"):
        try:
            return resolve_package_uri(filename, package_dirs, str(urdf))
        except ConfigError:
            return None
    path = Path(filename.removeprefix("file://"))
    path = path if path.is_absolute() else urdf.parent / path
    return path if path.is_file() else None


def _bounds(path: Path) -> np.ndarray | None:
    """The mesh's bounds (2, 3) [its units], or None when trimesh cannot read it."""
    import trimesh

    try:
        bounds = trimesh.load(path, force="mesh").bounds
    except Exception:  # trimesh raises many types for unreadable or unsupported files
        return None
    return None if bounds is None else np.asarray(bounds, dtype=float)


@lru_cache(maxsize=8)
def primitive_urdf(robot) -> str:
    """The robot's URDF text with its mesh visuals as boxes (module docstring; cached: meshes are read once)."""
    urdf = Path(robot.config.urdf)
    text = urdf.read_text(encoding="utf-8")
    tree = ET.ElementTree(ET.fromstring(text))
    visuals = [(link, visual) for link in tree.iter("link") for visual in link.findall("visual")
               if visual.find("geometry/mesh") is not None]
    collisions = [(link, collision) for link in tree.iter("link") for collision in link.findall("collision")
                  if collision.find("geometry/mesh") is not None]
    if not visuals and not collisions:
        return text
    for link, collision in collisions:
        link.remove(collision)
    for link, visual in visuals:
        geometry = visual.find("geometry")
        mesh = geometry.find("mesh")
        path = mesh_path(mesh.get("filename", ""), urdf, tuple(robot.config.package_dirs))
        bounds = None if path is None else _bounds(path)
        if bounds is None:
            link.remove(visual)
            continue
        scale = np.broadcast_to(np.array([float(v) for v in mesh.get("scale", "1 1 1").split()]), 3)
        origin = visual.find("origin")
        if origin is None:
            origin = ET.SubElement(visual, "origin")
        xyz = np.array([float(v) for v in origin.get("xyz", "0 0 0").split()])
        rpy = np.array([float(v) for v in origin.get("rpy", "0 0 0").split()])
        centre = (bounds[0] + bounds[1]) / 2 * scale
        origin.set("xyz", " ".join(repr(v) for v in (xyz + rpy_matrix(rpy[None])[0] @ centre).tolist()))
        origin.set("rpy", " ".join(repr(v) for v in rpy.tolist()))
        geometry.remove(mesh)
        ET.SubElement(geometry, "box", size=" ".join(repr(v) for v in np.abs((bounds[1] - bounds[0]) * scale).tolist()))
    return ET.tostring(tree.getroot(), encoding="unicode")
