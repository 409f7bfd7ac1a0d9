"""Per-thread scratch arrays of a sweep's size, reused across casts.

A sweep has hundreds of thousands of rays, a person's window a few thousand: allocating and
filling sweep-sized per-ray tables for every cast would cost more than the cast. ``filled``
hands out one array per (name, length, dtype) and thread, holding ``fill`` everywhere; whoever
writes into it restores the entries it wrote before returning (``restore``). ``copied`` hands out
one holding a copy of a given array (a sweep's cached tables, to be overwritten where people are).
"""

from __future__ import annotations

import threading

import numpy as np

_LOCAL = threading.local()


def _pool() -> dict:
    """This thread's scratch arrays."""
    pool = getattr(_LOCAL, "pool", None)
    if pool is None:
        pool = _LOCAL.pool = {}
    return pool


def filled(name: str, n: int, fill, dtype) -> np.ndarray:
    """(n,) array of ``dtype`` holding ``fill`` everywhere (this thread's, reused)."""
    pool = _pool()
    key = (name, n, np.dtype(dtype).str)
    a = pool.get(key)
    if a is None:
        a = pool[key] = np.full(n, fill, dtype=dtype)
    return a


def restore(a: np.ndarray, index: np.ndarray, fill) -> None:
    """Put ``fill`` back at the entries ``index`` of a scratch array."""
    a[index] = fill


def copied(name: str, src: np.ndarray) -> np.ndarray:
    """This thread's reused array ``name`` holding a copy of ``src`` (same shape and dtype); the
    caller may write into it freely, and the next ``copied`` of that name overwrites it."""
    pool = _pool()
    key = ("copy:" + name, src.shape, src.dtype.str)
    a = pool.get(key)
    if a is None:
        a = pool[key] = np.empty_like(src)
    np.copyto(a, src)
    return a
