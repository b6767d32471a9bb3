"""The gait pattern: time series of desired ZMP, feet and body.

A :class:`GaitPattern` is an immutable, ordered set of named columns (numpy
float64 arrays of shape (N,)), exactly the columns of the file contract in
docs/gait-pattern.md. Structured views (``zmp`` as (N, 3), ``body_position``, a
foot's pose, …) are derived from the columns on demand, so reading a file
and writing it back never loses or reorders anything.

All quantities are SI (s, m, rad, N) in the world frame: x forward, y left,
z up; the ground is where the soles in contact are (:mod:`gaitfix.pattern.surfaces`); orientations are roll, pitch, yaw with
``R = Rz(yaw) Ry(pitch) Rx(roll)``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

from gaitfix.pattern.columns import FOOT_PREFIX
from gaitfix.pattern.contract import validate
from gaitfix.pattern.surfaces import zmp_height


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
        """Desired ZMP [m], shape (N, 3); without ``zmp_z``, its height is that of the surface under it
        (:func:`~gaitfix.pattern.surfaces.zmp_height`: 0 on a level floor at z = 0)."""
        if "zmp_z" in self.columns:
            return self.stack("zmp_x", "zmp_y", "zmp_z")
        out = self.stack("zmp_x", "zmp_y", default=0.0)
        return np.concatenate([out, zmp_height(self.columns)[:, None]], axis=1)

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
