"""The report: what remains between a pattern and the detailed model that follows it.

:func:`report` evaluates a pattern on a robot (leg IK, detailed-model
dynamics) and summarises it in the keys of gait-pattern.md, "Report JSON".
Errors, friction and support cover the *considered* samples: at least one
foot in contact by the flags and detailed-model ``F_z`` above ``min_force``
times the weight. Flight samples (no foot in contact) are summarised apart.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gaitfix import __version__
from gaitfix.errors import InputError
from gaitfix.pattern import GaitPattern
from gaitfix.robot.dynamics import Dynamics, evaluate
from gaitfix.robot.support import check_soles_on_ground, margins, support_polygons
from gaitfix.timing import timed

DEFAULT_MIN_FORCE = 0.1
"""Fraction of the weight that ``F_z`` must exceed for a sample to be considered."""
MAX_LISTED_TIMES = 50
"""At most this many violation times are listed in a report."""


@dataclass(frozen=True)
class Report:
    """A pattern's report.

    Attributes:
        summary: The JSON object of gait-pattern.md, "Report JSON".
        dynamics: The detailed-model dynamics it was computed from.
        considered: Mask of the samples that errors, friction and support cover, shape (N,).
        real_zmp: Detailed-model ZMP [m], shape (N, 2).
        desired_margin: Signed distance of the desired ZMP to the support polygon [m], shape (N,).
        real_margin: The same for the detailed-model ZMP [m], shape (N,).
    """

    summary: dict
    dynamics: Dynamics
    considered: np.ndarray
    real_zmp: np.ndarray
    desired_margin: np.ndarray
    real_margin: np.ndarray

    @property
    def max_error_mm(self) -> float:
        """Largest equivalent ZMP error norm over the considered samples [mm]."""
        return self.summary["zmp_error"]["max_mm"]


def _pattern_name(source: str) -> str:
    """A file's base name, or an in-memory pattern's source as it is."""
    path = Path(source)
    return path.name if path.suffix.lower() in (".csv", ".mcap") else source


def _mm(value: float) -> float:
    return round(float(value) * 1e3, 4)


def _zmp_error(t: np.ndarray, error: np.ndarray) -> dict:
    """Max and RMS of the error (K, 2) [m] → the ``zmp_error`` object [mm]."""
    if len(error) == 0:
        return dict.fromkeys(("max_mm", "rms_mm", "max_x_mm", "max_y_mm", "rms_x_mm", "rms_y_mm", "t_max_s"), 0.0)
    norm = np.linalg.norm(error, axis=1)
    worst = int(np.argmax(norm))
    return {
        "max_mm": _mm(norm[worst]),
        "rms_mm": _mm(np.sqrt(np.mean(norm**2))),
        "max_x_mm": _mm(np.max(np.abs(error[:, 0]))),
        "max_y_mm": _mm(np.max(np.abs(error[:, 1]))),
        "rms_x_mm": _mm(np.sqrt(np.mean(error[:, 0] ** 2))),
        "rms_y_mm": _mm(np.sqrt(np.mean(error[:, 1] ** 2))),
        "t_max_s": float(t[worst]),
    }


def _transitions(t: np.ndarray, dynamics: Dynamics, mask: np.ndarray) -> dict:
    """Samples in contact whose F_z is below the threshold (touchdown, lift-off): reported apart.

    Their equivalent ZMP error divides by a small F_z, so it is large and says little; what matters
    there is the moment itself, reported as the largest |M_xy| about the desired ZMP [N·m].
    """
    moment = np.linalg.norm(dynamics.moment[mask, :2], axis=1)
    error = np.linalg.norm(np.nan_to_num(dynamics.zmp_error[mask]), axis=1)
    return {
        "samples": int(np.sum(mask)),
        "max_mm": _mm(np.max(error)) if error.size else 0.0,
        "max_moment_nm": round(float(np.max(moment)), 4) if moment.size else 0.0,
        "times_s": [float(x) for x in t[mask][:MAX_LISTED_TIMES]],
    }


def _friction(t: np.ndarray, force: np.ndarray, mu: float) -> dict:
    ratio = np.linalg.norm(force[:, :2], axis=1) / force[:, 2]
    bad = np.flatnonzero(ratio > mu)
    worst = int(np.argmax(ratio)) if len(ratio) else None
    return {
        "mu": mu,
        "violations": int(bad.size),
        "worst_ratio": round(float(ratio[worst]), 6) if worst is not None else 0.0,
        "t_worst_s": float(t[worst]) if worst is not None else None,
        "times_s": [float(x) for x in t[bad[:MAX_LISTED_TIMES]]],
    }


def _support(t: np.ndarray, desired: np.ndarray, real: np.ndarray) -> dict:
    if len(desired) == 0:
        return {"desired_outside": 0, "real_outside": 0, "min_margin_mm": 0.0, "t_min_margin_s": None,
                "real_min_margin_mm": 0.0}
    worst = int(np.argmin(desired))
    return {
        "desired_outside": int(np.sum(desired < 0)),
        "real_outside": int(np.sum(real < 0)),
        "min_margin_mm": _mm(desired[worst]),
        "t_min_margin_s": float(t[worst]),
        "real_min_margin_mm": _mm(np.min(real)),
    }


def _zmp_shift(pattern: GaitPattern) -> dict:
    if "zmp0_x" not in pattern.columns:
        return {"max_mm": 0.0, "rms_mm": 0.0}
    shift = np.linalg.norm(pattern.zmp[:, :2] - pattern.stack("zmp0_x", "zmp0_y"), axis=1)
    return {"max_mm": _mm(np.max(shift)), "rms_mm": _mm(np.sqrt(np.mean(shift**2)))}


def _flight(pattern: GaitPattern, dynamics: Dynamics) -> dict:
    flight = pattern.in_flight
    force = np.linalg.norm(dynamics.force[flight], axis=1)
    largest = float(np.max(force)) if force.size else 0.0
    return {
        "samples": int(np.sum(flight)),
        "max_force_n": round(largest, 4),
        "max_force_fraction": round(largest / dynamics.weight, 6),
    }


def _joint_limits(robot, t: np.ndarray, dynamics: Dynamics) -> dict:
    """Joint positions against the URDF's position limits, rates against its velocity limits."""
    model = robot.model
    out = {"position_violations": 0, "velocity_violations": 0, "worst": []}

    def check(name: str, kind: str, value: np.ndarray, lower: float, upper: float) -> None:
        over = np.maximum(lower - value, value - upper)
        bad = np.flatnonzero(over > 0)
        if bad.size:
            k = int(bad[np.argmax(over[bad])])
            out[f"{kind}_violations"] += int(bad.size)
            limit = lower if value[k] < lower else upper
            out["worst"].append(
                {"joint": name, "kind": kind, "value": float(value[k]), "limit": float(limit), "t_s": float(t[k])}
            )

    for name in robot.actuated_joints:
        joint = model.getJointId(name)
        iq, iv = model.idx_qs[joint], model.idx_vs[joint]
        check(name, "position", dynamics.q[:, iq], model.lowerPositionLimit[iq], model.upperPositionLimit[iq])
        vlimit = model.velocityLimit[iv]
        if np.isfinite(vlimit) and vlimit > 0:
            check(name, "velocity", dynamics.v[:, iv], -vlimit, vlimit)
    return out


@timed("report")
def report(
    pattern: GaitPattern,
    robot,
    min_force: float = DEFAULT_MIN_FORCE,
    dynamics: Dynamics | None = None,
) -> Report:
    """Evaluate ``pattern`` on ``robot`` and summarise it (gait-pattern.md, "Report JSON").

    Args:
        pattern: The gait pattern.
        robot: A :class:`~gaitfix.robot.model.Robot`.
        min_force: Considered samples need ``F_z > min_force · m g``.
        dynamics: Precomputed dynamics of this pattern (else computed).
    """
    if not 0.0 <= min_force < 1.0:
        raise InputError(f"--min-force {min_force!r} must be a fraction of the weight in [0, 1)")
    check_soles_on_ground(robot, pattern)
    dynamics = dynamics or evaluate(robot, pattern)
    t = pattern.t
    fz = dynamics.force[:, 2]
    considered = ~pattern.in_flight & (fz > min_force * dynamics.weight)
    real_zmp = pattern.zmp[:, :2] + np.nan_to_num(dynamics.zmp_error)
    polygons = support_polygons(robot, pattern)
    desired_margin = margins(pattern.zmp[:, :2], polygons)
    real_margin = margins(real_zmp, polygons)
    tc = t[considered]
    summary = {
        "gaitfix_version": __version__,
        "pattern": _pattern_name(pattern.source),
        "robot": robot.name,
        "samples": len(pattern),
        "duration_s": round(pattern.duration, 9),
        "min_force": min_force,
        "considered_samples": int(np.sum(considered)),
        "zmp_error": _zmp_error(tc, dynamics.zmp_error[considered]),
        "transitions": _transitions(t, dynamics, ~pattern.in_flight & ~considered),
        "friction": _friction(tc, dynamics.force[considered], robot.config.friction),
        "support": _support(tc, desired_margin[considered], real_margin[considered]),
        "zmp_shift": _zmp_shift(pattern),
        "flight": _flight(pattern, dynamics),
        "joint_limits": _joint_limits(robot, t, dynamics),
    }
    return Report(summary, dynamics, considered, real_zmp, desired_margin, real_margin)
