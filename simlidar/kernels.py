"""The compiled kernels before their first call: compiled once per CPU, in parallel, into numba's cache.

Every numba kernel is built with ``cache=True``: the first call on a machine compiles it (numba's
compiler is Python: seconds per kernel, on one core) and writes it where numba keeps caches for an
installed package (``__pycache__`` beside the module when writable, else the user's cache folder,
or ``NUMBA_CACHE_DIR``); later runs load it in milliseconds. Left to themselves, the workers of a
first run each compile the same kernels, one after another, each as it first meets them.

``kernels.json`` (beside this module) lists each kernel by module and name with the argument types
it is called with, the seconds of its own compilation and the listed kernels it calls (recorded
from real runs by ``simlidar compile --record``; ``lidarcap`` keeps a list of its own).
``missing()`` reads numba's cache index for this CPU and names the kernels not yet in it;
``compile_missing`` compiles them in groups of about equal cost, one per process (a caller with
its callees, callees first), so that a first run's compilation is shared among the cores instead
of repeated on each. A kernel called with types the list does not have still compiles on its
first call, as before: the list only decides what is ready ahead. The compiled code is what the
first call would have compiled, so nothing of a run's output depends on it.

A list is data: JSON, argument types from a closed set (numba's number and boolean scalars,
arrays of them, tuples, an omitted None), kernels only from the modules of the packages its
reader names.
"""

from __future__ import annotations

import dataclasses
import importlib
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterable

import numba
from numba.core import event, types
from numba.core.registry import CPUDispatcher
from tqdm import tqdm

from simlidar.atomic import write_text_atomic
from simlidar.interrupts import sigint_deferred, worker_context

KERNELS_FILE = Path(__file__).with_name("kernels.json")
PACKAGES = ("simlidar.",)  # the modules a listed kernel may come from


@dataclass(frozen=True)
class Kernel:
    """One numba kernel: ``module.name``, the argument-type tuples it is compiled for, the seconds
    its own compilation took when recorded (one core, its callees' taken out; only used to balance
    the processes) and the listed kernels it calls (``calls``: compiled with it, before it, in one
    process — numba compiles a callee inside its caller's compilation)."""

    module: str
    name: str
    signatures: tuple[tuple, ...]
    seconds: float
    calls: tuple[str, ...] = ()

    @property
    def qualname(self) -> str:
        return f"{self.module}.{self.name}"


# ---- argument types <-> JSON ----------------------------------------------------------------------

def _scalars() -> dict[str, Any]:
    return {str(t): t for t in sorted(types.number_domain | {types.boolean}, key=str)}


_ARRAY = re.compile(r"^(\w+)\[([1-8])d,([CFA])(,readonly)?\]$")


def encode_type(t: Any) -> Any:
    """A numba argument type as JSON: a scalar's name (``"float64"``), an array as
    ``"float64[2d,C]"`` (``",readonly"`` before the bracket's end for a read-only one), a tuple as
    ``{"tuple": [...]}``, ``"omitted"`` for an argument left at its default None."""
    if isinstance(t, types.Array) and str(t.dtype) in _scalars():
        return f"{t.dtype}[{t.ndim}d,{t.layout}{'' if t.mutable else ',readonly'}]"
    if isinstance(t, types.BaseTuple):
        return {"tuple": [encode_type(x) for x in t.types]}
    if isinstance(t, types.Omitted) and t.value is None:  # an argument left at its default None
        return "omitted"
    if str(t) in _scalars():
        return str(t)
    raise ValueError(f"kernels: argument type {t} is not one the list can hold (numbers, booleans, arrays, tuples, an omitted None)")


def decode_type(v: Any, where: str) -> Any:
    """The numba type of ``encode_type``'s JSON; anything else is a ValueError naming ``where``."""
    scalars = _scalars()
    if isinstance(v, str) and v in scalars:
        return scalars[v]
    if v == "omitted":
        return types.Omitted(None)
    m = _ARRAY.match(v) if isinstance(v, str) else None
    if m and m.group(1) in scalars:
        return types.Array(scalars[m.group(1)], int(m.group(2)), m.group(3), readonly=bool(m.group(4)))
    if isinstance(v, dict) and set(v) == {"tuple"} and isinstance(v["tuple"], list) and len(v["tuple"]) <= 64:
        return types.BaseTuple.from_types([decode_type(x, where) for x in v["tuple"]])
    raise ValueError(f"{where}: expected a number or boolean type name, an array such as 'float64[2d,C]' or a "
                     f"tuple, got {v!r}")


# ---- the list ----------------------------------------------------------------------------------

def load_kernels(path: str | Path = KERNELS_FILE, packages: tuple[str, ...] = PACKAGES) -> list[Kernel]:
    """The kernels of a list written by ``write_kernels``, each of a module of ``packages`` (another
    package's own list: ``lidarcap/kernels.json``); a one-line ValueError naming the file and the
    entry on anything else."""
    path = Path(path)
    try:
        doc = json.loads(path.read_text())
    except (OSError, ValueError) as e:
        raise ValueError(f"{path}: expected the kernel list's JSON ({e})") from None
    entries = doc.get("kernels") if isinstance(doc, dict) else None
    if not isinstance(entries, list):
        raise ValueError(f"{path}: expected an object with a 'kernels' list")
    out = []
    for i, e in enumerate(entries):
        where = f"{path}: kernels[{i}]"
        if not (isinstance(e, dict) and isinstance(e.get("module"), str) and isinstance(e.get("name"), str)
                and isinstance(e.get("signatures"), list) and isinstance(e.get("seconds"), (int, float))
                and isinstance(e.get("calls", []), list) and all(isinstance(c, str) for c in e.get("calls", []))):
            raise ValueError(f"{where}: expected module, name, signatures (a list), seconds and calls (names)")
        if not e["module"].startswith(packages) or not all(p.isidentifier() for p in e["name"].split(".")):
            raise ValueError(f"{where}: expected a kernel of {', '.join(p.rstrip('.') for p in packages)}, got "
                             f"{e['module']}.{e['name']}")
        sigs = tuple(tuple(decode_type(a, f"{where} ({e['name']})") for a in s) for s in e["signatures"])
        out.append(Kernel(e["module"], e["name"], sigs, float(e["seconds"]), tuple(e.get("calls", []))))
    return out


def write_kernels(kernels: Iterable[Kernel], path: str | Path = KERNELS_FILE) -> None:
    entries = [json.dumps({"module": k.module, "name": k.name, "seconds": round(k.seconds, 2), "calls": list(k.calls),
                           "signatures": [[encode_type(a) for a in s] for s in k.signatures]})
               for k in sorted(kernels, key=lambda k: k.qualname)]
    # a kernel a line: a change of one kernel's arguments is a one-line diff
    text = '{"numba": %s, "kernels": [\n%s\n]}\n' % (json.dumps(numba.__version__), ",\n".join(entries))
    write_text_atomic(Path(path), text)


def dispatcher(k: Kernel) -> Any:
    """The numba dispatcher ``k`` names (its module imported)."""
    obj: Any = importlib.import_module(k.module)
    for part in k.name.split("."):
        obj = getattr(obj, part, None)
    if not isinstance(obj, CPUDispatcher):
        raise ValueError(f"kernels: {k.qualname} is not a numba kernel of this package (the list is older than the code?)")
    return obj


# ---- numba's cache --------------------------------------------------------------------------------

def _cached(disp: Any, sig: tuple) -> bool:
    """Whether numba's cache holds ``disp`` compiled for ``sig`` on this CPU (numba's own index key:
    the signature, the CPU and its features, the function's bytecode), without loading it. The
    index is numba's own file, read by numba's own reader, as numba reads it before loading any
    cached kernel (nothing is read here that numba would not read anyway). Read
    through numba's cache internals (numba pinned in pyproject); if they change, every kernel counts as
    missing and compiling only loads what is there."""
    try:
        cache = disp._cache
        key = cache._index_key(sig, disp.targetctx.codegen())
        return key in cache._cache_file._load_index()
    except Exception:  # numba's internals moved: fall back to compiling (which loads what is cached)
        return False


def missing(kernels: Iterable[Kernel] | None = None) -> list[Kernel]:
    """The listed kernels with a signature numba's cache does not hold for this CPU."""
    kernels = load_kernels() if kernels is None else kernels
    return [k for k in kernels if not all(_cached(dispatcher(k), s) for s in k.signatures)]


def compile_kernel(k: Kernel) -> None:
    """Compiles (or loads) ``k`` for each of its signatures in this process."""
    disp = dispatcher(k)
    for s in k.signatures:
        disp.compile(s)


def compile_group(kernels: list[Kernel]) -> int:
    """``compile_kernel`` for each, in order; how many."""
    for k in kernels:
        compile_kernel(k)
    return len(kernels)


def split(kernels: list[Kernel], parts: int) -> list[list[Kernel]]:
    """``kernels`` in at most ``parts`` groups of about equal recorded seconds, one task per process
    (so a pool's per-worker task count, ``maxtasksperchild``, is not spent on them). Kernels joined
    by ``calls`` stay in one group, callees first: compiled apart, each process would compile the
    callee again inside its caller. The costliest cluster goes to the group with the least so far."""
    names = {k.qualname: k for k in kernels}
    root = {q: q for q in names}

    def find(q: str) -> str:
        while root[q] != q:
            q = root[q]
        return q

    for k in kernels:
        for c in k.calls:
            if c in names:
                root[find(c)] = find(k.qualname)
    clusters: dict[str, list[Kernel]] = {}
    for k in sorted(kernels, key=lambda k: k.qualname):
        clusters.setdefault(find(k.qualname), []).append(k)

    def callees_first(group: list[Kernel]) -> list[Kernel]:
        done: list[Kernel] = []
        seen: set[str] = set()

        def visit(k: Kernel) -> None:
            if k.qualname in seen:
                return
            seen.add(k.qualname)
            for c in k.calls:
                if c in names:
                    visit(names[c])
            done.append(k)

        for k in group:
            visit(k)
        return done

    groups: list[list[Kernel]] = [[] for _ in range(max(1, min(parts, len(clusters))))]
    load = [0.0] * len(groups)
    for c in sorted(clusters.values(), key=lambda c: (-sum(k.seconds for k in c), c[0].qualname)):
        i = load.index(min(load))
        groups[i] += callees_first(c)
        load[i] += max(sum(k.seconds for k in c), 0.01)
    return groups


MAX_PROCESSES = 8  # ~210 MB each; past 8 the costliest kernel (~2.7 s here) bounds the wall time anyway


def compile_processes(n_kernels: int, workers: int | None = None) -> int:
    """How many processes compile: ``workers`` (default every core, at most ``MAX_PROCESSES``),
    at most one per kernel."""
    return max(1, min(n_kernels, workers or min(os.cpu_count() or 1, MAX_PROCESSES)))


def compile_missing(workers: int | None = None, quiet: bool = False, pool: Any = None,
                    kernels: list[Kernel] | None = None) -> int:
    """Compiles the kernels of ``kernels`` (default: this package's list) that numba's cache lacks
    for this CPU (nothing when it has them all): on ``pool`` (a multiprocessing pool of ``workers``
    processes, e.g. the generation workers before their first shard) or on a pool of
    ``compile_processes`` spawned processes made for it. Returns how many it compiled."""
    todo = missing(kernels)
    if not todo:
        return 0
    n = compile_processes(len(todo), workers)
    with tqdm(total=len(todo), unit="kernel", disable=quiet,
              desc=f"compile kernels for this CPU on {n} process(es) (first run; cached after)") as bar:
        if n == 1 and pool is None:
            bar.update(compile_group(todo))
        elif pool is not None:
            for done in pool.imap_unordered(compile_group, split(todo, n), chunksize=1):
                bar.update(done)
        else:
            with sigint_deferred():
                own = worker_context("spawn").Pool(n)
            with own:
                for done in own.imap_unordered(compile_group, split(todo, n), chunksize=1):
                    bar.update(done)
    left = missing(todo)
    if left:  # numba could not write its cache: every run would compile them again
        print(f"simlidar: warning: numba's cache did not keep {len(left)} compiled kernel(s) "
              f"({left[0].qualname}, ...): is {dispatcher(left[0])._cache.cache_path} writable? "
              f"NUMBA_CACHE_DIR can point elsewhere", file=sys.stderr)
    return len(todo)


# ---- recording the list ---------------------------------------------------------------------------

def record(run: Callable[[], Any], packages: tuple[str, ...] = PACKAGES) -> list[Kernel]:
    """The kernels of ``packages`` that ``run()`` called in this process, with their signatures and
    compile seconds (run with an empty cache, e.g. ``NUMBA_CACHE_DIR`` at a new folder, for the
    seconds to mean anything)."""
    seconds: dict[int, float] = {}
    calls: dict[int, set[int]] = {}
    open_: list[list] = []  # [dispatcher id, start, seconds of callees], innermost last

    class _Timer(event.Listener):
        def on_start(self, ev):
            i = id(ev.data["dispatcher"])
            if open_:
                calls.setdefault(open_[-1][0], set()).add(i)
            open_.append([i, time.perf_counter(), 0.0])

        def on_end(self, ev):
            i, t0, inner = open_.pop()
            took = time.perf_counter() - t0
            seconds[i] = seconds.get(i, 0.0) + took - inner  # its own part: the callees' taken out
            if open_:
                open_[-1][2] += took

    timer = _Timer()
    event.register("numba:compile", timer)
    try:
        run()
    finally:
        event.unregister("numba:compile", timer)
    found: dict[int, Kernel] = {}
    for mod in list(sys.modules.values()):
        if not getattr(mod, "__name__", "").startswith(packages):
            continue
        for v in vars(mod).values():
            if isinstance(v, CPUDispatcher) and v.signatures and id(v) not in found \
                    and v.py_func.__module__ == mod.__name__:
                found[id(v)] = Kernel(mod.__name__, v.py_func.__qualname__, tuple(tuple(s) for s in v.signatures),
                                      seconds.get(id(v), 0.0))
    return [dataclasses.replace(k, calls=tuple(sorted(found[c].qualname for c in calls.get(i, ()) if c in found)))
            for i, k in found.items()]


def record_in_child(argv: list[str]) -> int:
    """Runs ``argv`` (a recorder) in a child process whose numba cache starts empty (numba reads
    NUMBA_CACHE_DIR at import, so this process cannot empty its own): every kernel it calls is
    compiled there, and timed. Its exit status."""
    with tempfile.TemporaryDirectory() as cache:
        return subprocess.call(argv, env={**os.environ, "NUMBA_CACHE_DIR": cache})


def merged(lists: list[list[Kernel]]) -> list[Kernel]:
    """One kernel list of several recordings: each kernel's signatures in the order first met, its
    seconds the most any recording took."""
    by: dict[str, Kernel] = {}
    for ks in lists:
        for k in ks:
            old = by.get(k.qualname)
            by[k.qualname] = k if old is None else Kernel(
                k.module, k.name, old.signatures + tuple(s for s in k.signatures if s not in old.signatures),
                max(old.seconds, k.seconds), tuple(sorted(set(old.calls) | set(k.calls))))
    return list(by.values())
