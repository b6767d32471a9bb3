"""Finding a humanoid's two legs in its URDF's kinematic tree (for ``gaitfix init-robot``).

A leg is an *unbranched tail* of the tree: a chain of joints that ends in a
leaf joint (the ankle, nothing moves beyond it) and that starts right after
the last branching (the root link, a pelvis joint carrying both legs, …).
gaitfix needs two of them with six 1-DoF joints each. When more than two
6-joint tails exist (a 6-DoF arm hanging off the root), the two whose ends
are lowest at q = 0 are the legs.

Left and right come from the names when they say it (``left``, ``l_``,
``_l``, ``LHipYaw``), else from the feet's y at q = 0 (+y is left in a
z-up, x-forward frame: init-robot searches again in the body frame of
:mod:`gaitfix.init_robot.axes` when the root link is not one).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from gaitfix.errors import ConfigError

LEG_JOINTS = 6
_WORDS = {"left": re.compile(r"left|(^|[^a-z])l([^a-z]|$)"), "right": re.compile(r"right|(^|[^a-z])r([^a-z]|$)")}
_CAPITALS = {"left": re.compile(r"^L(?=[A-Z])"), "right": re.compile(r"^R(?=[A-Z])")}


@dataclass(frozen=True)
class FoundLeg:
    """A leg found in the tree of the fixed-base model.

    Attributes:
        joints: The six joint names, hip first, ankle last.
        ankle_id: Pinocchio joint id of the last joint (in the search model).
        foot_link: The ankle joint's child link.
        foot_position: ``foot_link``'s origin at q = 0 in the root link's frame [m], shape (3,).
        side_reason: How its side was decided, for the config's comment.
        side_check: What contradicts that decision, or None.
        named: Whether the names told the side (else it is the foot's y).
    """

    joints: tuple[str, ...]
    ankle_id: int
    foot_link: str
    foot_position: np.ndarray
    side_reason: str
    side_check: str | None = None
    named: bool = False


def unbranched_tails(model: pin.Model) -> list[list[int]]:
    """Per leaf joint, the joint ids from the last branching to that leaf, root side first."""
    children: dict[int, list[int]] = {j: [] for j in range(model.njoints)}
    for j in range(1, model.njoints):
        children[model.parents[j]].append(j)
    tails = []
    for leaf in (j for j in range(1, model.njoints) if not children[j]):
        tail = [leaf]
        while (parent := model.parents[tail[0]]) > 0 and len(children[parent]) == 1 and model.joints[parent].nv < 6:
            tail.insert(0, parent)
        tails.append(tail)
    return tails


def name_side(names: list[str]) -> int:
    """+1 when more of ``names`` say left than right, -1 for the reverse, 0 when undecided."""
    score = 0
    for name in names:
        for sign, side in ((1, "left"), (-1, "right")):
            if _WORDS[side].search(name.lower()) or _CAPITALS[side].search(name):
                score += sign
    return int(np.sign(score))


def find_legs(model: pin.Model, child_link: dict[str, str], source: str) -> dict[str, FoundLeg]:
    """The left and right legs of a fixed-base model built from the URDF.

    Args:
        model: ``pin.buildModelFromUrdf(urdf)`` (no free-flyer added).
        child_link: Child link name of every URDF joint.
        source: The URDF's path, for error messages.

    Raises:
        ConfigError: fewer than two 6-joint tails, or a leg joint that is not 1-DoF.
    """
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    tails = sorted(unbranched_tails(model), key=lambda tail: data.oMi[tail[-1]].translation[2])
    six = [tail for tail in tails if len(tail) == LEG_JOINTS]
    legs = six[:2]
    if len(legs) < 2:
        found = "; ".join(
            f"{model.names[t[0]]} .. {model.names[t[-1]]} ({len(t)} joints)" for t in tails[:6]
        ) or "no moving joints"
        raise ConfigError(
            f"found {len(legs)} leg(s): gaitfix needs two unbranched chains of {LEG_JOINTS} joints ending "
            f"in a leaf (hip .. ankle); the chains ending lowest are: {found}. Write the robot config by "
            "hand (robot-config.md; samples/robots/biped130/biped130.toml is an example)",
            source,
        )
    for tail in legs:
        for j in tail:
            if model.joints[j].nq != 1:
                raise ConfigError(
                    f"leg joint {model.names[j]!r} has {model.joints[j].nq} coordinates "
                    f"({model.joints[j].shortname()}); "
                    "gaitfix needs revolute or prismatic leg joints: make it 'revolute' with limits in the URDF",
                    source,
                )
    names = [[model.names[j] for j in t] + [child_link[model.names[t[-1]]]] for t in legs]
    by_name, check = [name_side(n) for n in names], None
    ys = [data.oMi[t[-1]].translation[1] for t in legs]
    if by_name[0] * by_name[1] == -1:
        left = 0 if by_name[0] > 0 else 1
        reasons = [f"{side} by its names ({names[i][0]}, …)" for i, side in ((left, "left"), (1 - left, "right"))]
        if ys[left] < ys[1 - left]:
            check = "the names say left, yet this foot is right of the other at q = 0: is the URDF x forward, z up?"
    else:
        left = int(np.argmax(ys))
        reasons = [f"{side}: the names do not tell, its foot is at y = {ys[i]:+.3f} m at q = 0 (+y is left)"
                   for i, side in ((left, "left"), (1 - left, "right"))]
    if len(six) > 2:
        reasons = [f"{reason}; the 2 lowest of {len(six)} such chains" for reason in reasons]
    order = {"left": legs[left], "right": legs[1 - left]}
    return {
        side: FoundLeg(
            joints=tuple(model.names[j] for j in tail),
            ankle_id=tail[-1],
            foot_link=child_link[model.names[tail[-1]]],
            foot_position=data.oMi[tail[-1]].translation.copy(),
            side_reason=reason,
            side_check=check if side == "left" else None,
            named=bool(by_name[0] * by_name[1] == -1),
        )
        for (side, tail), reason in zip(order.items(), reasons)
    }
