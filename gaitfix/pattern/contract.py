"""The contract a gait pattern keeps (docs/gait-pattern.md), checked when one is built.

:func:`validate` checks, in order: CoM columns, unknown and missing columns, equal lengths, NaN and
infinity, time strictly increasing with a uniform step in [:data:`MIN_TIME_STEP`,
:data:`MAX_TIME_STEP`], contact flags 0 or 1, values that look like millimetres or degrees
(:data:`MAX_SPAN`, :data:`MAX_TILT`, :data:`MAX_YAW_RATE`, …), soles in contact not at rest on their
surface (:func:`_check_contacts`: no vertical motion over a contact phase, slope within :data:`MAX_SLOPE`). The
first problem is a :class:`~gaitfix.errors.PatternError` naming the row, the column and the time.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from gaitfix.errors import PatternError
from gaitfix.pattern.columns import (
    CONTACT_COLUMNS,
    FOOT_PREFIX,
    OPTIONAL_COLUMNS,
    POINT_COLUMNS,
    REQUIRED_COLUMNS,
    TILT_COLUMNS,
    VECTOR_COLUMNS,
    YAW_COLUMNS,
    gives_com,
    is_known_column,
)
from gaitfix.pattern.surfaces import sole_slope

if TYPE_CHECKING:
    from gaitfix.pattern.gait_pattern import GaitPattern

MAX_SPAN = 10.0
"""[m] No point of a pattern is further than this from the middle of its two soles, no displacement longer:
a humanoid's body, ZMP and feet stay within a few leg lengths of each other. Scale-free in the sense that it
measures no absolute position (a pattern may lie anywhere in its world frame); beyond it the file is taken
for millimetres (a body 0.8 m above the soles is 800 in millimetres)."""
MAX_TILT = 0.5 * np.pi
"""[rad] A body or sole rolled or pitched further is taken for an angle in degrees (5° would read 5 rad)."""
MAX_YAW_RATE = 6 * np.pi
"""[rad/s] A body or sole turning faster between two samples (three turns a second; gaitfix's and PlaCo's
turning walks turn at most 2.5 rad/s) is taken for an angle in degrees: a walk turning 10° a step in degrees
turns its soles at 60–140 "rad/s", its body at 23–56. Scale-free in that it measures no heading (a yaw may
have any value and accumulate past 2π over a long walk; a step of 2π between samples is no turn)."""
MAX_YAW = 1e6
"""[rad] No heading is larger (159155 turns): beyond it a yaw has lost the precision of an angle."""
MAX_JOINT_ANGLE = 4 * np.pi
"""[rad] A ``q_<joint>`` angle beyond two turns is taken for degrees (a knee bent 40° would read 40 rad)."""
MAX_COORDINATE = 1e8
"""[m] No point of a pattern is further from its world origin (2.5 times around the Earth: UTM and
Earth-centred frames stay within 1e7 m); beyond it a position has lost its precision (1e8 m keeps 15 nm)
and its products overflow."""
MIN_TIME_STEP = 1e-4
"""[s] The shortest sample period gaitfix takes (10 kHz): a shorter one is another unit than seconds."""
MAX_TIME_STEP = 0.1
"""[s] The longest sample period gaitfix takes (10 Hz): no gait's dynamics are sampled by fewer."""
MAX_SOLE_MOTION_IN_CONTACT = 0.002
"""[m] A sole in contact stays within this of where it touched down, vertically (its frame origin here; every
corner of its rectangle in :func:`~gaitfix.dynamics.support.check_soles_on_ground`): it rests on its surface."""
MAX_SLOPE = np.radians(30.0)
"""[rad] The steepest surface a sole in contact may lie on (its z axis at most this from the vertical): 30°, the
steepest ramp or stair flight a humanoid's pattern is planned for; a steeper "slope" is a foot tilted in error."""
MAX_TIME_JITTER = 1e-6
"""Relative deviation of a time step from the mean step that is still uniform."""


def time_step_problem(dt: float) -> str | None:
    """Why ``dt`` [s] cannot be a pattern's sample period (outside [:data:`MIN_TIME_STEP`,
    :data:`MAX_TIME_STEP`], give or take :data:`MAX_TIME_JITTER` of it: rounding), or None."""
    if MIN_TIME_STEP * (1 - MAX_TIME_JITTER) <= dt <= MAX_TIME_STEP * (1 + MAX_TIME_JITTER):
        return None
    return f"time step {dt!r} s is outside [{MIN_TIME_STEP:g}, {MAX_TIME_STEP:g}] s (10 Hz to 10 kHz)"


def _fail(pattern: GaitPattern, message: str, row: int | None = None, column: str | None = None):
    t = float(pattern.columns["t"][row]) if row is not None and "t" in pattern.columns else None
    raise PatternError(message, pattern.source, None if row is None else pattern.row(row), column, t)


def validate(pattern: GaitPattern) -> None:
    """Check a pattern against the file contract; raise PatternError on the first problem.

    Checks, in order: CoM columns (:func:`gives_com`), unknown and missing columns, equal lengths, NaN/Inf,
    time strictly increasing, its step within [:data:`MIN_TIME_STEP`, :data:`MAX_TIME_STEP`] and uniform,
    contact flags 0/1, positions and angles that
    look like millimetres and degrees (:func:`_check_units`), soles in contact not at rest on their surface
    (:func:`_check_contacts`).
    """
    cols = pattern.columns
    if gives_com(cols, pattern.source):
        _fail(pattern, "com_x, com_y, com_z give the CoM, not the root link (body_x, body_y, body_z); converting "
                       "them needs the robot: read the file with one (compensate, report, replay --robot)")
    for name in cols:
        if not is_known_column(name):
            _fail(
                pattern,
                f"unknown column {name!r}; valid columns are {', '.join(REQUIRED_COLUMNS)}, "
                f"optional {', '.join(OPTIONAL_COLUMNS)}, q_<joint> and x_<anything>",
            )
    missing = [c for c in REQUIRED_COLUMNS if c not in cols]
    if missing:
        _fail(pattern, f"missing column(s) {', '.join(missing)}")
    n = len(cols["t"])
    if n < 2:
        _fail(pattern, f"a pattern needs at least 2 samples, got {n}")
    for name, values in cols.items():
        if len(values) != n:
            _fail(pattern, f"has {len(values)} values, column t has {n}", column=name)
    for name, values in cols.items():
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            _fail(pattern, f"value {float(values[bad[0]])!r} is not a finite number", int(bad[0]), name)
    t = cols["t"]
    step = np.diff(t)
    bad = np.flatnonzero(step <= 0)
    if bad.size:
        k = int(bad[0]) + 1
        _fail(pattern, f"time {float(t[k])!r} does not increase (previous {float(t[k - 1])!r})", k, "t")
    # The median, not the mean: one dropped or doubled sample must be blamed on its own row.
    typical = _median(step)
    if time_step_problem(typical) is not None:
        k = int(np.flatnonzero([time_step_problem(dt) is not None for dt in step.tolist()])[0]) + 1
        unit = "milliseconds" if typical > MAX_TIME_STEP else "another unit than seconds"
        _fail(pattern, f"{time_step_problem(float(step[k - 1]))}; t is in seconds (is it in {unit}?)", k, "t")
    bad = np.flatnonzero(np.abs(step - typical) > MAX_TIME_JITTER * typical)
    if bad.size:
        k = int(bad[0]) + 1
        _fail(pattern, f"non-uniform time step {float(step[k - 1])!r} s (typical step {typical!r} s)", k, "t")
    for name in CONTACT_COLUMNS:
        values = cols[name]
        bad = np.flatnonzero((values != 0.0) & (values != 1.0))
        if bad.size:
            _fail(pattern, f"contact flag {float(values[bad[0]])!r} must be 0 or 1", int(bad[0]), name)
    _check_units(pattern)
    _check_contacts(pattern)


def contact_phase_starts(contact: np.ndarray) -> np.ndarray:
    """Per sample the index of the first sample of its contact phase (the run of 1s it is in), −1 where
    ``contact`` (N,) is 0; shape (N,) int64."""
    on = contact > 0.5
    index = np.arange(len(on))
    touchdown = on & ~np.concatenate([[False], on[:-1]])
    return np.where(on, np.maximum.accumulate(np.where(touchdown, index, -1)), -1)


def _check_contacts(pattern: GaitPattern) -> None:
    """Fail on the first sole in contact not at rest on its surface: its frame origin more than
    :data:`MAX_SOLE_MOTION_IN_CONTACT` above or below where it touched down (the first sample of its contact
    phase), or its slope ``acos(cos θ cos φ)`` beyond :data:`MAX_SLOPE`."""
    cols = pattern.columns
    for prefix in FOOT_PREFIX.values():
        z, contact = cols[f"{prefix}_z"], cols[f"{prefix}_contact"]
        start = contact_phase_starts(contact)
        on = start >= 0
        moved = np.zeros(len(z))
        moved[on] = z[on] - z[start[on]]
        bad = np.flatnonzero(np.abs(moved) > MAX_SOLE_MOTION_IN_CONTACT)
        if bad.size:
            k = int(bad[0])
            _fail(pattern, f"foot in contact but its sole is {abs(moved[k]) * 1e3:.1f} mm off the ground "
                  f"({'above' if moved[k] > 0 else 'below'} where it touched down at row {pattern.row(int(start[k]))}; "
                  f"at most {MAX_SOLE_MOTION_IN_CONTACT * 1e3:g} mm: a sole in contact rests on its surface)",
                  k, f"{prefix}_z")
        slope = np.where(on, sole_slope(cols, prefix), 0.0)
        bad = np.flatnonzero(slope > MAX_SLOPE)
        if bad.size:
            k = int(bad[0])
            column = f"{prefix}_pitch" if abs(cols[f"{prefix}_pitch"][k]) >= abs(cols[f"{prefix}_roll"][k]) \
                else f"{prefix}_roll"
            _fail(pattern, f"foot in contact on a surface sloping {np.degrees(slope[k]):.1f} degrees (roll "
                  f"{cols[f'{prefix}_roll'][k]!r}, pitch {cols[f'{prefix}_pitch'][k]!r} rad); at most "
                  f"{np.degrees(MAX_SLOPE):g} degrees", k, column)


def _check_units(pattern: GaitPattern) -> None:
    """Fail on the first value that looks like millimetres or degrees, wherever the world frame's origin is.

    Per sample and axis: a point further than :data:`MAX_COORDINATE` from the origin (no unit: no world),
    the right sole further than :data:`MAX_SPAN` from the left one, another point column further than it
    from the soles' middle ``(p_left + p_right) / 2``; a displacement column longer than it; a roll or pitch
    beyond :data:`MAX_TILT`; a yaw beyond :data:`MAX_YAW`, or turning faster than :data:`MAX_YAW_RATE`
    from the sample before, the right sole's heading further than :data:`MAX_TILT` from the left one's, the
    body's further than it from theirs (angle differences taken modulo 2π, so a heading wrapped into
    [-π, π) or accumulated past 2π is what it is); a ``q_<joint>`` angle beyond :data:`MAX_JOINT_ANGLE`.
    """
    cols = pattern.columns
    for name in POINT_COLUMNS:
        if name in cols:
            _beyond(pattern, name, np.abs(cols[name]), MAX_COORDINATE, "position {value!r} m is beyond "
                    f"{MAX_COORDINATE:g} m from the world origin (2.5 times around the Earth): no world frame "
                    "is that large (a damaged file?)")
    metres = f"beyond {MAX_SPAN:g} m; positions are in metres (is this file in millimetres?)"
    for axis in "xyz":
        left, right = cols[f"lfoot_{axis}"], cols[f"rfoot_{axis}"]
        _beyond(pattern, f"rfoot_{axis}", np.abs(right - left), MAX_SPAN, "position {value!r} m is {size:.6g} m "
                f"from the left sole along {axis}, {metres}")
        middle = 0.5 * (left + right)
        for name in POINT_COLUMNS:
            if name.endswith(axis) and name in cols and not name.startswith(("lfoot", "rfoot")):
                _beyond(pattern, name, np.abs(cols[name] - middle), MAX_SPAN, "position {value!r} m is {size:.6g} m "
                        f"from the soles' middle along {axis}, {metres}")
    for name in VECTOR_COLUMNS:
        if name in cols:
            _beyond(pattern, name, np.abs(cols[name]), MAX_SPAN, "displacement {value!r} m is " + metres)
    for name in TILT_COLUMNS:
        _beyond(pattern, name, np.abs(cols[name]), MAX_TILT,
                "tilt {value!r} rad is beyond 90 degrees; angles are in radians (is this file in degrees?)")
    radians = "angles are in radians (is this file in degrees?)"
    for name in YAW_COLUMNS:
        _beyond(pattern, name, np.abs(cols[name]), MAX_YAW,
                f"yaw {{value!r}} rad is beyond {MAX_YAW:g} rad (159155 turns): no heading (a damaged file?)")
    dt = _median(np.diff(cols["t"]))
    for name in YAW_COLUMNS:
        turn = np.abs(_wrapped(np.diff(cols[name])))  # [rad], in [0, π]
        _beyond(pattern, name, np.concatenate([[0.0], turn / dt]), MAX_YAW_RATE,
                f"yaw {{value!r}} rad turns {{size:.3g}} rad/s from the sample before (one {dt:.3g} s step), "
                f"beyond {MAX_YAW_RATE:.3g} rad/s (three turns a second); {radians}")
    left, right = cols["lfoot_yaw"], cols["rfoot_yaw"]
    _beyond(pattern, "rfoot_yaw", np.abs(_wrapped(right - left)), MAX_TILT, "yaw {value!r} rad is {size:.3g} rad "
            f"from the left sole's heading, beyond 90 degrees; {radians}")
    middle = left + 0.5 * _wrapped(right - left)
    _beyond(pattern, "body_yaw", np.abs(_wrapped(cols["body_yaw"] - middle)), MAX_TILT, "yaw {value!r} rad is "
            f"{{size:.3g}} rad from the soles' mean heading, beyond 90 degrees; {radians}")
    for name in cols:
        if name.startswith("q_"):
            _beyond(pattern, name, np.abs(cols[name]), MAX_JOINT_ANGLE,
                    f"joint angle {{value!r}} rad is beyond 4π rad (two turns); {radians}")


def _beyond(pattern: GaitPattern, name: str, size: np.ndarray, bound: float, message: str) -> None:
    """Fail at the first sample whose ``size`` (N,) exceeds ``bound``, ``message`` formatted with the column's
    ``value`` and the ``size`` there."""
    bad = np.flatnonzero(size > bound)
    if bad.size:
        k = int(bad[0])
        _fail(pattern, message.format(value=float(pattern.columns[name][k]), size=float(size[k])), k, name)


def _wrapped(angles: np.ndarray) -> np.ndarray:
    """``angles`` [rad] taken modulo 2π into [-π, π)."""
    return np.remainder(angles + np.pi, 2 * np.pi) - np.pi


def _median(values: np.ndarray) -> float:
    """``np.median`` of a non-empty 1-D array, without its first call's import of ``numpy.ma``."""
    middle = len(values) // 2
    if len(values) % 2:
        return float(np.partition(values, middle)[middle])
    low, high = np.partition(values, (middle - 1, middle))[middle - 1:middle + 1]
    return float(0.5 * (low + high))
