"""``simlidar motion``: list the action library, preview an action or file, export it."""

from __future__ import annotations

import argparse

from simlidar.errors import fail


def register(sub) -> None:
    p = sub.add_parser("motion", help="motions: the action library, previews, export to .npz/.bvh")
    msub = p.add_subparsers(dest="motion_command", required=True)
    msub.add_parser("list", help="list the library actions").set_defaults(func=_list)
    for name, func, helptext in (("show", _show, "draw a strip of skeleton poses (PNG)"),
                                 ("export", _export, "write a motion as native .npz, AMASS-style .npz (--amass) or .bvh")):  # fmt: skip
        q = msub.add_parser(name, help=helptext)
        q.add_argument("name", help="library action name or a motion file (.npz AMASS/native, .bvh)")
        q.add_argument("--out", required=True, help="output file")
        q.add_argument("--duration", type=float, default=4.0 if name == "show" else 10.0, help="seconds (library actions)")
        q.add_argument("--fps", type=float, default=None, help="frame rate in Hz (default: 30 for actions, the file's own)")
        q.add_argument("--speed", type=float, default=1.0)
        q.add_argument("--amplitude", type=float, default=1.0)
        q.add_argument("--variation", type=float, default=0.0)
        q.add_argument("--seed", type=int, default=0)
        q.add_argument("--mapping", default=None, help="BVH joint mapping YAML (source joint: SMPL joint)")
        if name == "show":
            q.add_argument("--frames", type=int, default=8, help="poses in the strip")
        else:
            q.add_argument("--amass", action="store_true", help="write an AMASS SMPL-H layout .npz")
        q.set_defaults(func=func)


def _load(args: argparse.Namespace):
    # lazy: loads when the command runs (--help imports only numpy)
    from simlidar.motion import load_motion
    from simlidar.motion.library import ACTIONS

    if args.name in ACTIONS:
        return load_motion(args.name, fps=args.fps, duration_s=args.duration, speed=args.speed,
                           amplitude=args.amplitude, variation=args.variation, seed=args.seed)  # fmt: skip
    extra = {"mapping": args.mapping} if args.mapping and args.name.lower().endswith(".bvh") else {}
    return load_motion(args.name, fps=args.fps, **extra)


def _list(args: argparse.Namespace) -> int:
    # lazy: loads when the command runs (--help imports only numpy)
    from simlidar.motion.library import ACTIONS

    for name, spec in ACTIONS.items():
        print(f"{name:26s} {spec.description}")
    return 0


def _show(args: argparse.Namespace) -> int:
    # lazy: loads when the command runs (--help imports only numpy)
    from simlidar.motion.preview import save_preview

    out = save_preview(_load(args), args.out, frames=args.frames)
    print(f"wrote {out}")
    return 0


def _export(args: argparse.Namespace) -> int:
    # lazy: loads when the command runs (--help imports only numpy)
    from simlidar.motion import save_amass

    motion = _load(args)
    out = args.out
    if out.lower().endswith(".bvh"):
        motion.to_bvh(out)
    elif out.lower().endswith(".npz"):
        save_amass(motion, out) if args.amass else motion.save(out)
    else:
        raise fail(out, "--out", "a .npz or .bvh file name")
    print(f"wrote {out} ({motion.num_frames} frames at {motion.fps:g} Hz)")
    return 0
