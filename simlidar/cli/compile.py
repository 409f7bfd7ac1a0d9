"""``simlidar compile``: the compiled kernels for this CPU, ahead of the first run; ``--record``
writes the kernel list they come from (``simlidar/kernels.py``)."""

from __future__ import annotations

import argparse
import copy
import os
import sys
import tempfile
import time
from pathlib import Path

from simlidar.errors import fail


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("compile", help="compile the kernels for this CPU now (a first run does it itself)",
                       description="Compile the package's numba kernels for this CPU into numba's cache "
                                   "(beside the installed modules when writable, else the user's cache or "
                                   "NUMBA_CACHE_DIR), spread over processes; kernels already there are skipped. "
                                   "A first `simlidar generate` or `demo` does the same before its first shard; "
                                   "run this at install (an image, a cluster's nodes) so that no run pays it.")
    p.add_argument("--workers", type=int, default=None, help="processes (default: every core)")
    p.add_argument("--check", action="store_true", help="compile nothing: list the missing kernels, exit 1 if any")
    p.add_argument("--record", nargs="*", metavar="CONFIG", default=None,
                   help="(for developers) write the kernel list again from runs of the demo's config and these "
                        "generation configs, each with an empty numba cache, as --workers 1 and as a pool's worker "
                        "runs them: python -m simlidar compile --record tests/data/golden/*.yaml")
    p.add_argument("--out", default=None, help="with --record: the list to write (default: the package's own)")
    p.add_argument("--record-child", choices=("main", "worker"), help=argparse.SUPPRESS)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    # lazy: loads when the command runs (--help imports only numpy)
    from simlidar.kernels import KERNELS_FILE, load_kernels

    if args.record is not None:
        return _record(args.record, Path(args.out or KERNELS_FILE), args.record_child)
    return compile_or_check("simlidar compile", load_kernels(), args.workers, args.check)


def compile_or_check(prog: str, kernels: list, workers: int | None, check: bool) -> int:
    """``simlidar compile`` (and ``lidarcap compile``) on ``kernels``: list what numba's cache lacks
    for this CPU (``check``: exit 1 if anything), or compile it and say where it went."""
    # lazy: loads numba when the command runs
    from simlidar.kernels import compile_missing, dispatcher, missing

    if workers is not None and workers < 1:
        raise fail("--workers", str(workers), "expected a positive number of processes")
    where = os.path.commonpath([str(dispatcher(k)._cache.cache_path) for k in kernels])
    todo = missing(kernels)
    if check:
        for k in todo:
            print(f"missing: {k.qualname} ({len(k.signatures)} signature(s))")
        print(f"{len(kernels) - len(todo)} of {len(kernels)} kernels compiled for this CPU, under {where}")
        return 1 if todo else 0
    t = time.perf_counter()
    n = compile_missing(workers, kernels=kernels)
    left = missing(kernels)
    if left:
        raise fail(prog, None, f"numba's cache still lacks {', '.join(k.qualname for k in left)} "
                               f"(a read-only cache folder? set NUMBA_CACHE_DIR)")
    print(f"compiled {n} kernel(s) in {time.perf_counter() - t:.1f} s; {len(kernels)} of {len(kernels)} ready "
          f"for this CPU, under {where}")
    return 0


def _record(configs: list[str], out: Path, child: str | None) -> int:
    """The list written again: two child processes (numba reads NUMBA_CACHE_DIR at import: each
    starts with an empty one), one running the shards as ``--workers 1`` does, one as a pool's
    worker gets them; their kernels merged."""
    # lazy: loads when the command runs
    from simlidar.kernels import load_kernels, merged, record_in_child, write_kernels

    if child:
        write_kernels(_recorded(configs, child == "worker"), out)
        return 0
    parts = []
    with tempfile.TemporaryDirectory() as tmp:
        for kind in ("main", "worker"):
            part = Path(tmp) / f"{kind}.json"
            rc = record_in_child([sys.executable, "-m", "simlidar", "compile", "--record", *configs,
                                  "--record-child", kind, "--out", str(part)])
            if rc:
                return rc
            parts.append(load_kernels(part))
    kernels = merged(parts)
    write_kernels(kernels, out)
    print(f"wrote {len(kernels)} kernels ({sum(len(k.signatures) for k in kernels)} signatures, "
          f"{sum(k.seconds for k in kernels):.1f} s of compilation) to {out}")
    return 0


def _recorded(configs: list[str], as_worker: bool) -> list:
    """The kernels called by the shards of the demo's config (cut to three frames a shard) and of
    each of ``configs``, run in a scratch folder in this process with every kernel thread or, with
    ``as_worker``, as a pool's worker gets them: a copy (arrays read-only here arrive writable in a
    worker, as in a deep copy — another argument type to numba), one kernel thread."""
    # lazy: loads when the command runs
    from simlidar.cli.demo import DEMO_CONFIG
    from simlidar.generate.config import load_generation_config
    from simlidar.generate.shard import run_shard
    from simlidar.kernels import record

    def run() -> None:
        cfgs = [load_generation_config({**DEMO_CONFIG, "duration_s": 0.3}, source="simlidar demo")]
        cfgs += [load_generation_config(c) for c in configs]
        with tempfile.TemporaryDirectory() as tmp:
            for i, cfg in enumerate(cfgs):
                for s in cfg.shards:
                    if as_worker:
                        run_shard(copy.deepcopy(s), Path(tmp) / str(i), threads=1)
                    else:
                        run_shard(s, Path(tmp) / str(i))

    return record(run)
