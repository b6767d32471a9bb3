"""glibc malloc settings for batched numpy work: freed arrays reused instead of unmapped.

A batched kinematics pass over a few thousand samples makes hundreds of
temporary arrays of ~0.1–1 MB. :func:`reuse_freed_arrays` sets glibc's
``mallopt`` so that arrays up to :data:`MMAP_THRESHOLD` (32 MB) come from the
heap (``M_MMAP_THRESHOLD``) and up to :data:`TRIM_THRESHOLD` (128 MB) of freed
heap is kept (``M_TRIM_THRESHOLD``): a freed array's memory is reused by the
next one instead of being unmapped and mapped again. It is the effect of
``MALLOC_MMAP_THRESHOLD_=33554432 MALLOC_TRIM_THRESHOLD_=134217728`` in the
environment. The cost: the process keeps up to 128 MB it freed. Elsewhere
than glibc nothing is changed. Why (measured): ``docs/performance.md``.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import sys

M_TRIM_THRESHOLD = -1
M_MMAP_THRESHOLD = -3
"""glibc's ``mallopt`` parameter numbers (malloc.h)."""
MMAP_THRESHOLD = 32 * 2**20
"""[bytes] Arrays up to this size come from the heap."""
TRIM_THRESHOLD = 128 * 2**20
"""[bytes] Freed heap kept before it is given back to the system."""


def reuse_freed_arrays() -> bool:
    """Set the thresholds (module docstring) in this process; whether they could be set (glibc only)."""
    if not sys.platform.startswith("linux"):
        return False
    try:  # glibc's soname first: find_library runs ldconfig in a subprocess
        libc = ctypes.CDLL("libc.so.6")
    except OSError:
        try:
            libc = ctypes.CDLL(ctypes.util.find_library("c"))
        except OSError:
            return False
    mallopt = getattr(libc, "mallopt", None)
    if mallopt is None:
        return False
    return bool(mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD)) and bool(mallopt(M_TRIM_THRESHOLD, TRIM_THRESHOLD))
