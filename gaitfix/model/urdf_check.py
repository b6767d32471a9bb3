"""A URDF checked before and after Pinocchio reads it: the file's robot, or a ConfigError.

urdfdom, under Pinocchio's URDF parser, drops what it cannot read and goes
on: ``<mass value="2,8">`` leaves the link massless, a link that is the child
of two joints is built twice, links in a detached cycle vanish. The model is
then another robot than the file, silently. So the URDF's XML is read here
first (:func:`check_urdf`) and every fault is one line naming the link or
joint, the element and attribute, and the value:

- every number (origins, axes, limits, dynamics, shapes, masses, inertias)
  is a decimal number, finite; vectors have three of them
  (:mod:`gaitfix.model.urdf_numbers`);
- a link's ``<inertial>`` has a ``<mass value>`` ≥ 0 and an ``<inertia>``
  with all six moments; the inertia matrix is positive semi-definite up to
  :data:`NEGATIVE_MOMENT` times the URDF's largest principal moment (a
  massless link without ``<inertial>``, a zero or tiny inertia are legal);
- names are unique, joints have a known type and name existing parent and
  child links, revolute and prismatic joints have a ``<limit>``, moving
  joints a non-zero axis;
- the links form one tree: each link the child of at most one joint, every
  link reached from the one root;
- the robot has mass.

After Pinocchio built the model, :func:`check_model` compares it with the
XML: every link is a body frame, and each joint carries exactly the sum of its
links' spatial inertias (mass, centre of mass, rotational inertia), finite.

The triangle inequality of the principal moments (I₁ + I₂ ≥ I₃) is not
required: published URDFs (Romeo, PR2, Allegro, ANYmal C) break it by up to
a factor 5, and the dynamics of a positive semi-definite inertia are
well defined; MuJoCo's compiler rejects it (one line, exit 2) when replayed.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections import defaultdict
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from gaitfix.model.urdf_numbers import UrdfFaults

NEGATIVE_MOMENT = 1e-6
"""A principal moment of inertia below −NEGATIVE_MOMENT × the URDF's largest principal moment is not
rounding: the inertia is not positive semi-definite."""
MODEL_TOLERANCE = 1e-9
"""Relative tolerance between Pinocchio's joint inertias and the sums of the URDF's link inertias."""
JOINT_TYPES = ("continuous", "fixed", "floating", "planar", "prismatic", "revolute")
MOVING = ("continuous", "planar", "prismatic", "revolute")
"""Joint types whose axis matters (a zero axis is no motion)."""
INERTIA_KEYS = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
_SHAPE_NUMBERS = {"cylinder": ("radius", "length"), "sphere": ("radius",), "capsule": ("radius", "length")}
_NUMERIC = {  # element tag → its numeric attributes, wherever it is in a link or joint
    "limit": ("lower", "upper", "effort", "velocity"),
    "dynamics": ("damping", "friction"),
    "safety_controller": ("soft_lower_limit", "soft_upper_limit", "k_position", "k_velocity"),
    "calibration": ("rising", "falling"),
    "mimic": ("multiplier", "offset"),
}


@dataclass(frozen=True)
class LinkInertia:
    """A link's inertia in its frame: ``mass`` [kg], centre of mass ``com`` [m] (3,), rotational inertia
    about the centre of mass ``at_com`` [kg·m²] (3, 3)."""

    mass: float
    com: np.ndarray
    at_com: np.ndarray


ZERO = LinkInertia(0.0, np.zeros(3), np.zeros((3, 3)))
"""A link without ``<inertial>``."""


def _about_origin(mass: np.ndarray, com: np.ndarray, at_com: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mass [kg] (N,), first moment m·c [kg·m] (N, 3) and rotational inertia about the origin
    I_o = I_c + m (|c|² 1 − c cᵀ) [kg·m²] (N, 3, 3) of N bodies whose centres of mass ``com`` and
    inertias about them ``at_com`` are given in one frame."""
    parallel = np.einsum("n,ij->nij", np.einsum("ni,ni->n", com, com), np.eye(3)) - np.einsum("ni,nj->nij", com, com)
    return mass, mass[:, None] * com, at_com + mass[:, None, None] * parallel


def check_urdf(robot: ET.Element, source: str) -> dict[str, LinkInertia]:
    """Check the URDF's XML root ``robot`` (see the module docstring).

    Returns:
        Per link name, its spatial inertia in the link frame (zero for a link without ``<inertial>``).

    Raises:
        ConfigError: the first fault, one line naming the link or joint, the attribute and its value;
            ``source`` (the URDF's path) is the error's source.
    """
    where = UrdfFaults(source)
    if robot.tag != "robot":
        raise where.error("", f"the root element is <{robot.tag}>, not <robot>: not a URDF")
    links = _links(robot, where)
    _check_joints(robot, links, where)
    inertias = {name: _inertia(name, link, where) for name, link in links.items()}
    moments = np.linalg.eigvalsh(np.array([inertia.at_com for inertia in inertias.values()]))  # ascending
    scale = float(np.abs(moments).max())
    for name, moment in zip(inertias, moments):
        if moment[0] < -NEGATIVE_MOMENT * scale:
            tensor = links[name].find("inertial").find("inertia")
            values = " ".join(f'{key}="{tensor.get(key)}"' for key in INERTIA_KEYS)
            raise where.error(f"link {name!r}", f"<inertia {values}>: not positive semi-definite (principal "
                                                f"moments {', '.join(f'{m:.3g}' for m in moment)} kg·m²)")
    if not sum(inertia.mass for inertia in inertias.values()) > 0.0:
        raise where.error("", f"all {len(links)} links have zero mass: no <inertial> with a <mass value> above 0")
    return inertias


def _links(robot: ET.Element, where: UrdfFaults) -> dict[str, ET.Element]:
    links: dict[str, ET.Element] = {}
    for link in robot.findall("link"):
        name = link.get("name")
        if not name:
            raise where.error("", "a <link> without a name")
        if name in links:
            raise where.error(f"link {name!r}", "defined twice")
        links[name] = link
        for part in link:
            where.origin(f"link {name!r}", part.find("origin"), f"{part.tag}><origin")
            geometry = part.find("geometry")
            for shape in [] if geometry is None else geometry:
                _check_shape(f"link {name!r}", part.tag, shape, where)
    if not links:
        raise where.error("", "no <link>")
    return links


def _check_shape(owner: str, part: str, shape: ET.Element, where: UrdfFaults) -> None:
    """The numbers of a ``<visual>`` or ``<collision>`` shape (urdfdom drops the link's part otherwise)."""
    tag = f"{part}><geometry><{shape.tag}"
    for key in _SHAPE_NUMBERS.get(shape.tag, ()):
        where.number(owner, tag, key, shape.get(key))
    if shape.tag == "box":
        where.vector(owner, tag, "size", shape.get("size"), None)
    if shape.tag == "mesh" and shape.get("scale") is not None:
        where.vector(owner, tag, "scale", shape.get("scale"), None)


def _inertia(name: str, link: ET.Element, where: UrdfFaults) -> LinkInertia:
    """The link's spatial inertia in its frame, from its ``<inertial>`` (none: zero)."""
    owner = f"link {name!r}"
    inertial = link.find("inertial")
    if inertial is None:
        return ZERO
    mass_element = inertial.find("mass")
    if mass_element is None:
        raise where.error(owner, "<inertial> has no <mass>")
    mass = where.number(owner, "mass", "value", mass_element.get("value"))
    if mass < 0.0:
        raise where.error(owner, f'<mass value="{mass_element.get("value")}">: negative')
    tensor = inertial.find("inertia")
    if tensor is None:
        raise where.error(owner, "<inertial> has no <inertia>")
    xx, xy, xz, yy, yz, zz = (where.number(owner, "inertia", key, tensor.get(key)) for key in INERTIA_KEYS)
    xyz, rpy = where.origin(owner, inertial.find("origin"), "inertial><origin")
    tensor = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
    if any(rpy):
        rotation = pin.rpy.rpyToMatrix(np.array(rpy))
        tensor = rotation @ tensor @ rotation.T
    return LinkInertia(mass, np.array(xyz), tensor)


def _check_joints(robot: ET.Element, links: dict[str, ET.Element], where: UrdfFaults) -> None:
    """Joint names, types, numbers and links; the links' tree."""
    parent_of: dict[str, tuple[str, str]] = {}  # child link → (joint, parent link)
    names: set[str] = set()
    for joint in robot.findall("joint"):
        name = joint.get("name")
        if not name:
            raise where.error("", "a <joint> without a name")
        owner = f"joint {name!r}"
        if name in names:
            raise where.error(owner, "defined twice")
        names.add(name)
        kind = joint.get("type")
        if kind not in JOINT_TYPES:
            raise where.error(owner, f'<joint type="{kind}">: not a URDF joint type ({", ".join(JOINT_TYPES)})')
        ends = {}
        for end in ("parent", "child"):
            element = joint.find(end)
            ends[end] = None if element is None else element.get("link")
            if ends[end] is None:
                raise where.error(owner, f"no <{end} link>")
            if ends[end] not in links:
                raise where.error(owner, f'<{end} link="{ends[end]}">: no such link')
        where.origin(owner, joint.find("origin"), "origin")
        if kind in MOVING:
            axis = where.vector(owner, "axis", "xyz", _get(joint.find("axis"), "xyz"), "1 0 0")
            if not any(axis):
                raise where.error(owner, f'<axis xyz="{joint.find("axis").get("xyz")}">: zero, no direction')
        if kind in ("revolute", "prismatic") and joint.find("limit") is None:
            raise where.error(owner, f"a {kind} joint needs a <limit>")
        for tag, keys in _NUMERIC.items():
            for element in joint.findall(tag):
                for key in keys:
                    if element.get(key) is not None:
                        where.number(owner, tag, key, element.get(key))
        child = ends["child"]
        if child in parent_of:
            raise where.error(f"link {child!r}", f"the child of two joints, {parent_of[child][0]!r} and {name!r}")
        parent_of[child] = (name, ends["parent"])
    _check_tree(links, parent_of, where)


def _get(element: ET.Element | None, key: str) -> str | None:
    return None if element is None else element.get(key)


def _check_tree(links: dict[str, ET.Element], parent_of: dict[str, tuple[str, str]], where: UrdfFaults) -> None:
    """Every link reached from one root (a link nobody's child), through the joints."""
    children = defaultdict(list)
    for child, (_, parent) in parent_of.items():
        children[parent].append(child)

    def subtree(root: str) -> list[str]:
        reached, stack = [], [root]
        while stack:
            link = stack.pop()
            reached.append(link)
            stack.extend(children[link])
        return reached

    roots = [name for name in links if name not in parent_of]
    if not roots:
        raise where.error("", "no root link: every link is a joint's child (the joints form a cycle)")
    trees = {root: subtree(root) for root in roots}
    root = max(roots, key=lambda r: len(trees[r]))
    unreached = [name for name in links if name not in set(trees[root])]
    if not unreached:
        return
    first = unreached[0]
    if first in roots:
        detail = "no joint has it as child (a second root link)"
    else:
        cycle, link = [], first
        while parent_of[link][0] not in cycle:  # up the parents of a link not under a root: a cycle
            cycle.append(parent_of[link][0])
            link = parent_of[link][1]
        detail = f"joints {', '.join(map(repr, cycle[cycle.index(parent_of[link][0]):]))} form a cycle"
    others = f"; {len(unreached) - 1} more link(s) not in the tree" if len(unreached) > 1 else ""
    raise where.error(f"link {first!r}", f"not in the tree of the root link {root!r}: {detail}{others}")


def check_model(model: pin.Model, inertias: dict[str, LinkInertia], source: str) -> None:
    """Check that Pinocchio's ``model`` is the URDF whose link inertias :func:`check_urdf` returned.

    Each joint must carry the sum of its links' mass, first moment and rotational inertia about the
    joint's origin (links placed by their body frames), to :data:`MODEL_TOLERANCE` of the largest.

    Raises:
        ConfigError: a link without a body frame; a joint whose inertia is not its links' sum, or not finite.
    """
    where = UrdfFaults(source)
    names = list(inertias)
    frames = []
    for name in names:
        if not model.existFrame(name, pin.FrameType.BODY):
            raise where.error(f"link {name!r}", "not in Pinocchio's model of the URDF")
        frames.append(model.frames[model.getFrameId(name, pin.FrameType.BODY)])
    joint = np.array([frame.parentJoint for frame in frames], dtype=int)
    rotation = np.array([frame.placement.rotation for frame in frames])
    translation = np.array([frame.placement.translation for frame in frames])
    links = [inertias[name] for name in names]
    com = np.einsum("nij,nj->ni", rotation, np.array([link.com for link in links])) + translation
    at_com = np.einsum("nij,njk,nlk->nil", rotation, np.array([link.at_com for link in links]), rotation)
    expected = np.zeros((model.njoints, 13))  # per joint: mass, first moment, rotational inertia
    np.add.at(expected, joint, _flat(*_about_origin(np.array([link.mass for link in links]), com, at_com)))
    carried = list(model.inertias)
    built = _flat(*_about_origin(np.array([i.mass for i in carried]), np.array([i.lever for i in carried]),
                                 np.array([i.inertia for i in carried])))
    scale = np.maximum(np.abs(expected).max(axis=1), 1e-12)
    wrong = ~(np.abs(built - expected).max(axis=1) <= MODEL_TOLERANCE * scale)  # also NaN
    if np.any(wrong):
        j = int(np.flatnonzero(wrong)[0])
        links_of_j = [name for name, k in zip(names, joint) if k == j]
        raise where.error(
            f"joint {model.names[j]!r}",
            f"Pinocchio's model carries {carried[j].mass:.6g} kg, the URDF's links "
            f"{', '.join(map(repr, links_of_j)) or '(none)'} {expected[j, 0]:.6g} kg (or another inertia)",
        )


def _flat(mass: np.ndarray, first: np.ndarray, rotational: np.ndarray) -> np.ndarray:
    """Per body, its mass, first moment and rotational inertia in one row, shape (N, 13)."""
    return np.concatenate([mass[:, None], first, rotational.reshape(-1, 9)], axis=1)
