"""``simlidar validate DIR``: check a generated dataset; exit 1 with the list of problems."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("validate", help="check a dataset's schema, shapes, NaNs, label ranges and checksums")
    p.add_argument("dir", help="dataset directory written by simlidar generate or demo")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    # lazy: loads when the command runs (--help imports only numpy)
    from simlidar.generate.validate import validate_dataset

    problems = validate_dataset(args.dir)
    for line in problems:
        print(line)
    print(f"{args.dir}: {'OK' if not problems else f'{len(problems)} problem(s)'}")
    return 1 if problems else 0
