"""The gait pattern: time series of desired ZMP, feet and body.

A :class:`GaitPattern` is an immutable, ordered set of named columns (numpy
float64 arrays of shape (N,)), exactly the columns of the file contract in
``docs/gait-pattern.md``. Structured views (``zmp`` as (N, 3), ``body_position``, a
foot's pose, …) are derived from the columns on demand, so reading a file
and writing it back never loses or reorders anything.

All quantities are SI (s, m, rad, N) in the world frame: x forward, y left,
z up, ground at z = 0; orientations are roll, pitch, yaw with
``R = Rz(yaw) Ry(pitch) Rx(roll)``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

from gaitfix.errors import PatternError

POSE_SUFFIXES = ("x", "y", "z", "roll", "pitch", "yaw")
FOOT_PREFIX = {"left": "lfoot", "right": "rfoot"}

REQUIRED_COLUMNS: tuple[str, ...] = (
    ("t", "zmp_x", "zmp_y")
    + tuple(f"body_{s}" for s in POSE_SUFFIXES)
    + tuple(f"lfoot_{s}" for s in POSE_SUFFIXES)
    + tuple(f"rfoot_{s}" for s in POSE_SUFFIXES)
    + ("lfoot_contact", "rfoot_contact")
)
"""Columns every pattern has."""

BODY_POSITION_COLUMNS = ("body_x", "body_y", "body_z")
"""The root link's position [m]; a file may give the CoM instead (:data:`COM_COLUMNS`)."""
COM_COLUMNS = ("com_x", "com_y", "com_z")
"""The CoM [m], which a file may give in place of :data:`BODY_POSITION_COLUMNS` (cart-table
planners plan it); only a robot turns it into the root position (:mod:`gaitfix.kinematics.com_input`),
so a :class:`GaitPattern` never holds it."""

OPTIONAL_COLUMNS: tuple[str, ...] = (
    "zmp_z",
    "fz",
    "zmp0_x",
    "zmp0_y",
    "mdfd_mx",
    "mdfd_my",
    "mdfd_fx",
    "mdfd_fy",
    "pend_x",
    "pend_y",
    "wheel_pitch",
    "wheel_roll",
)
"""Named optional columns; ``q_<joint>`` and ``x_<anything>`` are accepted too."""

OPTIONAL_PREFIXES = ("q_", "x_")
CONTACT_COLUMNS = ("lfoot_contact", "rfoot_contact")
POINT_COLUMNS: tuple[str, ...] = (
    "zmp_x",
    "zmp_y",
    "zmp_z",
    "zmp0_x",
    "zmp0_y",
    *(f"{p}_{a}" for p in ("body", "lfoot", "rfoot") for a in "xyz"),
)
"""Columns of points [m], checked for values that look like millimetres against the soles' middle."""
VECTOR_COLUMNS = ("pend_x", "pend_y")
"""Columns of displacements [m], checked for values that look like millimetres."""
TILT_COLUMNS: tuple[str, ...] = tuple(f"{p}_{a}" for p in ("body", "lfoot", "rfoot") for a in ("roll", "pitch"))
"""Columns of tilts [rad], checked for values that look like degrees."""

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
YAW_COLUMNS: tuple[str, ...] = tuple(f"{p}_yaw" for p in ("lfoot", "rfoot", "body"))
"""Columns of headings [rad], checked for turning rates that look like degrees (the soles first: a swing
turns them faster than the body)."""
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
MAX_SOLE_HEIGHT_IN_CONTACT = 0.002
"""[m] A foot in contact must have its sole frame within this of the ground."""
MAX_TIME_JITTER = 1e-6
"""Relative deviation of a time step from the mean step that is still uniform."""


def time_step_problem(dt: float) -> str | None:
    """Why ``dt`` [s] cannot be a pattern's sample period (outside [:data:`MIN_TIME_STEP`,
    :data:`MAX_TIME_STEP`], give or take :data:`MAX_TIME_JITTER` of it: rounding), or None."""
    if MIN_TIME_STEP * (1 - MAX_TIME_JITTER) <= dt <= MAX_TIME_STEP * (1 + MAX_TIME_JITTER):
        return None
    return f"time step {dt!r} s is outside [{MIN_TIME_STEP:g}, {MAX_TIME_STEP:g}] s (10 Hz to 10 kHz)"


def is_known_column(name: str) -> bool:
    """Whether ``name`` is a column the contract allows."""
    return (
        name in REQUIRED_COLUMNS
        or name in OPTIONAL_COLUMNS
        or any(name.startswith(p) and len(name) > len(p) for p in OPTIONAL_PREFIXES)
    )


@dataclass(frozen=True)
class FootTrajectory:
    """One sole frame over time.

    Attributes:
        position: Sole frame origin in the world [m], shape (N, 3).
        rpy: Sole frame roll, pitch, yaw [rad], shape (N, 3).
        contact: True where the foot supports, shape (N,).
    """

    position: np.ndarray
    rpy: np.ndarray
    contact: np.ndarray


@dataclass(frozen=True)
class GaitPattern:
    """A validated gait pattern (see the module docstring).

    Build one with :meth:`from_columns`; it checks the contract and raises
    :class:`~gaitfix.errors.PatternError` naming row and column.

    Attributes:
        columns: Column name to float64 array of shape (N,), in file order.
        source: Where it came from (file name), for messages.
        file_rows: The samples' 1-based data rows in ``source``, shape (N,), when they are not
            1 … N (a window or a selection of a longer pattern); see :meth:`row`.
    """

    columns: Mapping[str, np.ndarray]
    source: str = "<pattern>"
    file_rows: np.ndarray | None = field(default=None, repr=False, compare=False)

    @classmethod
    def from_columns(cls, columns: Mapping[str, np.ndarray], source: str = "<pattern>",
                     file_rows: np.ndarray | None = None, copy: bool = True) -> "GaitPattern":
        """Validate ``columns`` and wrap them in a pattern.

        Args:
            columns: Ordered mapping of column name to values; each becomes a
                read-only float64 array of shape (N,).
            source: File name used in error messages.
            file_rows: The samples' rows in ``source`` if not 1 … N (see the attribute).
            copy: Copy the values; False: float64 arrays are used as they are (made read-only),
                for a reader handing over arrays nobody else holds (a long pattern is not held twice).
        """
        frozen = {}
        for name, values in columns.items():
            array = (np.array if copy else np.asarray)(values, dtype=np.float64).reshape(-1)
            array.setflags(write=False)
            frozen[name] = array
        pattern = cls(MappingProxyType(frozen), source, file_rows)
        validate(pattern)
        return pattern

    # -- structured views -------------------------------------------------
    def __len__(self) -> int:
        return len(self.columns["t"])

    @property
    def t(self) -> np.ndarray:
        """Time [s], shape (N,)."""
        return self.columns["t"]

    @property
    def dt(self) -> float:
        """Sample period [s] (mean step)."""
        return float((self.t[-1] - self.t[0]) / (len(self) - 1)) if len(self) > 1 else 0.0

    @property
    def duration(self) -> float:
        """Time from the first to the last sample [s]."""
        return float(self.t[-1] - self.t[0])

    def stack(self, *names: str, default: float | None = None) -> np.ndarray:
        """Columns side by side, shape (N, len(names)); a missing one is ``default`` if given."""
        n = len(self)
        out = np.empty((n, len(names)))
        for i, name in enumerate(names):
            if name in self.columns:
                out[:, i] = self.columns[name]
            elif default is not None:
                out[:, i] = default
            else:
                raise KeyError(name)
        return out

    @property
    def zmp(self) -> np.ndarray:
        """Desired ZMP [m], shape (N, 3); ``zmp_z`` defaults to 0."""
        return self.stack("zmp_x", "zmp_y", "zmp_z", default=0.0)

    @property
    def body_position(self) -> np.ndarray:
        """Root link origin in the world [m], shape (N, 3)."""
        return self.stack("body_x", "body_y", "body_z")

    @property
    def body_rpy(self) -> np.ndarray:
        """Root link roll, pitch, yaw [rad], shape (N, 3)."""
        return self.stack("body_roll", "body_pitch", "body_yaw")

    def foot(self, side: str) -> FootTrajectory:
        """The ``"left"`` or ``"right"`` sole frame trajectory."""
        prefix = FOOT_PREFIX[side]
        return FootTrajectory(
            position=self.stack(f"{prefix}_x", f"{prefix}_y", f"{prefix}_z"),
            rpy=self.stack(f"{prefix}_roll", f"{prefix}_pitch", f"{prefix}_yaw"),
            contact=self.columns[f"{prefix}_contact"] > 0.5,
        )

    @property
    def in_flight(self) -> np.ndarray:
        """True where no foot is in contact by the flags, shape (N,)."""
        return (self.columns["lfoot_contact"] < 0.5) & (self.columns["rfoot_contact"] < 0.5)

    @property
    def joint_columns(self) -> dict[str, np.ndarray]:
        """``q_<joint>`` columns as joint name to angle [rad]."""
        return {name[2:]: v for name, v in self.columns.items() if name.startswith("q_")}

    # -- derived patterns -------------------------------------------------
    def rows(self, start: int, stop: int | None = None) -> "GaitPattern":
        """Samples ``start`` … ``stop − 1`` (views of the columns; at least one sample)."""
        return GaitPattern(MappingProxyType({k: v[start:stop] for k, v in self.columns.items()}), self.source,
                           self._file_rows(slice(start, stop)))

    def then(self, following: "GaitPattern") -> "GaitPattern":
        """These samples followed by ``following``'s (same columns; computed: no checks)."""
        columns = {k: np.concatenate([v, following.columns[k]]) for k, v in self.columns.items()}
        rows = np.concatenate([self.row_numbers(), following.row_numbers()])
        return GaitPattern(MappingProxyType(columns), self.source, rows)

    def row(self, k: int) -> int:
        """The 1-based data row in ``source`` of sample ``k``, for messages."""
        return int(self.file_rows[k]) if self.file_rows is not None else k + 1

    def row_numbers(self) -> np.ndarray:
        """The 1-based data rows in ``source`` of all samples, shape (N,) (:meth:`row` of each)."""
        return self._file_rows(slice(None))

    def _file_rows(self, index) -> np.ndarray:
        """:attr:`file_rows` of the samples ``index`` (a slice, a boolean mask or row indices)."""
        if self.file_rows is not None:
            return self.file_rows[index]
        if isinstance(index, slice):  # without numbering every sample of a long pattern first
            return np.arange(*index.indices(len(self))) + 1
        index = np.asarray(index)
        return (np.flatnonzero(index) if index.dtype == bool else index) + 1

    def distinct(self, *arrays: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Where the samples repeat the one before (a pattern at rest, its padded end).

        A sample repeats the previous one when it has the same value in every column but ``t``
        and the same row in each of ``arrays`` (N, …). Returns ``(first, inverse)``: the rows that
        do not repeat (M,) and, per sample, the index into ``first`` of the row it equals (N,), so
        that a per-sample function ``f`` of the rows has ``f(rows)[inverse] == f(rows[first])[inverse]``.
        """
        n = len(self)
        if n < 2:  # nothing to repeat (a pattern's distinct samples, taken again)
            return np.arange(n), np.zeros(n, dtype=int)
        same = np.ones(n - 1, dtype=bool)
        for name, values in self.columns.items():
            if name != "t":
                same &= values[1:] == values[:-1]
        for values in arrays:
            same &= np.all((values[1:] == values[:-1]).reshape(n - 1, -1), axis=1)
        new = np.concatenate([[True], ~same])
        return np.flatnonzero(new), np.cumsum(new) - 1

    def take(self, index: np.ndarray) -> "GaitPattern":
        """The samples ``index`` (a boolean mask or row indices), e.g. those still to be solved."""
        return GaitPattern(MappingProxyType({k: v[index] for k, v in self.columns.items()}), self.source,
                           self._file_rows(index))

    def head(self, count: int) -> "GaitPattern":
        """The first ``count`` samples (at least 2)."""
        rows = None if self.file_rows is None else self.file_rows[: max(count, 2)]
        return GaitPattern.from_columns({k: v[: max(count, 2)] for k, v in self.columns.items()}, self.source, rows)

    def padded(self, seconds: float) -> "GaitPattern":
        """This pattern followed by ``seconds`` [s] of rest: copies of the last sample, time running on."""
        extra = int(round(seconds / self.dt))
        steps = np.arange(1, extra + 1)
        columns = {name: np.concatenate([v, np.full(extra, v[-1])]) for name, v in self.columns.items()}
        columns["t"] = np.concatenate([self.t, self.t[-1] + steps * self.dt])
        return GaitPattern.from_columns(columns, self.source)

    def replaced(self, **updates: np.ndarray) -> "GaitPattern":
        """Columns replaced or appended without the contract checks: for computed columns of a
        pattern already checked (the checks cost more than a stage's arithmetic on long patterns)."""
        return GaitPattern(MappingProxyType({**self.columns, **updates}), self.source, self.file_rows)

    def with_columns(self, **updates: np.ndarray) -> "GaitPattern":
        """A new, validated pattern with columns replaced or appended (in call order)."""
        merged = dict(self.columns)
        merged.update(updates)
        return GaitPattern.from_columns(merged, self.source, self.file_rows)


def gives_com(names, source: str = "<pattern>") -> bool:
    """Whether the column ``names`` give the CoM (``com_x, com_y, com_z``) in place of the root position.

    Raises:
        PatternError: ``com_*`` together with ``body_x``, ``body_y`` or ``body_z``, or only some of
            ``com_x, com_y, com_z``; names the columns.
    """
    com = [c for c in COM_COLUMNS if c in names]
    if not com:
        return False
    body = [c for c in BODY_POSITION_COLUMNS if c in names]
    if body:
        raise PatternError(f"both {', '.join(com)} (the CoM) and {', '.join(body)} (the root link) are given; "
                           "keep one of the two", source, column=com[0])
    missing = [c for c in COM_COLUMNS if c not in names]
    if missing:
        raise PatternError(f"{', '.join(com)} without {', '.join(missing)}; give all of com_x, com_y, com_z "
                           "or body_x, body_y, body_z", source, column=missing[0])
    return True


def _fail(pattern: GaitPattern, message: str, row: int | None = None, column: str | None = None):
    t = float(pattern.columns["t"][row]) if row is not None and "t" in pattern.columns else None
    raise PatternError(message, pattern.source, None if row is None else pattern.row(row), column, t)


def validate(pattern: GaitPattern) -> None:
    """Check a pattern against the file contract; raise PatternError on the first problem.

    Checks, in order: CoM columns (:func:`gives_com`), unknown and missing columns, equal lengths, NaN/Inf,
    time strictly increasing, its step within [:data:`MIN_TIME_STEP`, :data:`MAX_TIME_STEP`] and uniform,
    contact flags 0/1, positions and angles that
    look like millimetres and degrees (:func:`_check_units`), feet in contact off the ground.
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
    for prefix in FOOT_PREFIX.values():
        z, contact = cols[f"{prefix}_z"], cols[f"{prefix}_contact"]
        bad = np.flatnonzero((contact == 1.0) & (np.abs(z) > MAX_SOLE_HEIGHT_IN_CONTACT))
        if bad.size:
            _fail(
                pattern,
                f"foot in contact but its sole is {z[bad[0]] * 1e3:.1f} mm off the ground "
                f"(at most {MAX_SOLE_HEIGHT_IN_CONTACT * 1e3:g} mm)",
                int(bad[0]),
                f"{prefix}_z",
            )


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
