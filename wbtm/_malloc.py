"""Keep freed memory in the process instead of handing it back to the kernel (glibc only).

The samplers make and free tensors of tens of megabytes every sweep (a (V, C, K) float64 table
at Watch-n-Patch scale is 64 MB). glibc serves every allocation above its mmap threshold with a
fresh ``mmap`` and gives it back on ``free``, so each sweep faults the same pages in again: a
sixth of a default sweep's time at that scale (docs/performance.md). :func:`keep_freed_memory`
raises the mmap and trim thresholds with ``mallopt``, so freed blocks are reused; the price is
that the resident size stays near its peak (about 15% more at that scale).

Called once per job by the command-line apps, never by the library. A user who set glibc's own
malloc variables (``MALLOC_MMAP_THRESHOLD_``, ``MALLOC_TRIM_THRESHOLD_``, ``GLIBC_TUNABLES``)
keeps them: nothing is changed then.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import sys

__all__ = ["keep_freed_memory"]

_M_TRIM_THRESHOLD = -1
_M_MMAP_THRESHOLD = -3
_THRESHOLD = 1 << 30  # 1 GiB: blocks below it are reused, the heap trimmed above it
_USER_SETTINGS = ("MALLOC_MMAP_THRESHOLD_", "MALLOC_TRIM_THRESHOLD_", "GLIBC_TUNABLES")


def keep_freed_memory() -> bool:
    """Raise glibc's mmap and trim thresholds to 1 GiB; True if they were set. False (nothing
    done) off Linux, on another C library, or when the user set malloc variables."""
    if not sys.platform.startswith("linux") or any(k in os.environ for k in _USER_SETTINGS):
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):  # musl and others have no mallopt
        return False
    mallopt.argtypes, mallopt.restype = (ctypes.c_int, ctypes.c_int), ctypes.c_int
    mmap_set = mallopt(_M_MMAP_THRESHOLD, _THRESHOLD) == 1
    trim_set = mallopt(_M_TRIM_THRESHOLD, _THRESHOLD) == 1
    return mmap_set and trim_set
