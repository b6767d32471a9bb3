"""Many small dense linear systems ``A_k x_k = b_k`` at once, samples last, in numpy.

``numpy.linalg.solve`` of N 6×6 systems calls LAPACK once per system; here the
elimination runs over all samples together, each entry of the matrices a contiguous row of N
values (arrays ``(m, m, N)``, right-hand sides ``(m, k, N)``), so one numpy operation serves
every sample. Gaussian elimination takes its pivots in an order fixed beforehand (that of a
representative matrix's partial pivoting, :func:`pivot_order`), which keeps the operations the
same for every sample; a sample where a pivot is small against the entries below it in its
column (``|pivot| < THRESHOLD · max |below|``: multipliers above 1/THRESHOLD) is solved again
with partial pivoting (LAPACK), and a singular one by least squares. Each sample's result
depends on its own system only.
"""

from __future__ import annotations

import numpy as np

THRESHOLD = 0.1
"""A pivot must be at least this fraction of the largest entry below it in its column (threshold pivoting)."""


def pivot_order(matrix: np.ndarray) -> np.ndarray:
    """The rows (m,) in the order partial pivoting takes them as pivots for ``matrix`` (m, m)."""
    a = np.array(matrix, dtype=float)
    rows = np.arange(len(a))
    for c in range(len(a)):
        p = c + int(np.argmax(np.abs(a[c:, c])))
        a[[c, p]], rows[[c, p]] = a[[p, c]], rows[[p, c]]
        if a[c, c] != 0.0:
            a[c + 1:, c:] -= np.outer(a[c + 1:, c] / a[c, c], a[c, c:])
    return rows


def solve(matrix: np.ndarray, rhs: np.ndarray, order: np.ndarray | None = None) -> np.ndarray:
    """Solutions ``x`` (m, k, N) of ``A x = b`` per sample, ``A`` (m, m, N), ``b`` (m, k, N) (module docstring).

    Args:
        matrix: The systems' matrices, samples last, shape (m, m, N).
        rhs: Their right-hand sides, shape (m, k, N) (or (m, N) for one column: then the result is (m, N)).
        order: Pivot rows (m,), from :func:`pivot_order`; the natural order if None.
    """
    if rhs.ndim == 2:
        return solve(matrix, rhs[:, None], order)[:, 0]
    m = len(matrix)
    order = np.arange(m) if order is None else np.asarray(order)
    work = np.empty((m, m + rhs.shape[1], matrix.shape[-1]))  # [A | b], rows in pivot order
    for i, row in enumerate(order):
        work[i, :m], work[i, m:] = matrix[row], rhs[row]
    good = np.ones(matrix.shape[-1], dtype=bool)
    scratch = np.empty(work.shape[1:])  # one row's update at a time: no large temporaries
    for c in range(m):
        pivot = np.where(work[c, c] != 0.0, work[c, c], 1.0)
        if c + 1 < m:
            good &= np.abs(work[c, c]) >= THRESHOLD * np.abs(work[c + 1:, c]).max(axis=0)
        for r in range(c + 1, m):
            factor = work[r, c] / pivot
            update = np.multiply(factor, work[c, c + 1:], out=scratch[c + 1:])
            work[r, c + 1:] -= update
        good &= work[c, c] != 0.0
    out = work[:, m:]
    for c in range(m - 1, -1, -1):  # back substitution
        for r in range(c + 1, m):
            out[c] -= np.multiply(work[c, r], out[r], out=scratch[:out.shape[1]])
        out[c] /= np.where(work[c, c] != 0.0, work[c, c], 1.0)
    bad = np.flatnonzero(~good)
    if len(bad):
        out[:, :, bad] = _pivoted(np.moveaxis(matrix[:, :, bad], -1, 0), np.moveaxis(rhs[:, :, bad], -1, 0)).transpose(1, 2, 0)
    return out


def _pivoted(matrix: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """``x`` (n, m, k) of ``A x = b`` for ``A`` (n, m, m), ``b`` (n, m, k) by LAPACK; least squares where singular."""
    try:
        return np.linalg.solve(matrix, rhs)
    except np.linalg.LinAlgError:
        out = np.empty(rhs.shape)
        for i, (a, b) in enumerate(zip(matrix, rhs)):
            try:
                out[i] = np.linalg.solve(a, b)
            except np.linalg.LinAlgError:
                out[i] = np.linalg.lstsq(a, b, rcond=1e-10)[0]
        return out
