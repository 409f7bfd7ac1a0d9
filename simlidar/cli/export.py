"""``simlidar export DIR --format mcap|rosbag2 --out PATH``: sequences as ROS 2 recordings."""

from __future__ import annotations

import argparse
from pathlib import Path

from simlidar.errors import fail


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("export", help="write sequences as ROS 2 recordings: MCAP (Foxglove, ros2 bag) or a rosbag2 folder")
    p.add_argument("path", help="a dataset folder (every sequence, or --sequence) or one sequence file (.h5)")
    p.add_argument("--format", required=True, choices=["mcap", "rosbag2"], help="mcap: one .mcap file; rosbag2: a bag folder")
    p.add_argument("--out", required=True,
                   help="one sequence: the .mcap file or bag folder; several: a folder that gets one per sequence, named by shard")
    p.add_argument("--sequence", help="with a dataset folder: only this sequence (index or shard name)")
    p.add_argument("--start-time", type=float, default=0.0, metavar="S",
                   help="clock value of the first sweep, seconds (default 0: the simulated clock as it is)")
    p.add_argument("--storage", choices=["sqlite3", "mcap"], default="sqlite3", help="rosbag2 storage (default sqlite3)")
    p.add_argument("--no-space-check", action="store_true",
                   help="write even when the estimated recordings exceed the free space (docs/TOOLS.md)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    # lazy: loads when the command runs (--help imports only numpy)
    from simlidar.formats.locate import resolve_input
    from simlidar.formats.ros import ExportOptions, export_bytes, export_sequence
    from simlidar.limits import check_free_space

    kind, paths = resolve_input(args.path, args.sequence, all_sequences=True)
    if kind != "sequence":
        raise fail(str(args.path), None, "a sequence file or dataset folder (a LiDARCap file holds no sweeps to export)")
    out = Path(args.out)
    ext = ".mcap" if args.format == "mcap" else ""
    if len(paths) == 1:
        if args.format == "mcap" and out.suffix != ".mcap":
            raise fail("--out", str(out), "a file ending in .mcap")
        targets = [out]
    else:
        if out.exists() and not out.is_dir():
            raise fail("--out", str(out), f"a folder for {len(paths)} sequences (it is a file)")
        targets = [out / f"{p.stem}{ext}" for p in paths]
    if not args.no_space_check:  # before anything is written
        check_free_space(out, sum(export_bytes(p) for p in paths), f"{len(paths)} {args.format} recording(s)", "--no-space-check")
    opts = ExportOptions(start_time_s=args.start_time, storage=args.storage)
    for src, dst in zip(paths, targets):
        counts = export_sequence(src, dst, args.format, opts)
        print(f"wrote {dst}: {counts['/points']} frames, " + ", ".join(f"{t} {n}" for t, n in counts.items()))
    return 0
