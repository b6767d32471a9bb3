"""Every URDF link's pose per sample, as the transform tree Foxglove's 3D panel places a URDF by.

The links are the model's ``BODY`` frames (Pinocchio makes one per URDF link). Each link's
parent link is the first ``BODY`` frame up its chain of parent frames (through its joint, or the
fixed joint that merged it), the root link's is :data:`WORLD` (REP-103: x forward, z up). With
world poses ``(R_k, p_k)`` of link k (``oMf``) its transform in its parent ``λ(k)`` is

    R = R_λᵀ R_k,    p = R_λᵀ (p_k − p_λ)

so that composing the transforms from ``world`` down gives ``oMf`` again
(``tests/visuals/test_links.py``: to 1e-9 m at random samples). World poses come from
:class:`~gaitfix.kinematics.tree.BatchKinematics` (the joints' placements times each frame's
placement in its joint), or Pinocchio per sample for a model it does not handle.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import pinocchio as pin

from gaitfix.geometry.lie import matrix_quaternion
from gaitfix.kinematics.tree import for_robot
from gaitfix.numerics.chunks import chunks

WORLD = "world"
"""The root frame of every transform tree gaitfix writes."""


@dataclass(frozen=True)
class LinkTree:
    """The robot's links and their parents.

    Attributes:
        names: The links' names (the URDF's), parents before children.
        parents: Each link's parent link name, :data:`WORLD` for the root link.
        frames: Each link's Pinocchio frame index.
        parent_frames: Each parent's frame index, -1 for the world.
    """

    names: tuple[str, ...]
    parents: tuple[str, ...]
    frames: tuple[int, ...]
    parent_frames: tuple[int, ...]

    @property
    def pairs(self) -> list[tuple[str, str]]:
        """(parent, child) frame ids of the transforms, in order."""
        return list(zip(self.parents, self.names))


@lru_cache(maxsize=16)
def link_tree(robot) -> LinkTree:
    """The :class:`LinkTree` of a robot's model (cached)."""
    model = robot.model
    bodies = [f for f in range(model.nframes) if model.frames[f].type == pin.FrameType.BODY]
    parents = []
    for f in bodies:
        up = model.frames[f].parentFrame
        while up > 0 and model.frames[up].type != pin.FrameType.BODY:
            up = model.frames[up].parentFrame
        parents.append(up if up > 0 and model.frames[up].type == pin.FrameType.BODY else -1)
    return LinkTree(tuple(model.frames[f].name for f in bodies),
                    tuple(WORLD if p < 0 else model.frames[p].name for p in parents),
                    tuple(bodies), tuple(parents))


def link_world_poses(robot, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World rotations (N, L, 3, 3) and origins (N, L, 3) [m] of the links of :func:`link_tree` for q (N, nq)."""
    tree, model = link_tree(robot), robot.model
    batch = for_robot(robot)
    rotations, origins = np.empty((len(q), len(tree.frames), 3, 3)), np.empty((len(q), len(tree.frames), 3))
    if batch is None:
        data = model.createData()
        for k, qk in enumerate(q):
            pin.framesForwardKinematics(model, data, qk)
            for i, f in enumerate(tree.frames):
                rotations[k, i], origins[k, i] = data.oMf[f].rotation, data.oMf[f].translation
        return rotations, origins
    joints = [model.frames[f].parentJoint for f in tree.frames]
    placements = [model.frames[f].placement for f in tree.frames]
    for rows in chunks(len(q), 4096):
        joint_rotations, joint_origins = batch.placements_columns(q[rows])  # (3, 3, J, n), (3, J, n)
        for i, (j, placement) in enumerate(zip(joints, placements)):
            r = np.moveaxis(joint_rotations[:, :, j], -1, 0)  # (n, 3, 3)
            rotations[rows, i] = r @ placement.rotation
            origins[rows, i] = joint_origins[:, j].T + r @ placement.translation
    return rotations, origins


def link_transforms(robot, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each link's transform in its parent (module docstring): translations (N, L, 3) [m] and
    quaternions (N, L, 4) ``(x, y, z, w)``, for configurations q (N, nq)."""
    tree = link_tree(robot)
    rotations, origins = link_world_poses(robot, q)
    relative_r, relative_p = rotations.copy(), origins.copy()
    for i, p in enumerate(tree.parent_frames):
        if p < 0:
            continue
        parent = tree.frames.index(p)
        rt = np.swapaxes(rotations[:, parent], 1, 2)
        relative_r[:, i] = rt @ rotations[:, i]
        relative_p[:, i] = np.einsum("nij,nj->ni", rt, origins[:, i] - origins[:, parent])
    n, links = relative_r.shape[:2]
    quaternions = matrix_quaternion(relative_r.reshape(n * links, 3, 3)).reshape(n, links, 4)
    return relative_p, quaternions
