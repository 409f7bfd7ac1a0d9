"""Process settings that make CPU training fast, each chosen by measurement (docs/LIDARCAP.md).

- OpenMP threads wait passively (``OMP_WAIT_POLICY=PASSIVE``): torch's threads otherwise spin
  between parallel regions and starve anything else on a small machine (the other core's work,
  the data pipeline, numba's threads). Read once when torch loads its OpenMP runtime, so the
  command line sets it before importing torch; a value already in the environment is kept.
- Freed memory is kept by the allocator (glibc ``mallopt``: no ``mmap`` for large blocks, no
  trimming): a training step frees and re-allocates the same activation sizes every step, and
  returning them to the kernel costs a page fault per 4 KiB on the next step.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os

_M_TRIM_THRESHOLD, _M_MMAP_MAX = -1, -4  # glibc malloc.h


def prefer_passive_wait() -> None:
    """``OMP_WAIT_POLICY=PASSIVE`` unless set; effective only before torch is first imported."""
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")


def keep_freed_memory() -> bool:
    """Ask glibc's malloc to keep freed blocks for reuse; False where it is not glibc."""
    name = ctypes.util.find_library("c")
    try:
        libc = ctypes.CDLL(name or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes, mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
    return bool(mallopt(_M_MMAP_MAX, 0)) and bool(mallopt(_M_TRIM_THRESHOLD, 2**31 - 1))
