"""Worker processes that never see Ctrl-C: the parent alone turns it into one line and exit 130.

A terminal's Ctrl-C sends SIGINT to every process of the foreground group, workers included. A
worker that gets it while it starts (a spawned one imports numpy and torch for a second or two
before any code of ours runs) raises ``KeyboardInterrupt`` there and prints a traceback, so
ignoring SIGINT in the worker's first function comes too late. Instead every worker is started
with SIGINT *blocked*: the thread that starts it blocks SIGINT just for ``Process.start()`` (the
signal mask is per thread and survives fork and exec, so the child starts blocked, however it is
started), and the child, once it runs our code, sets SIGINT to ignored (which discards a pending
one) and unblocks it. This holds for every worker a pool ever starts, including the replacements
of ``maxtasksperchild`` that the pool's helper thread starts later.

In the parent, ``start()`` also holds back a Ctrl-C until it has finished (``sigint_deferred``):
the mask only blocks the calling thread, another thread of the parent (tqdm's monitor, a pool's
helpers) still takes the signal, and a ``KeyboardInterrupt`` raised half way through a spawn
leaves a child reading a truncated pipe, which prints ``EOFError``. Wrap a whole pool's creation
in ``sigint_deferred()`` too. Nothing is lost: a held-back Ctrl-C is raised as soon as the block
has finished.

``worker_context(method)`` is a ``multiprocessing`` context (``spawn``, ``fork``, ``forkserver``;
default: the platform's) whose processes do this; pass it to ``Pool`` (``ctx.Pool(...)``) or to a
torch ``DataLoader(multiprocessing_context=...)``. Where ``pthread_sigmask`` does not exist
(Windows) the child still ignores SIGINT from its first line of ours on. With ``forkserver`` a
child's mask is the server's: it starts blocked when the server was first started through this
context.
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import signal
import threading
from multiprocessing import context as _ctx
from typing import Iterator

_CAN_BLOCK = hasattr(signal, "pthread_sigmask")


@contextlib.contextmanager
def sigint_blocked() -> Iterator[None]:
    """Block SIGINT in the calling thread (processes started meanwhile start with it blocked)."""
    if not _CAN_BLOCK:
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        if signal.SIGINT not in old:
            signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})


@contextlib.contextmanager
def sigint_deferred() -> Iterator[None]:
    """In the main thread: hold back a Ctrl-C until the block has finished, then hand it to the
    handler that was in place (``KeyboardInterrupt`` by default). In other threads: nothing
    (Python runs signal handlers in the main thread only, so other threads are never interrupted)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    held: list[int] = []
    old = signal.signal(signal.SIGINT, lambda signum, frame: held.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)
        if held:
            if callable(old):
                old(signal.SIGINT, None)
            elif old == signal.SIG_DFL:
                signal.raise_signal(signal.SIGINT)


def ignore_sigint() -> None:
    """In a worker: ignore SIGINT from now on (dropping one pending while it was blocked), unblocked."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if _CAN_BLOCK:
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})


class _DeafToSigint:
    def start(self) -> None:
        with sigint_deferred(), sigint_blocked():
            super().start()

    def run(self) -> None:
        ignore_sigint()
        super().run()


class SpawnProcess(_DeafToSigint, _ctx.SpawnProcess):
    pass


class SpawnContext(_ctx.SpawnContext):
    Process = SpawnProcess


_CONTEXTS: dict[str, type] = {"spawn": SpawnContext}

if hasattr(_ctx, "ForkProcess"):  # POSIX

    class ForkProcess(_DeafToSigint, _ctx.ForkProcess):
        pass

    class ForkServerProcess(_DeafToSigint, _ctx.ForkServerProcess):
        pass

    class ForkContext(_ctx.ForkContext):
        Process = ForkProcess

    class ForkServerContext(_ctx.ForkServerContext):
        Process = ForkServerProcess

    _CONTEXTS.update(fork=ForkContext, forkserver=ForkServerContext)


def worker_context(method: str | None = None) -> mp.context.BaseContext:
    """A multiprocessing context (``method``, default the platform's) whose workers never see SIGINT."""
    method = method or mp.get_context().get_start_method()
    if method not in _CONTEXTS:
        raise ValueError(f"worker_context: unknown start method {method!r} (expected one of {sorted(_CONTEXTS)})")
    return _CONTEXTS[method]()
