"""keep_freed_memory against glibc itself: after it, a 64 MB block comes from the heap (no mmap,
so freeing it keeps the pages); without it, or when the user set glibc's variables, it is
mmapped. Each case runs in a fresh interpreter, so the test process's allocator is untouched."""

from __future__ import annotations

import ctypes
import subprocess
import sys

import pytest

_PROBE = """
import ctypes, sys
from wbtm._malloc import keep_freed_memory

class Info(ctypes.Structure):
    _fields_ = [(n, ctypes.c_size_t) for n in ("arena", "ordblks", "smblks", "hblks", "hblkhd",
                "usmblks", "fsmblks", "uordblks", "fordblks", "keepcost")]

libc = ctypes.CDLL("libc.so.6")
libc.mallinfo2.restype = Info
libc.malloc.restype = ctypes.c_void_p
libc.malloc.argtypes = (ctypes.c_size_t,)
libc.free.argtypes = (ctypes.c_void_p,)
set_ = keep_freed_memory() if sys.argv[1] == "keep" else False
before = libc.mallinfo2().hblkhd
block = libc.malloc(64 << 20)
mapped = libc.mallinfo2().hblkhd - before >= 64 << 20
libc.free(block)
print(set_, mapped)
"""


def _glibc_with_mallinfo2() -> bool:
    try:
        return hasattr(ctypes.CDLL("libc.so.6"), "mallinfo2")
    except OSError:
        return False


@pytest.mark.skipif(not (sys.platform.startswith("linux") and _glibc_with_mallinfo2()),
                    reason="needs glibc >= 2.33")
@pytest.mark.parametrize(("mode", "env", "expected"), [
    ("keep", {}, "True False"),                                  # set: served from the heap
    ("plain", {}, "False True"),                                 # glibc's default: mmapped
    ("keep", {"MALLOC_TRIM_THRESHOLD_": "131072"}, "False True"),  # the user's setting wins
])
def test_keep_freed_memory_serves_big_blocks_from_the_heap(mode, env, expected, monkeypatch):
    for key in ("MALLOC_MMAP_THRESHOLD_", "MALLOC_TRIM_THRESHOLD_", "GLIBC_TUNABLES"):
        monkeypatch.delenv(key, raising=False)
    for key, value in env.items():
        monkeypatch.setenv(key, value)
    out = subprocess.run([sys.executable, "-c", _PROBE, mode], capture_output=True, text=True,
                         check=True).stdout.split()
    assert " ".join(out) == expected
