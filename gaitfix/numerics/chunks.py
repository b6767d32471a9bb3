"""A pattern's rows in bounded chunks: the windows of long patterns, the blocks of batched passes."""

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
