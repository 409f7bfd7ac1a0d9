"""The ``simlidar`` command line. Each sub-command lives in its own module with ``register(sub)``."""

from __future__ import annotations

import argparse
import importlib
import os
import sys

from simlidar import __version__
from simlidar.atomic import WRITE_ERRNOS
from simlidar.errors import SimlidarError

# module name -> registers its sub-commands; imported lazily-cheap (heavy imports go inside handlers)
_COMMAND_MODULES = ["sensors", "scan", "body", "motion", "config", "generate", "validate", "demo", "sweep", "bench", "view", "export", "report", "realscan", "fidelity", "calibrate", "compile"]
DESCRIPTION = ("Simulate a rotating LiDAR scanning SMPL-format people in a scene and write labelled datasets "
               "for human motion capture (LiDARCap); view, export and report on them.")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="simlidar", description=DESCRIPTION)
    parser.add_argument("--version", action="version", version=f"simlidar {__version__}")
    commands = parser.add_subparsers(dest="command", required=True)
    for name in _COMMAND_MODULES:
        importlib.import_module(f"simlidar.cli.{name}").register(commands)
    return parser


def run_command(prog: str, args: argparse.Namespace, interrupted: str) -> int:
    """Run a parsed command: a user mistake (SimlidarError) prints one line and returns 2, so does
    a failed write (a full disk, a read-only folder: ``simlidar.atomic.WRITE_ERRNOS``; the line
    names the file, then ``interrupted``); Ctrl-C prints ``interrupted`` and returns 130, a
    closed output pipe is not an error."""
    try:
        rc = args.func(args)
    except SimlidarError as e:
        print(f"{prog}: error: {e}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # output piped into `head` and closed
        sys.stderr.close()
        return 0
    except OSError as e:
        if e.errno not in WRITE_ERRNOS:
            raise
        where = f"{e.filename}: " if e.filename else ""
        print(f"{prog}: error: {where}{os.strerror(e.errno)} ({interrupted})", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{prog}: interrupted ({interrupted})", file=sys.stderr)
        return 130
    except SystemError as e:  # a Ctrl-C landing inside a compiled (numba) call surfaces as this
        if not isinstance(e.__cause__, KeyboardInterrupt):
            raise
        print(f"{prog}: interrupted ({interrupted})", file=sys.stderr)
        return 130
    return int(rc or 0)


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    resumable = args.command in ("generate", "demo")
    return run_command("simlidar", args, "finished files are kept; re-run with --resume" if resumable
                       else "finished files are kept; nothing half-written is left")  # fmt: skip


if __name__ == "__main__":
    sys.exit(main())
