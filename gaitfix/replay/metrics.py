"""The replay summary: the keys of docs/gait-pattern.md, "Replay JSON", and a few more.

- ``zmp_tracking``: distance between the measured centre of pressure and the
  pattern's desired ZMP [mm] over the *considered* samples: simulated (before
  a fall), at least one foot in contact by the flags, measured vertical force
  above ``settings.min_force_fraction`` of m g, and not within
  ``settings.touchdown_window_s`` after a touchdown; those touchdown samples
  are summarised apart in ``zmp_tracking.touchdown`` (impacts dominate the
  maximum). ``model_zmp_tracking`` is the same against the detailed model's
  ZMP (desired + ``zmp_error`` of :func:`~gaitfix.dynamics.centroidal.evaluate`):
  how closely the simulation reproduces the commanded motion.
- ``slip``: per contact phase (a run of samples whose flag is 1), the largest
  horizontal distance of the sole frame from where it was at the phase's
  first sample [mm]; ``max_mm`` over all phases, ``total_mm`` their sum.
- ``placement``: horizontal distance between each simulated sole frame and
  the pattern's while its flag is 1 [mm], max and RMS: catches a robot that
  did not fall but drifted off the pattern (feet landing elsewhere).
- ``contact``: peak vertical force relative to m g, and the mean over the
  simulated samples (1 for anything that ends where it started).
- ``body``: initial and lowest root height [m], largest tilt [rad].
- ``torque``: the joint whose peak servo torque (as applied: clipped at the URDF
  effort when ``settings.effort_limits``) is largest relative to its effort, and
  when; per joint with an effort, the servo's and the pattern's peak (the
  detailed model's torques, :mod:`~gaitfix.dynamics.joint_torques`) and when,
  and the median over the simulated samples of ``|τ_servo − τ_pattern| / effort``
  (:func:`torque_agreement`).
- ``stabilizer`` (only with it on): how far it moved the ankles from the
  pattern [mrad], largest and RMS over the ankle joints and samples: the
  correction the pattern needed.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from gaitfix import __version__
from gaitfix.dynamics.centroidal import GRAVITY
from gaitfix.model.config import SIDES


def _pattern_name(source: str) -> str:
    """A file's base name, or an in-memory pattern's source as it is (as ``gaitfix report`` names it)."""
    path = Path(source)
    return path.name if path.suffix.lower() in (".csv", ".mcap") else source


def _mm(value: float) -> float:
    return round(float(value) * 1e3, 3)


def _stats(distance: np.ndarray) -> dict:
    """Median, max and RMS [mm] of distances (K,) [m], with the sample count."""
    if len(distance) == 0:
        return {"median_mm": 0.0, "max_mm": 0.0, "rms_mm": 0.0, "samples": 0}
    return {
        "median_mm": _mm(np.median(distance)),
        "max_mm": _mm(np.max(distance)),
        "rms_mm": _mm(np.sqrt(np.mean(distance**2))),
        "samples": int(len(distance)),
    }


def touchdown_mask(pattern, window: float) -> np.ndarray:
    """True for samples within ``window`` [s] after a contact flag went 0 → 1, shape (N,)."""
    t = pattern.t
    mask = np.zeros(len(pattern), dtype=bool)
    for side in SIDES:
        contact = pattern.foot(side).contact
        for k in np.flatnonzero(contact[1:] & ~contact[:-1]) + 1:
            mask |= (t >= t[k]) & (t <= t[k] + window + 1e-9)
    return mask


def contact_phases(contact: np.ndarray) -> list[tuple[int, int]]:
    """``(first, stop)`` sample ranges where ``contact`` (N,) is True."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], contact.astype(int), [0]])))
    return list(zip(edges[::2].tolist(), edges[1::2].tolist()))


def slip_per_phase(replay, pattern) -> dict[str, list[float]]:
    """Per side, each contact phase's largest horizontal sole displacement [m] (simulated samples only)."""
    out = {}
    for side in SIDES:
        xy = replay.sole_position[side][:, :2]
        slips = []
        for first, stop in contact_phases(pattern.foot(side).contact):
            phase = xy[first:stop]
            phase = phase[np.all(np.isfinite(phase), axis=1)]
            if len(phase):
                slips.append(float(np.max(np.linalg.norm(phase - phase[0], axis=1))))
        out[side] = slips
    return out


def placement_errors(replay, pattern) -> np.ndarray:
    """Horizontal sole-frame distances [m] from the pattern's, simulated samples flagged in contact, shape (K,)."""
    out = []
    for side in SIDES:
        foot = pattern.foot(side)
        distance = np.linalg.norm(replay.sole_position[side][:, :2] - foot.position[:, :2], axis=1)
        out.append(distance[foot.contact & np.isfinite(distance)])
    return np.concatenate(out)


def torque_agreement(replay) -> dict:
    """Per joint with an effort limit, the servo torque against the pattern's (:mod:`~gaitfix.dynamics.joint_torques`):
    each one's peak ``|τ| / effort`` and when, and the median over the simulated samples of
    ``|τ_servo − τ_pattern| / effort``; the largest such median and its joint. Empty without the records."""
    if replay.servo_torque is None or replay.pattern_torque is None:
        return {}
    simulated = np.all(np.isfinite(replay.servo_torque), axis=1)
    joints, worst = [], (None, 0.0)
    for a, (name, effort) in enumerate(replay.effort.items()):
        if not np.isfinite(effort) or not simulated.any():
            continue
        servo, wanted = replay.servo_torque[simulated, a], replay.pattern_torque[simulated, a]
        median = float(np.median(np.abs(servo - wanted))) / effort
        k = int(np.argmax(np.abs(wanted)))
        joints.append({"joint": name, "effort_nm": effort,
                       "servo_peak_ratio": round(replay.peak_torque[name] / effort, 4),
                       "t_servo_peak_s": round(replay.t_peak_torque[name], 6),
                       "pattern_peak_ratio": round(float(abs(wanted[k])) / effort, 4),
                       "t_pattern_peak_s": round(float(replay.t[simulated][k]), 6),
                       "median_difference_ratio": round(median, 6)})
        if worst[0] is None or median > worst[1]:
            worst = (name, median)
    return {"median_difference_ratio": round(worst[1], 6), "median_difference_joint": worst[0], "joints": joints}


def summarize(replay, pattern, robot, model_zmp: np.ndarray | None = None) -> dict:
    """The replay's JSON object (see the module docstring; ``schemas/replay.schema.json``).

    Args:
        replay: A :class:`~gaitfix.replay.simulate.Replay` of ``pattern``.
        pattern: The replayed pattern.
        robot: The robot.
        model_zmp: Detailed-model ZMP (N, 2) [m], for ``model_zmp_tracking`` (left out when None).
    """
    settings = replay.settings
    weight = robot.mass * GRAVITY
    valid = np.all(np.isfinite(replay.zmp), axis=1)
    flagged = pattern.foot("left").contact | pattern.foot("right").contact
    fz = np.nan_to_num(replay.force[:, 2])
    considered = valid & flagged & (fz > settings.min_force_fraction * weight)
    touchdown = touchdown_mask(pattern, settings.touchdown_window_s)
    desired = pattern.zmp[:, :2]
    distance = np.linalg.norm(np.where(valid[:, None], replay.zmp, 0.0) - desired, axis=1)
    tracking = _stats(distance[considered & ~touchdown])
    tracking["touchdown"] = _stats(distance[considered & touchdown])
    slips = slip_per_phase(replay, pattern)
    every = [s for side in SIDES for s in slips[side]]
    simulated = np.isfinite(replay.force[:, 2])
    placement = placement_errors(replay, pattern)
    ratio = {j: replay.peak_torque[j] / replay.effort[j] for j in replay.peak_torque if np.isfinite(replay.effort[j])}
    worst = max(ratio, key=ratio.get) if ratio else None
    summary = {
        "gaitfix_version": __version__,
        "pattern": _pattern_name(pattern.source),
        "robot": robot.name,
        "samples": len(pattern),
        "fell": bool(replay.fell),
        "t_fall_s": replay.t_fall,
        "duration_s": round(pattern.duration, 6),
        "simulated_s": round(replay.simulated_s, 6),
        "realtime_factor": round(replay.realtime_factor, 2),
        "zmp_tracking": tracking,
        "slip": {
            "max_mm": _mm(max(every, default=0.0)),
            "total_mm": _mm(sum(every)),
            "phases": len(every),
            **{side: {"max_mm": _mm(max(slips[side], default=0.0)), "total_mm": _mm(sum(slips[side]))}
               for side in SIDES},
        },
        "placement": {
            "max_mm": _mm(np.max(placement, initial=0.0)),
            "rms_mm": _mm(np.sqrt(np.mean(placement**2))) if len(placement) else 0.0,
        },
        "contact": {
            "max_force_ratio": round(float(np.max(fz[simulated], initial=0.0)) / weight, 4),
            "mean_force_ratio": round(float(np.mean(fz[simulated])) / weight, 4) if simulated.any() else 0.0,
        },
        "body": {
            "initial_height_m": round(replay.initial_height, 6),
            "min_height_m": round(float(np.nanmin(replay.base_position[:, 2])), 6) if simulated.any() else None,
            "max_tilt_rad": round(float(np.nanmax(replay.tilt)), 6) if simulated.any() else None,
        },
        "torque": {
            "joint": worst,
            "max_ratio": round(ratio[worst], 4) if worst else None,
            "t_max_s": None if worst is None or replay.t_peak_torque is None else round(replay.t_peak_torque[worst], 6),
            "over_limit": sorted(j for j, r in ratio.items() if r > 1.0),
            **torque_agreement(replay),
        },
        "settings": {k: (v if not isinstance(v, float) else round(v, 9)) for k, v in settings.as_dict().items()},
    }
    if replay.ankle_offsets is not None:
        offsets = replay.ankle_offsets[simulated].reshape(-1)
        summary["stabilizer"] = {
            "max_offset_mrad": round(float(np.max(np.abs(offsets), initial=0.0)) * 1e3, 3),
            "rms_offset_mrad": round(float(np.sqrt(np.mean(offsets**2))) * 1e3, 3) if len(offsets) else 0.0,
        }
    if model_zmp is not None:
        model_distance = np.linalg.norm(np.where(valid[:, None], replay.zmp, 0.0) - model_zmp, axis=1)
        ok = considered & ~touchdown & np.all(np.isfinite(model_zmp), axis=1)
        summary["model_zmp_tracking"] = _stats(model_distance[ok])
    return summary
