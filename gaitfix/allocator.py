"""glibc malloc settings for batched numpy work: freed arrays reused instead of unmapped.

A batched kinematics pass over a few thousand samples makes hundreds of
temporary arrays of ~0.1–1 MB. glibc's default ``M_MMAP_THRESHOLD`` (128 kB,
adapting upwards) maps each one fresh and unmaps it when freed, so every pass
pays page faults for memory it had a moment before: measured on the 4 km/h
walk, the kinematics kernels spent more than half their time in them, and
``gaitfix compensate`` runs 15–20 % faster with arrays up to 32 MB taken from
the heap (``M_MMAP_THRESHOLD``) and up to 128 MB of freed heap kept
(``M_TRIM_THRESHOLD``) — the effect of ``MALLOC_MMAP_THRESHOLD_=33554432
MALLOC_TRIM_THRESHOLD_=134217728`` in the environment. The cost: the process
keeps up to 128 MB it freed. Elsewhere than glibc nothing is changed.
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
    try:  # glibc's soname first: find_library runs ldconfig in a subprocess (~2 ms a command)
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
