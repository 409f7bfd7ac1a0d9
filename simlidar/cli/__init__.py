"""The ``simlidar`` command line. Each sub-command lives in its own module with ``register(sub)``."""

from __future__ import annotations

import argparse
import importlib
import sys

# module name -> registers its sub-commands; imported lazily-cheap (heavy imports go inside handlers)
_COMMAND_MODULES = ["sensors", "scan", "body", "motion", "generate", "validate", "demo", "sweep", "bench"]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="simlidar", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    for name in _COMMAND_MODULES:
        try:
            mod = importlib.import_module(f"simlidar.cli.{name}")
        except ModuleNotFoundError as e:  # a command module not written yet
            if e.name == f"simlidar.cli.{name}":
                continue
            raise
        mod.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    from simlidar.errors import SimlidarError

    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        rc = args.func(args)
    except SimlidarError as e:
        print(f"simlidar: error: {e}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # output piped into `head` and closed: not an error
        sys.stderr.close()
        return 0
    except KeyboardInterrupt:
        print("simlidar: interrupted (finished files are kept; re-run with --resume)", file=sys.stderr)
        return 130
    return int(rc or 0)


if __name__ == "__main__":
    sys.exit(main())
