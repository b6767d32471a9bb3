"""A pattern's rows in bounded chunks: the windows of long patterns, the blocks of batched passes.

Every batched pass over N samples whose temporaries grow with N takes its rows in chunks of a
fixed size: ``[0, s), [s, 2s), …, [ks, N)``. Each caller keeps its own size, stated where it is
defined with why (the memory of its largest temporary); the results never depend on it, since every
sample is computed on its own (:mod:`gaitfix.geometry.columns`).
"""

from __future__ import annotations


def chunk_bounds(samples: int, size: int) -> list[tuple[int, int]]:
    """Chunks ``[a, b)`` over ``samples`` rows, ``size`` rows each, the last one up to ``samples``.

    Args:
        samples: Number of rows (≥ 0).
        size: Rows per chunk (≥ 1).

    Returns:
        The bounds in order; none for no rows.
    """
    starts = list(range(0, samples, size))
    return list(zip(starts, starts[1:] + [samples]))


def chunks(samples: int, size: int) -> list[slice]:
    """:func:`chunk_bounds` as slices, ``for rows in chunks(n, size): f(x[rows])``; one slice over all the
    rows when they fit in one chunk (or there are none), so that a caller needs no separate case.

    Args:
        samples: Number of rows (≥ 0).
        size: Rows per chunk (≥ 1).
    """
    if samples <= size:
        return [slice(0, samples)]
    return [slice(a, b) for a, b in chunk_bounds(samples, size)]
