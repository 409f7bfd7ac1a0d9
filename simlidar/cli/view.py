"""``simlidar view PATH``: a sequence, a dataset's sequence or a LiDARCap file as a Rerun recording."""

from __future__ import annotations

import argparse
from pathlib import Path

from simlidar.errors import fail
from simlidar.viz.colors import COLOR_MODES
from simlidar.viz.serve import serve_recording


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("view", help="write a 3D Rerun recording (.rrd) of a sequence, dataset or LiDARCap file; --serve opens the web viewer")
    p.add_argument("path", help="a sequence file (.h5), a dataset folder (pick one with --sequence) or a lidarcap_*.hdf5 file")
    p.add_argument("--out", help="output .rrd (default: <sequence name>.rrd in the current folder)")
    p.add_argument("--sequence", help="with a dataset folder: the sequence's index or (part of) its shard name (default: the first)")
    p.add_argument("--color", choices=COLOR_MODES, default="instance", help="point colours (default: instance)")
    p.add_argument("--mesh", action="store_true", help="also show each person's posed body mesh")
    p.add_argument("--stride", type=int, default=1, help="keep every n-th frame (default 1: all)")
    p.add_argument("--serve", action="store_true", help="after writing, serve the recording in rerun's web viewer until Ctrl-C")
    p.add_argument("--web-port", type=int, default=9090, help="web viewer port with --serve (default 9090)")
    p.add_argument("--no-browser", action="store_true", help="with --serve: do not open a browser, only print the address")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    # lazy: loads when the command runs (--help imports only numpy)
    from simlidar.formats.locate import resolve_input
    from simlidar.viz.rerun_view import ViewOptions, write_lidarcap_recording, write_sequence_recording

    if args.stride < 1:
        raise fail("--stride", str(args.stride), "a positive integer")
    kind, (path,) = resolve_input(args.path, args.sequence)
    out = Path(args.out) if args.out else Path(f"{path.stem}.rrd")
    if out.suffix != ".rrd":
        raise fail("--out", str(out), "a file ending in .rrd")
    opts = ViewOptions(color=args.color, mesh=args.mesh, stride=args.stride)
    if kind == "lidarcap":
        if args.mesh:
            raise fail("--mesh", None, "a sequence file (a LiDARCap file has no betas per person to pose a mesh with)")
        write_lidarcap_recording(path, out, opts)
    else:
        write_sequence_recording(path, out, opts)
    print(f"wrote {out} ({kind} {path}); open it with: rerun {out}")
    if args.serve:
        serve_recording(out, args.web_port, open_browser=not args.no_browser)
    return 0
