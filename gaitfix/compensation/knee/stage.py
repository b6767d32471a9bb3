"""Knee bending compensation (Takenaka 2009, Sec. V, Fig. 12–13, Eq. 15/16).

The pattern was designed on a model without knees. Its knee bending is
compensated kinematically by moving the detailed model's body (x, y, pitch,
roll, z; yaw stays the pattern's) so that, per sample and per plane of the
heading frame (sagittal: x, θ = pitch; lateral: y, θ = −roll), over the groups
``i`` = thigh and shin of both legs plus the upper body:

    Eq. 15   Σ m_i (x_i^c − x_i^t)                          = K15
    Eq. 16   Σ m_i h_i (x_i^c − x_i^t) + Σ I_i (θ_i^c − θ_i^t) = K16

and, beyond the paper (which neglects vertical motion), vertically

    m (c_z^c − z_body^t) = K15z,

the detailed model's CoM height following the pattern's body height as the
approximate model's mass does (it rides on the body). Without it, bending and
lifting the legs moves the detailed CoM vertically, which in a flight phase
means a vertical force where there must be none.

Groups, by the position in the leg chain of each body's parent joint: *thigh* =
bodies of the joints before the knee, *shin* = bodies of the knee up to, not
including, the last joint; the *foot* (last joint's body) is at the pattern's
sole in both models and cancels. *Upper body* = every other body (root,
torso, arms, head). ``m_i`` is a group's mass; ``h_i`` its CoM height and
``I_i`` its composite rotational inertia about its CoM (I_yy sagittal, I_xx
lateral), both at the standard posture and constant.

Detailed model ``c`` (Fig. 12c): the body at the unknown pose, legs by IK to
the pattern's soles, non-leg joints at the pattern's ``q_<joint>`` or nominal;
``x_i^c`` = group CoM, ``θ_i^c`` = pitch / −roll of the group's principal link
(thigh: body of the joint just before the knee; shin: the knee's body; upper
body: the root) in the heading frame relative to the standard posture, from
``rpy(Rz(−ψ) R R_std^T)``.

Telescopic model ``t`` (Fig. 12b): body at the pattern's pose, upper-body CoM
fixed in the root as in the detailed model; per leg the hip centre ``H``
(:func:`gaitfix.model.robot.hip_centre`, carried by the body) and the ankle
``A`` (last leg joint's origin, carried by the sole); the thigh and shin CoMs
at ``H + s_i (A − H)``, ``s_i`` the fraction at which the detailed group's CoM
projects onto ``HA`` at the standard posture; ``θ^t`` the angle of ``HA`` in the
heading frame, ``atan2(−u_x, −u_z)`` / ``atan2(−u_y, −u_z)`` of ``u = A − H``,
relative to the standard posture.

``K15, K16`` are both sides evaluated at the standard posture (non-zero: the
detailed CoMs lie off the hip–ankle lines), so the standard posture is its own
solution. Per sample the five equations are solved for ``(x, y, pitch, roll, z)``
by Newton's method (:mod:`gaitfix.numerics.newton`), all samples together
(each on its own, so a sample's result does not depend on the others), started
from the pattern's own pose; a sample within the tolerance takes one more step
(its residual, the one reported, is then at rounding). The body and the legs move
together (:mod:`gaitfix.compensation.knee.solve`): the first evaluation takes the legs
of the pattern's joint trajectory, each step moves them by their linearised IK step
(the one after the first step, which moves the body by centimetres, by a Newton step
of their IK first), so that an evaluation is one pass over the legs' joint poses in
the root frame (:meth:`~gaitfix.kinematics.chain.ChainKinematics.pose`) and one
solve; without the trajectory the first evaluation solves the legs' IK
(:func:`~gaitfix.kinematics.both_legs.solve_legs`).
The first moments come from :mod:`gaitfix.kinematics.leg_masses`: those of the bodies
that do not move in this stage (upper body, anything hanging from a leg joint
other than the next one) once per sample (:meth:`~gaitfix.kinematics.leg_masses.LegMasses.still_bodies`),
what each leg joint carries per evaluation (:meth:`~gaitfix.kinematics.leg_masses.LegMasses.carried`).
A group's first moment is a difference of what leg joints carry (thigh = hip's
− knee's, …). The Jacobian is analytic (:mod:`gaitfix.compensation.knee.jacobian`): with the
soles held, a body motion moves the legs by the inverse of their sole Jacobians,
and the groups' first moments (:meth:`~gaitfix.kinematics.leg_masses.LegMasses.rates`)
and the links' angles follow from the joints' axes (``tests/compensation/knee/test_stage.py``
checks it against finite differences).

Convergence: ``|E15 − K15| ≤ tol · m L`` and ``|E16 − K16| ≤ tol · m L²`` per
plane, ``m`` the total mass and ``L`` the standard CoM height (biped130 with
tol = 1e-9: 3.4e-8 kg·m and 2.3e-8 kg·m², which fixes the body pose to about
2e-8 m / rad; the legs' IK is itself exact to 1e-9 m / rad).

What this compensates: the telescopic model stands for the legs of the approximate model that made
the pattern (the paper's multi-mass models). A pattern from a whole-body IK with the exact CoM has
nothing left to compensate, and for a point-mass (cart-table/LIPM) pattern, whose legs were
massless, the telescopic reference helps on some robots and not on others; the pipeline chooses
per pattern (``--pattern-model``, :mod:`gaitfix.compensation.knee.choice`), this module always solves
the equations above.

Modules: this one (the result, :func:`compensate_knee`), :mod:`~gaitfix.compensation.knee.choice` (whether
the stage runs), :mod:`~gaitfix.compensation.knee.model` (the
models' constants and the equations), :mod:`~gaitfix.compensation.knee.jacobian` (their Jacobian),
:mod:`~gaitfix.compensation.knee.solve` (Newton's method over the samples).
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, replace
from functools import lru_cache

import numpy as np

from gaitfix.compensation.knee.model import KneeModel, yaw_rotations
from gaitfix.kinematics.body_coordinates import KNEE_FROM_POSE, KneeUnknown, Pose, columns
from gaitfix.numerics.chunks import chunks
from gaitfix.pattern.gait_pattern import GaitPattern

UNKNOWNS = columns(KneeUnknown)
"""The pattern columns the compensation changes, in the order of the unknowns ``u`` (:class:`KneeUnknown`)."""
CHUNK = 4096
"""Samples solved together at most (each on its own: the chunks only bound the memory)."""


@dataclass(frozen=True)
class KneeResult:
    """The knee-compensated pattern and diagnostics (plane arrays: column 0 sagittal, 1 lateral).

    Attributes:
        pattern: The input with ``body_x, body_y, body_pitch, body_roll, body_z`` replaced.
        translational: Eq. 15 residual ``E15 − K15`` [kg·m], shape (N, 2).
        rotational: Eq. 16 residual ``E16 − K16`` [kg·m²], shape (N, 2).
        vertical: Residual of the vertical equation ``m (c_z^c − z_body) − K`` [kg·m], shape (N,).
        iterations: Newton steps per sample, shape (N,).
        shift: Body correction in the heading frame [m], shape (N, 2).
        tilt: Body correction of the plane angles (Δpitch, −Δroll) [rad], shape (N, 2).
        lift: Body height correction [m], shape (N,).
        scale: ``(m L, m L²)``, the residual units the tolerance is relative to.
        legs: Per side the leg angles (N, 6) at the solution, their soles within
            :data:`~gaitfix.compensation.knee.solve.ON_SOLES` of the pattern's (its joint trajectory's legs).
        tolerance: The relative tolerance used.
        held: The solution's first-order rates ``∂(z, q_left, q_right)/∂(x, y, roll, pitch)`` of the body
            with the soles and the detailed model's CoM height held, shape (13, 4, N), legs in
            ``robot.legs`` order (a start for the CoM height hold of the next stage,
            :attr:`~gaitfix.compensation.apply.HeightHold.rates`); from the last Jacobian evaluated.
    """

    pattern: GaitPattern
    translational: np.ndarray
    rotational: np.ndarray
    vertical: np.ndarray
    iterations: np.ndarray
    shift: np.ndarray
    tilt: np.ndarray
    lift: np.ndarray
    scale: tuple[float, float]
    tolerance: float
    legs: dict = field(default_factory=dict, repr=False)
    held: np.ndarray | None = field(default=None, repr=False)


@lru_cache(maxsize=8)
def knee_model(robot) -> KneeModel:
    """The (cached) :class:`KneeModel` of a robot, built once for all the windows of a long pattern."""
    return KneeModel(robot)


def compensate_knee(robot, pattern: GaitPattern, tolerance: float = 1e-9, legs: np.ndarray | None = None
                    ) -> KneeResult:
    """The knee-compensated pattern (Takenaka 2009, Eq. 15/16; see the module docstring).

    Args:
        robot: The :class:`~gaitfix.model.robot.Robot`.
        pattern: The gait pattern (desired ZMP, feet and everything but the four body columns is kept).
        tolerance: Relative residual tolerance: Eq. 15 in units of ``m L`` [kg·m], Eq. 16 of ``m L²`` [kg·m²].
        legs: Configurations (N, nq) to start the legs' IK from (the pattern's joint trajectory, if known).

    Samples repeating the one before (:meth:`~gaitfix.pattern.gait_pattern.GaitPattern.distinct`, ``legs`` included)
    are solved once (the rest after a padded pattern: a quarter of the samples).

    Raises:
        UnreachableError: a sole is out of its leg's reach for a body pose tried, naming time and foot.
        InputError: Newton's method did not converge at a sample (naming its time).
    """
    first, inverse = pattern.distinct() if legs is None else pattern.distinct(legs)
    if len(first) == len(pattern):
        return _solve_distinct(robot, pattern, tolerance, legs)
    # a sample repeating the one before has its solution (a padded end's rest)
    solved = _solve_distinct(robot, pattern.take(first), tolerance, None if legs is None else legs[first])
    body = {name: solved.pattern.columns[name][inverse] for name in UNKNOWNS}
    per_sample = {f.name: getattr(solved, f.name)[inverse] for f in fields(solved)
                  if isinstance(getattr(solved, f.name), np.ndarray) and f.name != "held"}
    return replace(solved, pattern=pattern.replaced(**body), **per_sample, held=solved.held[..., inverse],
                   legs={side: angles[inverse] for side, angles in solved.legs.items()})


def _solve_distinct(robot, pattern: GaitPattern, tolerance: float, legs: np.ndarray | None) -> KneeResult:
    """:func:`compensate_knee` of a pattern whose samples are solved each (no repeated ones looked for)."""
    knee = knee_model(robot)
    batch = knee.batch(pattern)
    parts = [knee.solve_many(batch, np.arange(part.start, part.stop), tolerance, None if legs is None else legs[part])
             for part in chunks(len(pattern), CHUNK)]  # samples apart
    solution, residual, iterations = (np.concatenate(arrays) for arrays in list(zip(*parts))[:3])
    predicted = {side: np.concatenate([part[3][side] for part in parts]) for side in robot.legs}
    held = np.concatenate([part[4] for part in parts], axis=-1)
    rz = yaw_rotations(batch.body[:, Pose.YAW])
    delta = solution - batch.body[:, KNEE_FROM_POSE]
    shift = np.einsum("nji,nj->ni", rz[:, :2, :2], delta[:, [KneeUnknown.X, KneeUnknown.Y]])  # into the heading frame
    tilt = np.stack([delta[:, KneeUnknown.PITCH], -delta[:, KneeUnknown.ROLL]], axis=1)  # the plane angles' changes
    out = pattern.replaced(**{name: solution[:, i] for i, name in enumerate(UNKNOWNS)})  # computed: no checks
    return KneeResult(
        pattern=out,
        translational=residual[:, :2],
        rotational=residual[:, 2:4],
        vertical=residual[:, 4],
        iterations=iterations,
        shift=shift,
        tilt=tilt,
        lift=delta[:, KneeUnknown.Z],
        scale=knee.scale,
        tolerance=tolerance,
        legs=predicted,
        held=held,
    )
