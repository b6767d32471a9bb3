"""Every URDF link's pose per sample, as the transform tree Foxglove's 3D panel places a URDF by.

The links are the model's ``BODY`` frames (Pinocchio makes one per URDF link). Each link's
parent link is the first ``BODY`` frame up its chain of parent frames (through its joint, or the
fixed joint that merged it), the root link's is :data:`WORLD` (REP-103: x forward, z up). With
world poses ``(R_k, p_k)`` of link k (``oMf``) its transform in its parent ``λ(k)`` is

    R = R_λᵀ R_k,    p = R_λᵀ (p_k − p_λ)

so that composing the transforms from ``world`` down gives ``oMf`` again
(``tests/visuals/test_links.py``: to 1e-9 m at random samples). It is computed as the URDF's
joint transform (:class:`LinkStep`): with ``X_k`` the link frame's placement in its joint
``j``, ``J_j`` the joint's placement in its parent joint and ``M_j(q)`` its motion (a rotation
``(a sin θ/2, cos θ/2)`` about the axis ``a``, a translation ``a q`` for a prismatic joint, the
free flyer's ``q[0:7]`` for the root),

    T_k = X_λ⁻¹ J_j M_j(q) X_k     (the root link: J_1 M_1(q) X_k; a link fixed to its parent's joint: X_λ⁻¹ X_k)

— per sample a few products of quaternions, whatever the depth of the tree. A model the batched
kinematics does not handle (:func:`~gaitfix.kinematics.tree.for_robot` is None) gets the world
poses from Pinocchio, sample by sample.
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


@dataclass(frozen=True)
class LinkStep:
    """How a link sits in its parent: ``T = before · M_joint(q) · after`` (module docstring).

    Attributes:
        joint: The joint whose motion moves it (1: the free flyer), or None for a constant ``T = before · after``.
        before: ``X_λ⁻¹ J_j`` (``J_1`` for the root link) as (translation (3,), quaternion (4,) x, y, z, w).
        after: ``X_k`` as (translation, quaternion).
    """

    joint: int | None
    before: tuple[np.ndarray, np.ndarray]
    after: tuple[np.ndarray, np.ndarray]


def _pair(placement: pin.SE3) -> tuple[np.ndarray, np.ndarray]:
    xyzquat = pin.SE3ToXYZQUAT(placement)
    return np.array(xyzquat[:3]), np.array(xyzquat[3:])


@lru_cache(maxsize=16)
def link_steps(robot) -> tuple[LinkStep, ...] | None:
    """The :class:`LinkStep` of every link of :func:`link_tree`, or None when a link's joint is not its parent
    link's joint's child (or the model is not one :func:`~gaitfix.kinematics.tree.for_robot` handles)."""
    model, tree = robot.model, link_tree(robot)
    if for_robot(robot) is None:
        return None
    steps = []
    for frame, parent in zip(tree.frames, tree.parent_frames):
        joint, placement = model.frames[frame].parentJoint, model.frames[frame].placement
        if parent < 0:
            if joint != 1:
                return None
            steps.append(LinkStep(1, _pair(model.jointPlacements[1]), _pair(placement)))
            continue
        inverse = model.frames[parent].placement.inverse()
        parent_joint = model.frames[parent].parentJoint
        if joint == parent_joint:
            steps.append(LinkStep(None, _pair(inverse * placement), _pair(pin.SE3.Identity())))
        elif model.parents[joint] == parent_joint:
            steps.append(LinkStep(joint, _pair(inverse * model.jointPlacements[joint]), _pair(placement)))
        else:
            return None
    return tuple(steps)


def quaternion_product(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton products ``a ⊗ b`` of quaternions (…, 4) ``(x, y, z, w)`` (broadcast)."""
    ax, ay, az, aw = np.moveaxis(a, -1, 0)
    bx, by, bz, bw = np.moveaxis(b, -1, 0)
    return np.stack([aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz], axis=-1)


def rotate(quaternion: np.ndarray, vector: np.ndarray) -> np.ndarray:
    """Vectors (…, 3) turned by unit quaternions (…, 4): ``v + 2w (u × v) + 2 u × (u × v)``, u the vector part."""
    u, w = quaternion[..., :3], quaternion[..., 3:]
    uv = np.cross(u, vector)
    return vector + 2.0 * (w * uv + np.cross(u, uv))


def _motion(robot, q: np.ndarray, joint: int) -> tuple[np.ndarray, np.ndarray]:
    """The joint's motion ``M_j(q)`` per sample: translations (N, 3), quaternions (N, 4)."""
    if joint == 1:
        return q[:, :3], q[:, 3:7]
    batch = for_robot(robot)
    angle = batch.angle(q, joint)
    axis = batch.axis[joint]
    translation, quaternion = np.zeros((len(q), 3)), np.zeros((len(q), 4))
    if batch.revolute[joint]:
        quaternion[:, :3] = np.sin(0.5 * angle)[:, None] * axis
        quaternion[:, 3] = np.cos(0.5 * angle)
    else:
        translation[:] = angle[:, None] * axis
        quaternion[:, 3] = 1.0
    return translation, quaternion


def link_transforms(robot, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each link's transform in its parent (module docstring): translations (N, L, 3) [m] and
    quaternions (N, L, 4) ``(x, y, z, w)``, for configurations q (N, nq)."""
    steps = link_steps(robot)
    if steps is None:
        return _from_world_poses(robot, q)
    n = len(q)
    translations, quaternions = np.empty((n, len(steps), 3)), np.empty((n, len(steps), 4))
    for i, step in enumerate(steps):
        (tb, qb), (ta, qa) = step.before, step.after
        if step.joint is None:
            translations[:, i], quaternions[:, i] = tb + rotate(qb, ta), qb
            continue
        tm, qm = _motion(robot, q, step.joint)
        inner = tm + rotate(qm, np.broadcast_to(ta, tm.shape))
        translations[:, i] = tb + rotate(np.broadcast_to(qb, qm.shape), inner)
        quaternions[:, i] = quaternion_product(quaternion_product(qb, qm), qa)
    return translations, quaternions


def _from_world_poses(robot, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`link_transforms` from the links' world poses (:func:`link_world_poses`)."""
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
