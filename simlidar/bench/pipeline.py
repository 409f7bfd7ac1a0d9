"""Pipeline: full labelled sweeps per second vs raw ray casting of the same rays, in one run.

Measures, for one sensor in ``patio`` with 1 and with 3 walking people:
- raw: one ray cast of every ray of a sweep against the scene plus the posed bodies (the work a
  naive simulator does per frame), expressed in frames/s;
- pipeline: ``simulate_sweep`` (static scene cached, bodies re-posed per block of columns,
  noise, drop, intensity and every label) in frames/s, and its efficiency = pipeline / raw;
- LiDARCap-ready: frames/s of the person's 512-point cloud plus its ground truth
  (``iter_frames`` with ``scope: people``, the scene cast once, then ``fix_points_num``).
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import numpy as np


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--sensor", default="os1-128", help="sensor preset (default os1-128)")
    p.add_argument("--columns", type=int, default=2048, help="columns per revolution (default 2048)")
    p.add_argument("--frames", type=int, default=20, help="frames timed per setting (default 20)")
    p.add_argument("--people", default="1,3", help="people counts to time (default 1,3)")
    p.add_argument("--block-columns", type=int, default=1, help="rolling-shutter block (default 1 column: every column its own pose)")


def _spec(sensor: str, columns: int, people: int, frames: int, block: int):
    from simlidar.generate.config import load_generation_config

    cfg = load_generation_config({
        "seed": 0, "duration_s": frames / 10.0, "sensors": [{"preset": sensor, "columns": columns}],
        "scenes": ["patio"], "motions": ["walking"], "bodies": {"count": 1}, "people_per_scene": people,
        "placements": [{"type": "line", "from": 12.0, "to": 20.0}], "simulation": {"block_columns": block},
    }, source="bench")
    return cfg.shards[0]


def run(args: argparse.Namespace) -> int:
    import torch

    from simlidar.formats.lidarcap import fix_points_num
    from simlidar.generate.shard import build_shard, iter_frames
    from simlidar.raycast import make_raycaster

    torch.set_num_threads(1)  # as generation shards run (deterministic reductions)
    rows = []
    for k in [int(x) for x in args.people.split(",")]:
        spec = _spec(args.sensor, args.columns, k, args.frames, args.block_columns)
        built = build_shard(spec)
        sensor, scene, people, static = built
        n_rays = len(static.hits.t)
        # raw ray casting: scene + posed bodies in one caster, every ray of the sweep
        caster = make_raycaster("default")
        for m in scene.meshes:
            caster.add_mesh(m.name, m.vertices, m.faces)
        for i, p in enumerate(people):
            caster.add_mesh(f"person{i}", p.posed(np.array([0.0]))[0][0], p.body.faces_np, dynamic=True)
        caster.cast(static.origins_w[:1000], static.dirs_w[:1000])
        reps = max(3, args.frames // 4)
        t = time.perf_counter()
        for _ in range(reps):
            for i, p in enumerate(people):
                caster.set_vertices(f"person{i}", p.posed(np.array([0.1]))[0][0])
            caster.cast(static.origins_w, static.dirs_w)
        raw_fps = reps / (time.perf_counter() - t)
        # pipeline: full labelled sweeps
        from simlidar.simulate.sweep import simulate_sweep

        inst = [p.instance() for p in people]
        rng = np.random.default_rng(0)
        simulate_sweep(static, inst, 0.0, rng, block_columns=args.block_columns)
        t = time.perf_counter()
        n_pts = 0
        for f in range(args.frames):
            n_pts += len(simulate_sweep(static, inst, f * 0.1, rng, block_columns=args.block_columns))
        pipe_fps = args.frames / (time.perf_counter() - t)
        # LiDARCap-ready frames (person 1's 512 points + ground truth; only the people's columns)
        ready = replace(spec, simulation=spec.simulation.model_copy(update={"scope": "people"}))
        t = time.perf_counter()
        for _, _, pts, gt in iter_frames(ready, built):
            sel = pts["instance"] == 1
            if sel.any():
                fix_points_num(pts.xyz[sel].astype(np.float64), rng)
        ready_fps = args.frames / (time.perf_counter() - t)
        rows.append((k, n_rays, raw_fps, pipe_fps, ready_fps, n_pts / args.frames))
    real_time = 10.0
    print(f"sensor {args.sensor} at {args.columns} columns, patio, block {args.block_columns} columns, {args.frames} frames each")
    print(f"{'people':>6} {'rays/sweep':>10} {'raw cast fps':>12} {'pipeline fps':>12} {'efficiency':>10} {'x real time':>11} {'lidarcap fps':>12} {'points/sweep':>12}")
    for k, n, raw, pipe, ready, npts in rows:
        print(f"{k:>6} {n:>10} {raw:>12.1f} {pipe:>12.1f} {pipe / raw:>10.2f} {pipe / real_time:>11.2f} {ready:>12.1f} {npts:>12.0f}")
    print("efficiency = pipeline fps / raw full-sweep ray-cast fps of the same rays, measured in this run;"
          " targets on 2 cores: pipeline >= 50 fps (5x real time) and efficiency >= 0.5")
    return 0
