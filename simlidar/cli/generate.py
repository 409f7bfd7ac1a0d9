"""``simlidar generate CONFIG.yaml --out DIR``: a labelled dataset from one config."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("generate", help="generate a labelled dataset (sequence files + LiDARCap export) from a config")
    p.add_argument("config", help="generation config YAML (see configs/ and docs/GENERATE.md)")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--workers", type=int, default=1, help="parallel workers (processes or Ray tasks); output bytes do not depend on it")
    p.add_argument("--engine", default="local", choices=["local", "ray"], help="local processes or Ray tasks")
    p.add_argument("--ray-address", default=None, help="address of an existing Ray cluster (default: start a local one)")
    p.add_argument("--resume", action="store_true", help="finish an interrupted run in --out (same config)")
    p.add_argument("--no-export", action="store_true", help="skip the LiDARCap export")
    p.add_argument("--no-space-check", action="store_true",
                   help="write even when the estimated output exceeds the free space (docs/GENERATE.md)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    # lazy: loads when the command runs (--help imports only numpy)
    from simlidar.generate.config import load_generation_config
    from simlidar.generate.engine import run_generation

    cfg = load_generation_config(args.config)
    print(f"{cfg.source}: {len(cfg.shards)} shard(s), config {cfg.config_hash}")
    exporting = cfg.model.export.lidarcap and not args.no_export
    manifest = run_generation(cfg, args.out, workers=args.workers, engine=args.engine, ray_address=args.ray_address,
                              resume=args.resume, space_check=not args.no_space_check, export=exporting)
    print(summarize(manifest))
    if exporting:
        print(export(cfg, args.out, manifest))
    return 0


def summarize(manifest: dict) -> str:
    frames = sum(e["frames"] for e in manifest["shards"])
    points = sum(e["points"] for e in manifest["shards"])
    return f"{len(manifest['shards'])}/{manifest['num_shards']} shard(s) done: {frames} frames, {points} points"


def export(cfg, out_dir, manifest) -> str:
    # lazy: loads when the command runs (--help imports only numpy)
    from simlidar.formats.lidarcap import Crop, Segmented, export_lidarcap

    e = cfg.model.export
    crop = {"realistic": Crop(e.crop_margin_m, e.ground_threshold_m), "segmented": Segmented()}.get(e.crop)
    s = export_lidarcap(out_dir, manifest, body_model=cfg.model.bodies.model, test_fraction=e.test_fraction,
                        full_joints=e.full_joints, min_points=e.min_points, seed=cfg.model.seed, crop=crop)
    msg = f"LiDARCap export: {s['train_frames']} train / {s['test_frames']} test frames"
    return msg + (f" ({s['note']})" if "note" in s else "")
