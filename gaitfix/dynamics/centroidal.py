"""Detailed-model dynamics of a gait pattern: F, M about the desired ZMP, ZMP error.

With centre of mass ``c``, total mass ``m``, centroidal angular momentum
``L_c`` and desired ZMP ``p`` (docs/method.md, "Words"):

    F   = m (c̈ + g e_z)                      ground reaction force [N]
    M_p = L̇_c + (c − p) × F                  ground reaction moment about p [N·m]
    Δx  = −M_p,y / F_z,   Δy = M_p,x / F_z     equivalent ZMP error [m]

(the detailed model's ZMP minus ``p``). ``p`` is the 3-D desired ZMP (``zmp_z``, or the surface under
it, :func:`~gaitfix.pattern.surfaces.zmp_height`): on stairs and slopes, soles not coplanar, ``(Δx, Δy)``
is the point of the horizontal plane through ``p`` about which the horizontal moment vanishes, minus ``p``
(docs/method.md, "Ground that is not one plane"; its limits: :mod:`gaitfix.dynamics.contact_wrench`). Derivatives exactly as docs/method.md,
"Derivatives": the pattern is padded at both ends with copies of its first
and last sample (at rest), joint velocities are central differences of ``q``
with ``pin.difference``, ``c`` and ``L_c`` come from
``pin.computeCentroidalMomentum``, and ``c̈``, ``L̇_c`` are central differences:

    v_k   = difference(q_{k−1}, q_{k+1}) / 2Δt
    c̈_k  = (c_{k+1} − 2 c_k + c_{k−1}) / Δt²
    L̇_k  = (L_{k+1} − L_{k−1}) / 2Δt
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace

import numpy as np
import pinocchio as pin

from gaitfix.geometry.lie import free_flyer_steps_columns
from gaitfix.kinematics.trajectory import joint_trajectory
from gaitfix.kinematics.tree import moving_part
from gaitfix.timing import timed

GRAVITY = 9.81
"""[m/s²] Gravitational acceleration, along −z."""
PAD = 2
"""Copies of the first and last sample added at each end (at rest)."""


@dataclass(frozen=True)
class Dynamics:
    """What the detailed model needs to follow a pattern, per sample.

    Attributes:
        q: Configurations, shape (N, nq).
        v: Velocities by central differences [m/s, rad/s], shape (N, nv).
        com: Centre of mass [m], shape (N, 3).
        com_acceleration: c̈ [m/s²], shape (N, 3).
        angular_momentum: L_c about the CoM, world axes [kg·m²/s], shape (N, 3).
        angular_momentum_rate: L̇_c [N·m], shape (N, 3).
        force: F [N], shape (N, 3).
        moment: M_p about the desired ZMP [N·m], shape (N, 3).
        zmp_error: (Δx, Δy) [m], shape (N, 2); NaN where F_z ≤ 0.
        mass: Total mass [kg].
    """

    q: np.ndarray
    v: np.ndarray
    com: np.ndarray
    com_acceleration: np.ndarray
    angular_momentum: np.ndarray
    angular_momentum_rate: np.ndarray
    force: np.ndarray
    moment: np.ndarray
    zmp_error: np.ndarray
    mass: float

    @property
    def weight(self) -> float:
        """m g [N]."""
        return self.mass * GRAVITY

    def rows(self, start: int, stop: int | None = None) -> "Dynamics":
        """Samples ``start`` … ``stop − 1`` (views)."""
        return replace(self, **{name: getattr(self, name)[start:stop] for name in PER_SAMPLE})

    def then(self, following: "Dynamics") -> "Dynamics":
        """These samples followed by ``following``'s (same model)."""
        return replace(self, **{name: np.concatenate([getattr(self, name), getattr(following, name)])
                                for name in PER_SAMPLE})

    def about(self, point: np.ndarray) -> "Dynamics":
        """The same dynamics with the moment and the ZMP error taken about other desired ZMPs ``point`` (N, 3) [m]."""
        moment = moment_about(self.com, self.force, self.angular_momentum_rate, point)
        return replace(self, moment=moment, zmp_error=equivalent_zmp_error(self.force, moment))


PER_SAMPLE = tuple(f.name for f in fields(Dynamics) if f.name != "mass")
"""The :class:`Dynamics` fields with a row per sample."""


def pad_at_rest(values: np.ndarray, pad: int = PAD) -> np.ndarray:
    """``values`` (N, …) with ``pad`` copies of the first and last row added at each end."""
    return np.concatenate([np.repeat(values[:1], pad, axis=0), values, np.repeat(values[-1:], pad, axis=0)])


def central_velocities(model: pin.Model, q: np.ndarray, dt: float) -> np.ndarray:
    """``v_k = difference(q_{k−1}, q_{k+1}) / 2Δt`` for k = 1 … N−2, shape (N−2, nv).

    Batched (:func:`~gaitfix.geometry.lie.free_flyer_steps_columns` for the root, plain differences for
    1-DoF joints) when the model is a free flyer and 1-DoF joints; ``pin.difference`` per sample otherwise.
    """
    one_dof = all(model.nqs[j] == 1 and model.nvs[j] == 1 for j in range(2, model.njoints))
    if model.njoints > 1 and model.joints[1].shortname() == "JointModelFreeFlyer" and one_dof:
        v = np.empty((len(q) - 2, model.nv))
        v[:, :6] = free_flyer_steps_columns(np.ascontiguousarray(q[:, :7].T), 2).T
        np.subtract(q[2:, 7:], q[:-2, 7:], out=v[:, 6:])
        v /= 2.0 * dt
        return v
    return np.array([pin.difference(model, q[k - 1], q[k + 1]) for k in range(1, len(q) - 1)]) / (2.0 * dt)


def centroidal_momentum(model: pin.Model, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """CoM [m] and centroidal angular momentum [kg·m²/s], each shape (N, 3), by Pinocchio per sample."""
    data = model.createData()
    com = np.empty((len(q), 3))
    angular = np.empty((len(q), 3))
    for k in range(len(q)):
        momentum = pin.computeCentroidalMomentum(model, data, q[k], v[k])
        com[k] = data.com[0]
        angular[k] = momentum.angular
    return com, angular


def _momentum(robot, part: tuple, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`centroidal_momentum` of ``robot`` at ``q`` (N, nq), ``v`` (N, nv), batched over the joints that
    move: ``part`` is :func:`~gaitfix.kinematics.tree.moving_part` of a pattern holding ``q``'s still
    joints, which are locked into their parents; Pinocchio per sample when the model is not one the
    batched kinematics handles."""
    batch, idx_q, idx_v = part
    if batch is None:
        return centroidal_momentum(robot.model, q, v)
    return batch.centroidal(q[:, idx_q], v[:, idx_v])


def block_centroidal_momenta(robot, qs: list[np.ndarray], vs: list[np.ndarray]) -> list[tuple[np.ndarray, np.ndarray]]:
    """The CoM and centroidal momentum (:func:`_momentum`) of each block of configurations ``qs[i]`` (N_i, nq) and velocities
    ``vs[i]`` (N_i, nv), bit for bit: each block locks its own still joints (which ones, and at which
    angles, changes the last bits), and the blocks that lock the same ones at the same angles (the
    same cached model) are computed in one call (a sample's result does not depend on the others').
    """
    parts = [moving_part(robot, q) for q in qs]
    groups: dict[int, list[int]] = {}  # blocks per model object (``parts`` holds them all: no id is reused)
    for i, part in enumerate(parts):
        groups.setdefault(id(part[0]), []).append(i)
    out: list = [None] * len(qs)
    for members in groups.values():
        com, angular = _momentum(robot, parts[members[0]], _joined([qs[i] for i in members]),
                                 _joined([vs[i] for i in members]))
        bounds = np.cumsum([len(qs[i]) for i in members])[:-1]
        for i, c, a in zip(members, np.split(com, bounds), np.split(angular, bounds)):
            out[i] = (c, a)
    return out


def _joined(arrays: list[np.ndarray]) -> np.ndarray:
    """The rows of ``arrays`` one after the other (the array itself, not a copy, for one)."""
    return arrays[0] if len(arrays) == 1 else np.concatenate(arrays)


def center_of_mass(robot, q: np.ndarray) -> np.ndarray:
    """``pin.centerOfMass`` [m] of ``robot`` for configurations ``q`` (N, nq), shape (N, 3), batched over
    the joints that move (:func:`~gaitfix.kinematics.tree.moving_part`)."""
    batch, idx_q, _ = moving_part(robot, q)
    if batch is None:
        data = robot.model.createData()
        return np.array([pin.centerOfMass(robot.model, data, qk) for qk in q])
    return batch.com(q[:, idx_q])


def moment_about(com: np.ndarray, force: np.ndarray, rate: np.ndarray, point: np.ndarray) -> np.ndarray:
    """``M_p = L̇_c + (c − p) × F``, shape (N, 3)."""
    return rate + np.cross(com - point, force)


def equivalent_zmp_error(force: np.ndarray, moment: np.ndarray) -> np.ndarray:
    """``(−M_y / F_z, M_x / F_z)`` [m], shape (N, 2); NaN where F_z ≤ 0."""
    fz = force[:, 2]
    safe = np.where(fz > 0, fz, np.nan)
    return np.stack([-moment[:, 1] / safe, moment[:, 0] / safe], axis=1)


def evaluate(robot, pattern, q: np.ndarray | None = None, guess: np.ndarray | None = None) -> Dynamics:
    """Detailed-model dynamics of ``pattern`` (legs by IK, started from ``guess`` (N, nq) if given, unless
    ``q`` (N, nq) is given)."""
    if q is None:

        q = joint_trajectory(robot, pattern, guess)
    return evaluate_blocks(robot, [q], [pattern.zmp], pattern.dt)[0]


@timed("dynamics")
def evaluate_blocks(robot, qs: list[np.ndarray], zmps: list[np.ndarray], dt: float) -> list[Dynamics]:
    """:func:`evaluate` of several patterns of sample period ``dt`` [s] at once, given their
    configurations ``qs[i]`` (N_i, nq) and desired ZMPs ``zmps[i]`` (N_i, 3) [m]; bit for bit.

    Each block is padded at rest on its own; the velocities of all blocks come from one
    :func:`central_velocities` call (the two rows across each boundary unused), their CoM and
    momentum from :func:`block_centroidal_momenta`. For many short blocks (the end rows of each
    stage that :func:`~gaitfix.compensation.rest.trimmed` re-evaluates) this saves the fixed
    cost of a call per block.
    """
    padded = [pad_at_rest(q, PAD) for q in qs]
    velocities = central_velocities(robot.model, _joined(padded), dt)  # row r: row r + 1 of the joined blocks
    starts = np.cumsum([0] + [len(p) for p in padded[:-1]])
    vs = [velocities[s:s + len(q) + 2] for s, q in zip(starts, qs)]  # each block's samples −1 … N_i
    momenta = block_centroidal_momenta(robot, [p[1:-1] for p in padded], vs)
    return [_dynamics(q, v, com, angular, zmp, dt, robot.mass) for q, v, (com, angular), zmp in zip(qs, vs, momenta, zmps)]


@timed("dynamics")
def evaluate_stretch(robot, q: np.ndarray, zmp: np.ndarray, dt: float, start: int, stop: int,
                     lockable: np.ndarray | None = None) -> Dynamics:
    """The dynamics of rows ``start`` … ``stop − 1`` of configurations ``q`` (M, nq) about desired ZMPs
    ``zmp`` (M, 3) [m]: a stretch of a longer trajectory of sample period ``dt`` [s], whose rows
    around it in ``q`` are its neighbours (:data:`PAD` each side; fewer only where the trajectory
    ends, which is then padded at rest as :func:`evaluate` pads it).

    Bit for bit the rows ``start`` … ``stop − 1`` of the :func:`evaluate` of the whole trajectory,
    when ``lockable`` (nq,) marks the joints the whole trajectory holds still
    (:func:`~gaitfix.kinematics.tree.moving_part`); None: those this stretch holds still.
    """
    before, after = PAD - min(start, PAD), PAD - min(len(q) - stop, PAD)
    rows = q[start - PAD + before:stop + PAD - after]
    padded = np.concatenate([np.repeat(rows[:1], before, axis=0), rows, np.repeat(rows[-1:], after, axis=0)])
    v = central_velocities(robot.model, padded, dt)  # samples start − 1 … stop
    com, angular = _momentum(robot, moving_part(robot, padded[1:-1], lockable), padded[1:-1], v)
    return _dynamics(q[start:stop], v, com, angular, zmp[start:stop], dt, robot.mass)


def _dynamics(q: np.ndarray, v: np.ndarray, com: np.ndarray, angular: np.ndarray, zmp: np.ndarray, dt: float,
              mass: float) -> Dynamics:
    """The :class:`Dynamics` of configurations ``q`` (N, nq) about desired ZMPs ``zmp`` (N, 3) [m], from the
    velocities ``v`` (N + 2, nv), CoM ``com`` and momentum ``angular`` (N + 2, 3) of its samples −1 … N
    padded at rest, sample period ``dt`` [s] and total mass ``mass`` [kg]."""
    acceleration = (com[2:] - 2.0 * com[1:-1] + com[:-2]) / dt**2
    rate = (angular[2:] - angular[:-2]) / (2.0 * dt)
    com, angular, v = com[1:-1], angular[1:-1], v[1:-1]
    force = mass * (acceleration + np.array([0.0, 0.0, GRAVITY]))
    moment = moment_about(com, force, rate, zmp)
    return Dynamics(
        q=q,
        v=v,
        com=com,
        com_acceleration=acceleration,
        angular_momentum=angular,
        angular_momentum_rate=rate,
        force=force,
        moment=moment,
        zmp_error=equivalent_zmp_error(force, moment),
        mass=mass,
    )
