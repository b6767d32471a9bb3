"""The body frame: x forward, z up, whatever the axes of the URDF's root link.

A pattern gives the pose of the *body frame* (docs/gait-pattern.md, "Frames and units": x forward, y left,
z up at the standard posture). Most URDFs draw their root link that way; some
do not (iCub's root link has x backward, y right). The config's
``robot.body_rpy`` is the body frame's rotation in the root link's frame,
``R_root_body`` (roll, pitch, yaw like ``sole_rpy``), so that

    placement of the root link = placement of the body frame · R_root_body⁻¹.

It is applied once, to the URDF itself, before Pinocchio or MuJoCo read it:
:func:`add_body_frame` inserts a link :data:`BODY_LINK` (no mass) above the
link the floating root moves, joined to it by a fixed joint whose origin is
``R_root_body⁻¹``. Pinocchio merges fixed joints into their parent, so the
free-flyer's frame is the body frame and every consumer (IK, dynamics,
generate, report, compensate) works in it unchanged; MuJoCo's free joint sits
on the new body the same way. With ``body_rpy`` zero the URDF is read as it is.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from gaitfix.errors import ConfigError
from gaitfix.model.urdf_check import check_model, check_urdf
from gaitfix.native_stderr import quiet_native

BODY_LINK = "gaitfix_body"
"""Name of the massless link carrying the body frame."""
BODY_JOINT = "gaitfix_body_joint"
"""Name of the fixed joint from :data:`BODY_LINK` to the root link."""


def body_rotation(rpy) -> np.ndarray:
    """``R_root_body`` of a config's ``body_rpy`` [rad], shape (3, 3)."""
    return pin.rpy.rpyToMatrix(np.asarray(rpy, dtype=float))


def is_identity(rpy) -> bool:
    """Whether ``body_rpy`` leaves the root link's axes as the body frame's."""
    return not np.any(np.asarray(rpy, dtype=float))


def moving_link(robot: ET.Element) -> str:
    """The link a floating root moves: the URDF's root link, or the child of its floating joint.

    Raises:
        ConfigError: no link that is nobody's child.
    """
    joints = list(robot.findall("joint"))
    children = {j.find("child").get("link") for j in joints if j.find("child") is not None}
    roots = [link.get("name") for link in robot.findall("link") if link.get("name") not in children]
    if not roots:
        raise ConfigError("the URDF has no root link (every link is a joint's child)")
    floating = [j for j in joints if j.get("type") == "floating" and j.find("parent").get("link") == roots[0]]
    return floating[0].find("child").get("link") if floating else roots[0]


def add_body_frame(robot: ET.Element, rpy) -> None:
    """Insert the body frame above the moving link of the URDF element ``robot`` (in place).

    The new link :data:`BODY_LINK` takes the moving link's place (the floating
    joint's child, if any); :data:`BODY_JOINT` carries the moving link at
    ``R_root_body⁻¹`` from it.
    """
    root = moving_link(robot)
    for joint in robot.findall("joint"):
        child = joint.find("child")
        if child.get("link") == root:
            child.set("link", BODY_LINK)
    ET.SubElement(robot, "link", name=BODY_LINK)
    joint = ET.SubElement(robot, "joint", name=BODY_JOINT, type="fixed")
    ET.SubElement(joint, "parent", link=BODY_LINK)
    ET.SubElement(joint, "child", link=root)
    root_in_body = pin.rpy.matrixToRpy(body_rotation(rpy).T)
    ET.SubElement(joint, "origin", xyz="0 0 0", rpy=" ".join(repr(float(v)) for v in root_in_body))


def parse_urdf(path) -> ET.ElementTree:
    """The URDF file ``path`` as an XML tree.

    Raises:
        ConfigError: unreadable file or XML (source: the URDF's path).
    """
    try:
        return ET.parse(path)
    except (OSError, ET.ParseError) as exc:
        raise ConfigError(f"cannot read the URDF: {exc}", str(path)) from None


@dataclass(frozen=True)
class CheckedUrdf:
    """A URDF file read and checked once (:func:`read_urdf`), to build Pinocchio models of.

    Attributes:
        path: The file.
        text: The URDF's text with the body frame added, or None: the file as it is (``rpy`` zero).
        inertias: Per link its inertia, as :func:`gaitfix.model.urdf_check.check_urdf` read it.
    """

    path: Path
    text: str | None
    inertias: dict

    def build(self, *root_joint) -> pin.Model:
        """Pinocchio's model (with ``root_joint``, e.g. ``pin.JointModelFreeFlyer()``), checked against the
        XML (:func:`gaitfix.model.urdf_check.check_model`); urdfdom's messages are captured, not printed
        (:func:`gaitfix.native_stderr.quiet_native`).

        Raises:
            ConfigError: Pinocchio failing or urdfdom complaining, a model that is not the XML's (source:
                the URDF's path).
        """
        def build() -> pin.Model:
            if self.text is None:
                return pin.buildModelFromUrdf(str(self.path), *root_joint)
            return pin.buildModelFromXML(self.text, *root_joint)

        model = quiet_native(build, "Pinocchio cannot read the URDF", str(self.path))
        check_model(model, self.inertias, str(self.path))
        return model


def read_urdf(path, rpy) -> CheckedUrdf:
    """The URDF file ``path``, its XML checked (:func:`gaitfix.model.urdf_check.check_urdf`), with the body
    frame of ``rpy`` added when not zero (:func:`add_body_frame`).

    Raises:
        ConfigError: unreadable XML, a URDF fault (source: the URDF's path).
    """
    tree = parse_urdf(path)
    inertias = check_urdf(tree.getroot(), str(path))
    if is_identity(rpy):
        return CheckedUrdf(Path(path), None, inertias)
    add_body_frame(tree.getroot(), rpy)
    return CheckedUrdf(Path(path), ET.tostring(tree.getroot(), encoding="unicode"), inertias)


def build_model(path, rpy, *root_joint) -> pin.Model:
    """Pinocchio's model of the URDF file ``path`` (with ``root_joint``, e.g. ``pin.JointModelFreeFlyer()``),
    whose root frame is the body frame of ``rpy``: the file as it is when ``rpy`` is zero; checked
    before and after Pinocchio reads it (:func:`read_urdf`, :meth:`CheckedUrdf.build`).

    Raises:
        ConfigError: unreadable XML, a URDF fault, Pinocchio failing or urdfdom complaining (source: the
            URDF's path).
    """
    return read_urdf(path, rpy).build(*root_joint)
