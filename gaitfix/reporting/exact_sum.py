"""Exact sums of float64 values given in parts: the result does not depend on the split.

Every finite double is ``x = M · 2^(e − 53)`` with an integer ``|M| < 2^53`` and ``e ≥ −1073``
(``np.frexp``), so it is an integer number of units ``2^−1126``. :class:`ExactSum` keeps the sum
of everything added as one Python integer in those units; adding is exact, in any order and any
grouping, and :attr:`ExactSum.value` rounds the total to the nearest double once (correctly
rounded, as ``math.fsum`` of all the values at once). A report's RMS computed from it is
therefore the same whether the samples came in one block or in many.

Per call the work is numpy's: ``M`` is split into ``M = hi · 2^27 + lo`` (``|hi| < 2^26``,
``0 ≤ lo < 2^27``), and ``hi`` and ``lo`` are summed per exponent with ``np.bincount`` in float64,
exactly, since fewer than ``2^26`` such integers never leave the 53-bit range.
"""

from __future__ import annotations

import math

import numpy as np

from gaitfix.numerics.chunks import chunks

_UNIT_EXPONENT = 1126
"""The sum is kept in units of 2^−1126: 2^−53 of the smallest ``frexp`` exponent's scale."""
_SPLIT = 27
"""Bits of ``lo`` in ``M = hi · 2^27 + lo``."""
_CHUNK = 1 << 26
"""At most this many values per ``bincount``: their ``hi``, ``lo`` sums stay below 2^53 (exact)."""


class ExactSum:
    """The exact sum of every value given to :meth:`add` (see the module docstring).

    Non-finite values (±inf, NaN) are summed apart in floating point and added to the result,
    so they propagate as in ``np.sum``.
    """

    __slots__ = ("_special", "_units")

    def __init__(self):
        self._units = 0  # the sum of the finite values, in units of 2^−1126
        self._special = 0.0  # the sum of the non-finite ones

    def add(self, values: np.ndarray) -> None:
        """Add ``values`` (any shape, float64) to the sum."""
        values = np.asarray(values, dtype=np.float64).reshape(-1)
        finite = np.isfinite(values)
        if not np.all(finite):
            with np.errstate(invalid="ignore"):  # inf − inf is NaN, as np.sum says
                self._special += float(np.sum(values[~finite]))
            values = values[finite]
        for rows in chunks(len(values), _CHUNK):
            self._add_finite(values[rows])

    def _add_finite(self, values: np.ndarray) -> None:
        if values.size == 0:
            return
        mantissa, exponent = np.frexp(values)
        whole = mantissa * 2.0**53  # the integer M, exact
        hi = np.floor(whole * 2.0**-_SPLIT)
        lo = whole - hi * 2.0**_SPLIT
        lowest = int(exponent.min())
        index = exponent - lowest
        hi_sums, lo_sums = np.bincount(index, weights=hi), np.bincount(index, weights=lo)
        for k in np.flatnonzero((hi_sums != 0) | (lo_sums != 0)):
            integer = (int(hi_sums[k]) << _SPLIT) + int(lo_sums[k])
            self._units += integer << (lowest + int(k) - 53 + _UNIT_EXPONENT)

    @property
    def value(self) -> float:
        """The sum, rounded once to the nearest double (±inf beyond the double range)."""
        try:
            total = self._units / (1 << _UNIT_EXPONENT)  # int / int: correctly rounded
        except OverflowError:
            total = math.copysign(math.inf, self._units)
        return total + self._special
