"""Comparing two gait patterns column by column, within a tolerance (``gaitfix diff``).

Two patterns are compared on the same columns (by name, time included) and
the same number of samples. A value ``a`` of the first pattern differs from
the value ``b`` of the second (the reference, e.g. a golden file) when::

    |a - b| > atol + rtol * |b|

the negation of ``numpy.isclose(a, b, rtol, atol)``: the relative part is
relative to the second pattern. ``atol`` is in the columns' own units
([s], [m], [rad], [N], [N·m]); ``atol = rtol = 0`` asks for equal numbers
(``0.0 == -0.0``). Patterns are validated on reading, so every value is
finite::

    from gaitfix.pattern.diff import compare_patterns
    diff = compare_patterns(read_pattern("out.csv"), read_pattern("golden.mcap"), atol=1e-7)
    if not diff.equal:
        print(diff.first, diff.worst)
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from gaitfix.errors import InputError
from gaitfix.pattern.gait_pattern import GaitPattern


@dataclass(frozen=True)
class Difference:
    """One compared value.

    Attributes:
        column: Column name.
        row: 1-based sample (data row of the CSV file).
        t: Time of that sample in the first pattern [s].
        a: Value in the first pattern.
        b: Value in the second pattern.
    """

    column: str
    row: int
    t: float
    a: float
    b: float

    @property
    def abs(self) -> float:
        """``|a - b|`` in the column's units."""
        return abs(self.a - self.b)


@dataclass(frozen=True)
class PatternDiff:
    """The outcome of :func:`compare_patterns`.

    Attributes:
        columns: The compared columns, in the first pattern's order.
        samples: Number of samples of each pattern.
        atol: Absolute tolerance used [column units].
        rtol: Relative tolerance used.
        count: Number of values beyond tolerance (over all columns and samples).
        differing: Columns with at least one value beyond tolerance, in order.
        first: The earliest value beyond tolerance (lowest row, then column
            order), or None.
        worst: The value beyond tolerance with the largest ``|a - b|``, or None.
        largest: The value with the largest ``|a - b|`` whether beyond
            tolerance or not (the first one if all are equal): how close equal
            patterns are.
    """

    columns: tuple[str, ...]
    samples: int
    atol: float
    rtol: float
    count: int
    differing: tuple[str, ...]
    first: Difference | None
    worst: Difference | None
    largest: Difference

    @property
    def equal(self) -> bool:
        """True when every value is within tolerance."""
        return self.count == 0


def compare_patterns(
    a: GaitPattern,
    b: GaitPattern,
    *,
    atol: float,
    rtol: float = 0.0,
    columns: Sequence[str] | None = None,
) -> PatternDiff:
    """Compare ``a`` with the reference ``b`` column by column (see the module docstring).

    Args:
        a: First pattern.
        b: Second pattern, the reference of ``rtol``.
        atol: Absolute tolerance [column units], >= 0 (``gaitfix diff``'s
            default is 1e-9).
        rtol: Relative tolerance, >= 0 (a fraction of ``|b|``).
        columns: Only these columns (in ``a``'s order); None for all, in which
            case both patterns must have the same set of columns.

    Raises:
        InputError: A negative tolerance, patterns that cannot be compared
            (columns missing on one side, named in the message; different
            numbers of samples), or a ``columns`` name that is not in both
            patterns (the message lists those that are).
    """
    if not (atol >= 0 and rtol >= 0):
        raise InputError(f"tolerances must be >= 0, got atol {atol!r}, rtol {rtol!r}")
    names = _compared_columns(a, b, columns)
    if len(a) != len(b):
        raise InputError(f"{a.source} has {len(a)} samples, {b.source} has {len(b)}: they cannot be compared")
    va, vb = a.stack(*names), b.stack(*names)  # (N, C)
    gap = np.abs(va - vb)
    beyond = gap > atol + rtol * np.abs(vb)

    def at(row: int, col: int) -> Difference:
        return Difference(names[col], row + 1, float(a.t[row]), float(va[row, col]), float(vb[row, col]))

    largest = at(*np.unravel_index(int(np.argmax(gap)), gap.shape))
    hits = np.argwhere(beyond)  # row-major: by sample, then column
    if not hits.size:
        return PatternDiff(names, len(a), atol, rtol, 0, (), None, None, largest)
    worst = np.unravel_index(int(np.argmax(np.where(beyond, gap, -1.0))), gap.shape)
    differing = tuple(name for name, hit in zip(names, beyond.any(axis=0)) if hit)
    return PatternDiff(names, len(a), atol, rtol, len(hits), differing, at(*hits[0]), at(*worst), largest)


def _compared_columns(a: GaitPattern, b: GaitPattern, columns: Iterable[str] | None) -> tuple[str, ...]:
    """The columns to compare, in ``a``'s order, after checking that both patterns have them."""
    common = [name for name in a.columns if name in b.columns]
    if columns is None:
        only_a = [name for name in a.columns if name not in b.columns]
        only_b = [name for name in b.columns if name not in a.columns]
        if only_a or only_b:
            sides = [f"missing in {b.source}: {', '.join(only_a)}" if only_a else "",
                     f"missing in {a.source}: {', '.join(only_b)}" if only_b else ""]
            raise InputError(f"the patterns have different columns ({'; '.join(s for s in sides if s)}); "
                             "compare the common ones with --columns")
        return tuple(common)
    wanted = list(dict.fromkeys(columns))
    for name in wanted:
        if name not in common:
            side = (f" (only in {a.source})" if name in a.columns
                    else f" (only in {b.source})" if name in b.columns else "")
            raise InputError(f"unknown column {name!r}{side}; valid columns (in both patterns): {', '.join(common)}")
    if not wanted:
        raise InputError(f"no column to compare; valid columns (in both patterns): {', '.join(common)}")
    return tuple(name for name in common if name in wanted)
