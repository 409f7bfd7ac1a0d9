"""``simlidar body``: inspect, pose/export and (re)build SMPL-format body models."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from simlidar.atomic import atomic_path
from simlidar.cli.sweep import parse_numbers
from simlidar.errors import fail


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("body", help="SMPL-format body models: info, export a posed mesh, build the open body")
    bsub = p.add_subparsers(dest="body_command", required=True)

    info = bsub.add_parser("info", help="print vertices, faces, joints, height at beta = 0 and the source")
    info.add_argument("name", nargs="?", default="open", help="open (default), open-child, or an SMPL .pkl/.npz path")
    info.set_defaults(func=_info)

    exp = bsub.add_parser("export", help="write a posed mesh (.ply/.obj/.stl via trimesh)")
    exp.add_argument("name", help="open, open-child, or an SMPL .pkl/.npz path")
    exp.add_argument("--pose", default="zero", help="'zero', a .npy of 72 axis-angle values (or (T,72)), or a motion file/name")
    exp.add_argument("--frame", type=int, default=0, help="frame index into a motion or (T,72) array")
    exp.add_argument("--betas", type=float, nargs="*", default=None, help="shape coefficients (default zeros)")
    exp.add_argument("--out", required=True, help="output mesh path (.ply, .obj, .stl)")
    exp.set_defaults(func=_export)

    clo = bsub.add_parser("clothing", help="the clothing catalogue; with --sensor, what each garment adds (docs/BODY.md)")
    clo.add_argument("--sensor", help="also count the points each entry adds on this preset or sensor YAML")
    clo.add_argument("--distances", default="12,17,22", help="metres, for --sensor (default 12,17,22)")
    clo.add_argument("--frames", type=int, default=2, help="sweeps per facing, for --sensor (default 2)")
    clo.add_argument("--entries", help="comma list of outfits/garments (default: none and every garment)")
    clo.set_defaults(func=_clothing)

    build = bsub.add_parser("build", help="rebuild the open body from the anny package (optional extra)")
    build.add_argument("--variant", choices=["open", "open-child"], default="open")
    build.add_argument("--out", default=None, help="output .npz (default: the packaged file of the variant)")
    build.add_argument("--samples", type=int, default=1000, help="phenotype samples for PCA and regressor")
    build.add_argument("--seed", type=int, default=0)
    build.set_defaults(func=_build)


def _info(args: argparse.Namespace) -> int:
    # lazy: loads when the command runs (--help imports only numpy)
    import torch

    from simlidar.body import SMPL_JOINT_NAMES, load_body

    body = load_body(args.name, dtype=torch.float64)
    with torch.no_grad():
        v = body(torch.zeros(1, 72)).vertices[0]
    height = float(v[:, 1].max() - v[:, 1].min())
    print(f"body      {args.name}")
    print(f"source    {body.source}")
    print(f"vertices  {body.num_vertices}")
    print(f"faces     {body.faces.shape[0]}")
    print(f"joints    {len(SMPL_JOINT_NAMES)} (SMPL order)")
    print(f"betas     {body.num_betas}")
    print(f"pose blend shapes  {'yes' if body.posedirs is not None else 'no'}")
    print(f"height at beta = 0  {height:.3f} m")
    if "attribution" in body.meta:
        print(f"attribution  {body.meta['attribution']}")
    return 0


def _pose_from_arg(spec: str, frame: int):
    """(72,) pose and (3,) translation (and betas or None) from --pose / --frame."""
    if spec == "zero":
        return np.zeros(72), np.zeros(3), None
    if spec.endswith(".npy"):
        # lazy: loads when the command runs (--help imports only numpy)
        from simlidar.limits import read_npy

        a = read_npy(spec, "pose")  # its declared shape checked against the file and memory first
        a = a.reshape(-1, 72) if a.size % 72 == 0 and a.size > 0 else None
        if a is None:
            raise fail(spec, None, "72 axis-angle values or an array of shape (T, 72)")
        if not 0 <= frame < len(a):
            raise fail(spec, "--frame", f"an index in [0, {len(a)})")
        return a[frame], np.zeros(3), None
    # lazy: loads when the command runs (--help imports only numpy; not needed for zero/.npy)
    from simlidar.motion import load_motion

    m = load_motion(spec)
    if not 0 <= frame < len(m.poses):
        raise fail(spec, "--frame", f"an index in [0, {len(m.poses)})")
    betas = getattr(m, "betas", None)
    return np.asarray(m.poses[frame]), np.asarray(m.trans[frame]), betas


def _export(args: argparse.Namespace) -> int:
    # lazy: loads when the command runs (--help imports only numpy)
    import torch
    import trimesh

    from simlidar.body import load_body

    body = load_body(args.name, dtype=torch.float64)
    pose, trans, betas = _pose_from_arg(args.pose, args.frame)
    if args.betas is not None:
        betas = np.asarray(args.betas)
    b = None if betas is None else np.asarray(betas, dtype=np.float64).reshape(1, -1)[:, : body.num_betas]
    with torch.no_grad():
        out = body(np.asarray(pose, dtype=np.float64)[None], b, np.asarray(trans, dtype=np.float64)[None])
    mesh = trimesh.Trimesh(out.vertices[0].numpy(), body.faces_np, process=False)
    out_path = Path(args.out)
    with atomic_path(out_path, suffix=out_path.suffix) as tmp:
        mesh.export(tmp, file_type=out_path.suffix.lstrip(".") or "ply")
    print(f"wrote {out_path} ({body.num_vertices} vertices, {len(body.faces_np)} faces)")
    return 0


def _clothing(args: argparse.Namespace) -> int:
    # lazy: loads when the command runs (--help imports only numpy)
    from simlidar.body import load_body
    from simlidar.body.clothing import GARMENTS, OUTFITS, check_clothing_name
    from simlidar.studies.garments import effects_table, garment_effect

    print("| garment | thickness (cm) | reflectivity | description |\n|---|---|---|---|")
    for g in GARMENTS.values():
        kind = "tube" if g.tube else "carried" if g.carried else f"{100 * g.thickness_m:.1f}"
        print(f"| `{g.name}` | {kind} | {g.reflectivity[0]:g}-{g.reflectivity[1]:g} | {g.description} |")
    print("\n| outfit | garments (reflectivity) | description |\n|---|---|---|")
    for o in OUTFITS.values():
        print(f"| `{o.name}` | {', '.join(f'{g} ({lo:g}-{hi:g})' for g, (lo, hi) in o.garments.items())} | {o.description} |")
    entries = ["none", *GARMENTS] if not args.entries else ["none"] + [e.strip() for e in args.entries.split(",") if e.strip()]
    for e in entries[1:]:
        try:
            check_clothing_name(e)
        except ValueError as err:
            raise fail("simlidar body clothing", "--entries", f"{err}, found {e!r}") from None
    sensor, distances = None, ()
    if args.sensor:
        # lazy: loads when the command runs (--help imports only numpy)
        from simlidar.sensor import load_sensor

        sensor, distances = load_sensor(args.sensor), tuple(parse_numbers(args.distances, "--distances"))
    body = load_body("open")
    print("\n" + effects_table([garment_effect(body, e, sensor, distances, args.frames) for e in entries]))
    return 0


def _build(args: argparse.Namespace) -> int:
    # lazy: loads when the command runs (--help imports only numpy)
    from simlidar.body.arrays import write_open_npz
    from simlidar.body.build_open import build_open_body
    from simlidar.body.loader import builtin_path

    arrays = build_open_body(samples=args.samples, seed=args.seed, variant=args.variant)
    out = Path(args.out) if args.out else builtin_path(args.variant)
    write_open_npz(out, arrays)
    m = arrays.meta
    print(f"wrote {out} ({out.stat().st_size / 1e6:.2f} MB): {m['source']}")
    print(
        f"PCA explained variance {m['pca_explained_variance']:.5f}; joint regressor error "
        f"mean {m['regressor_error_mean_m'] * 1000:.1f} mm, max {m['regressor_error_max_m'] * 1000:.1f} mm"
    )
    return 0
