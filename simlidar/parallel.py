"""Threads for the compiled kernels (they release the GIL): how many, and a map over them.

The people casts of a batch of sweeps (``simlidar.raycast.AngularPosedCaster.cast_batch``) and the
poses of a skinning call (``simlidar.body.lbs.skin``) are independent pieces of work, each computed
on its own, so that the results never depend on the thread count. ``set_threads(n)`` sets it for
this process (None: every core); the generation engine's parallel workers use 1 (the workers are
the parallelism), ``simlidar generate --workers 1`` and the benchmarks every core.
"""

from __future__ import annotations

import contextlib
import os
import threading
from concurrent.futures import ThreadPoolExecutor
from typing import Callable, Iterable, Iterator, TypeVar

import numpy as np

T = TypeVar("T")
R = TypeVar("R")

_THREADS: list[int | None] = [None]
_POOLS: dict[int, ThreadPoolExecutor] = {}
_LOCAL = threading.local()  # a calling thread's own limit (``limited``)


def set_threads(n: int | None) -> None:
    """Threads the kernels' independent pieces run on in this process (None: every core)."""
    _THREADS[0] = n


def threads() -> int:
    """The number of ``set_threads`` (default: every core), or the calling thread's ``limited``."""
    own = getattr(_LOCAL, "n", None)
    return max(1, own or _THREADS[0] or os.cpu_count() or 1)


@contextlib.contextmanager
def limited(n: int) -> Iterator[None]:
    """Within the block, ``thread_map`` called from this thread uses at most ``n`` threads."""
    old = getattr(_LOCAL, "n", None)
    _LOCAL.n = min(n, threads())
    try:
        yield
    finally:
        _LOCAL.n = old


def runs(n: int, parts: int | None = None) -> list[slice]:
    """[0, n) as contiguous non-empty slices, ``parts`` of them (default: one per ``threads()``),
    sized as ``numpy.array_split`` sizes them."""
    k = max(1, min(n, parts or threads()))
    edges = np.cumsum([0] + [n // k + (i < n % k) for i in range(k)])
    return [slice(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:]) if b > a]


def thread_map(fn: Callable[[T], R], items: Iterable[T]) -> list[R]:
    """``[fn(item) for item in items]``, the items spread over ``threads()`` threads (in order)."""
    items = list(items)
    n = min(threads(), len(items))
    if n <= 1:
        return [fn(item) for item in items]
    pool = _POOLS.get(n) or _POOLS.setdefault(n, ThreadPoolExecutor(n, thread_name_prefix="simlidar"))
    return list(pool.map(fn, items))
