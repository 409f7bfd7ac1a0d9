"""``simlidar bench NAME``: speed benchmarks, printed as ratio tables measured in one run."""

from __future__ import annotations

import argparse
import importlib

from simlidar.bench import BENCHMARKS


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench", help="run a speed benchmark (raycast, body, pipeline)")
    bsub = p.add_subparsers(dest="bench", required=True)
    for name in BENCHMARKS:
        try:
            mod = importlib.import_module(f"simlidar.bench.{name}")
        except ModuleNotFoundError as e:
            if e.name == f"simlidar.bench.{name}":
                continue
            raise
        bp = bsub.add_parser(name, help=(mod.__doc__ or name).strip().splitlines()[0])
        mod.add_arguments(bp)
        bp.set_defaults(func=mod.run)
