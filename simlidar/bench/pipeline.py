"""Pipeline: full labelled sweeps per second vs raw ray casting of the same rays, in one run.

Measures, for one sensor in ``patio`` with 1 and with 3 walking people:
- raw: one ray cast of every ray of a sweep against the scene plus the posed bodies (the work a
  naive simulator does per frame), in frames/s, with every installed backend: the fastest counts;
- pipeline: full labelled sweeps with their ground truth as generation makes them (``iter_frames``
  with ``scope: all``: static scene cached, bodies re-posed per block of columns, noise, drop,
  intensity and every label) in frames/s, and its ratio to the fastest raw cast;
- LiDARCap-ready: frames/s of the person's 512-point cloud plus its ground truth
  (``iter_frames`` with ``scope: people``, the scene cast once, then ``fix_points_num``); for a
  sensor whose beam model is not thin (the presets' edge model), also the same frames with thin
  rays, alternating, and the ratio (the beam model's cost);
- moving / static: full labelled sweeps of the same shard with the sensor on a car driving at
  ``--moving-speed`` m/s (``platform: {type: linear}``: each sweep's scene cast of its own, the
  people cast by the any-ray caster), alternating with the static sensor's, and their ratio
  (with the first people count; ``--moving-speed 0`` skips it);
- with ``--peer``: the peer script (``simlidar.bench.peer``: smplx + Open3D, one pose per frame)
  on the same body, motion, sensor and distances, and our LiDARCap-ready rate as a ratio of its.

A last line gives the run's headline figures for the first people count: LiDARCap-ready (and
its ratio to the peer's with ``--peer``), full sweeps, the beam model / thin ratio and moving /
static.

``--json FILE`` writes every figure for scripts.
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace

import numpy as np

from simlidar.atomic import write_text_atomic


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--sensor", default="os1-128", help="sensor preset (default os1-128)")
    p.add_argument("--columns", type=int, default=2048, help="columns per revolution (default 2048)")
    p.add_argument("--frames", type=int, default=20, help="frames timed per setting (default 20)")
    p.add_argument("--people", default="1,3", help="people counts to time (default 1,3)")
    p.add_argument("--block-columns", type=int, default=1, help="rolling-shutter block (default 1 column: every column its own pose)")
    p.add_argument("--people-caster", choices=["auto", "angular", "clustered", "bvh", "warp"], default="auto",
                   help="LiDARCap-ready frames through this people caster (simulation.people_caster; clustered: the "
                        "any-ray caster; warp: the batched Warp caster, on a GPU when Warp sees one)")
    p.add_argument("--moving-speed", type=float, default=10.0,
                   help="also time full sweeps from a sensor driving at this speed, m/s, against the static sensor's "
                        "(the moving / static ratio; with the first people count; default 10, 0: skip)")
    p.add_argument("--peer", action="store_true", help="also time the peer script (smplx + Open3D; the bench extra) with 1 person")
    p.add_argument("--json", help="write every figure to this JSON file")


def _spec(sensor: str, columns: int, people: int, frames: int, block: int, beam: str | None = None,
          platform: dict | None = None):
    # lazy: loads when the command runs (--help imports only numpy)
    from simlidar.generate.config import load_generation_config

    entry = {"preset": sensor, "columns": columns, **({"beam": beam} if beam else {}),
             **({"platform": platform} if platform else {})}
    cfg = load_generation_config({
        "seed": 0, "duration_s": frames / 10.0, "sensors": [entry],
        "scenes": ["patio"], "motions": ["walking"], "bodies": {"population": "mean", "count": 1}, "people_per_scene": people,
        "placements": [{"type": "line", "from": 12.0, "to": 20.0}], "simulation": {"block_columns": block},
    }, source="bench")
    return cfg.shards[0]


def run(args: argparse.Namespace) -> int:
    # lazy: loads when the command runs (--help imports only numpy)
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # as generation shards run (deterministic reductions)
    try:
        return _run(args)
    finally:
        torch.set_num_threads(threads)


def _run(args: argparse.Namespace) -> int:
    # lazy: loads when the command runs (--help imports only numpy)
    from simlidar.formats.lidarcap import fix_points_num
    from simlidar.generate.shard import build_shard, iter_frames
    from simlidar.raycast import available_backends

    rows, peer, moving = [], None, None
    counts = [int(x) for x in args.people.split(",")]
    for k in counts:
        spec = _spec(args.sensor, args.columns, k, args.frames, args.block_columns)
        built = build_shard(spec)
        sensor, scene, people, sim = built
        static = sim.static  # a static mount: the scan cast once
        n_rays = len(static.hits.t)
        # raw ray casting with every backend: scene + posed bodies in one caster, every ray of the sweep
        reps = max(3, args.frames // 4)
        raw_passes = {name: _raw_pass(name, scene, people, static, reps) for name in available_backends()}
        raw = {name: _timed(reps, [run])[0] for name, run in raw_passes.items()}
        raw_name = max(raw, key=raw.get)
        # pipeline: full labelled sweeps with their ground truth, as generation makes them; timed in
        # passes alternating with the fastest raw cast's (the machine's speed drifts: pairs share it)
        full = replace(spec, simulation=spec.simulation.model_copy(update={"scope": "all"}))
        n_pts = []

        def full_sweeps() -> None:
            n_pts.append(sum(len(pts) for _, _, pts, _ in iter_frames(full, built)))

        raw_again, pipe_fps = _timed([reps, args.frames], [raw_passes[raw_name], full_sweeps])
        raw_fps = max(raw_again, *raw.values())  # the fastest raw rate seen, for a ratio that does not flatter
        if args.moving_speed > 0 and k == counts[0]:  # the same shard from a driving sensor, passes alternating
            moving = _moving(args, k, full, built, full_sweeps)
        # LiDARCap-ready frames (person 1's 512 points + ground truth; only the people's columns),
        # alternating with the peer's passes when it runs
        ready = replace(spec, simulation=spec.simulation.model_copy(update={"scope": "people",
                                                                            "people_caster": args.people_caster}))
        rng = np.random.default_rng(0)
        ready_points: dict[str, list[int]] = {"own": [], "thin": []}

        def lidarcap_ready(shard=ready, shard_built=built, key="own") -> None:
            ready_points[key].clear()
            for _, _, pts, gt in iter_frames(shard, shard_built):
                sel = pts["instance"] == 1
                ready_points[key].append(int(sel.sum()))
                if sel.any():
                    fix_points_num(pts.xyz[sel].astype(np.float64), rng)

        passes = [lidarcap_ready]
        if sensor.beam.model != "thin":  # the same frames with thin rays, for the beam model's cost
            thin_spec = _spec(args.sensor, args.columns, k, args.frames, args.block_columns, beam="thin")
            thin_ready = replace(thin_spec, simulation=ready.simulation)
            thin_built = build_shard(thin_spec)
            passes.append(lambda: lidarcap_ready(thin_ready, thin_built, "thin"))
        peer_pass = _peer(built, spec.body_model) if args.peer and k == 1 else None
        if peer_pass is not None:
            run_peer, counts = peer_pass
            times = np.arange(args.frames) * sensor.sweep_period_s
            passes.append(lambda: run_peer(times))
        fps = _timed(args.frames, passes)
        ready_fps = fps[0]
        thin_fps = fps[1] if len(passes) > 1 and sensor.beam.model != "thin" else ready_fps
        if peer_pass is not None:
            peer = {"lidarcap_ready_fps": fps[-1], "points_mean": float(np.mean(counts))}
        beam = {"model": sensor.beam.model, "thin_lidarcap_ready_fps": thin_fps, "cost_ratio": ready_fps / thin_fps,
                "person_points": float(np.mean(ready_points["own"])) if ready_points["own"] else 0.0,
                "thin_person_points": float(np.mean(ready_points["thin"] or ready_points["own"] or [0]))}
        rows.append((k, n_rays, raw_fps, raw_name, raw, pipe_fps, ready_fps, n_pts[0] / args.frames, beam))
    real_time = 10.0
    print(f"sensor {args.sensor} at {args.columns} columns, patio, block {args.block_columns} columns, {args.frames} frames each;"
          f" LiDARCap-ready through the {args.people_caster} people caster")
    print(f"{'people':>6} {'rays/sweep':>10} {'raw cast fps':>12} {'(backend)':>9} {'pipeline fps':>12} {'x raw':>6} "
          f"{'x real time':>11} {'lidarcap fps':>12} {'points/sweep':>12}")
    for k, n, raw, name, _, pipe, ready, npts, _ in rows:
        print(f"{k:>6} {n:>10} {raw:>12.1f} {name:>9} {pipe:>12.1f} {pipe / raw:>6.2f} {pipe / real_time:>11.2f} "
              f"{ready:>12.1f} {npts:>12.0f}")
    for k, *_, beam in rows:
        if beam["model"] != "thin":
            print(f"beam model {beam['model']} with {k} people: LiDARCap-ready {beam['cost_ratio']:.2f}x the thin-ray rate "
                  f"({beam['thin_lidarcap_ready_fps']:.1f} fps, same run), {beam['person_points']:.1f} vs "
                  f"{beam['thin_person_points']:.1f} points on person 1 per frame (target: >= 0.67x)")
    print("raw cast fps: the fastest backend's cast of every ray of a sweep into the scene and the posed bodies (set_vertices "
          "+ cast, per frame; the fastest rate seen: each backend alone, then the fastest alternating with the pipeline's "
          "passes); pipeline fps: full labelled sweeps with ground truth (iter_frames, scope all); "
          "x raw = pipeline / raw (target >= 2); every rate the best of 5 passes, compared rates' passes alternating")
    report = {"sensor": args.sensor, "columns": args.columns, "frames": args.frames, "block_columns": args.block_columns,
              "people_caster": args.people_caster,
              "rows": [{"people": k, "rays_per_sweep": n, "raw_fps": raw, "raw_backend": name, "raw_fps_by_backend": by,
                        "pipeline_fps": pipe, "efficiency": pipe / raw, "x_real_time": pipe / real_time,
                        "lidarcap_ready_fps": ready, "points_per_sweep": npts, "beam": beam}
                       for k, n, raw, name, by, pipe, ready, npts, beam in rows]}  # fmt: skip
    if args.peer and peer is not None:
        ours = next(r for r in report["rows"] if r["people"] == 1)["lidarcap_ready_fps"]
        report["peer"] = {**peer, "ours_lidarcap_ready_fps": ours, "ratio": ours / peer["lidarcap_ready_fps"]}
        print(f"peer script (smplx lbs + Open3D RaycastingScene per frame, window rays, noise, parts, 512 fill): "
              f"{peer['lidarcap_ready_fps']:.1f} LiDARCap-ready fps ({peer['points_mean']:.0f} points on the person); "
              f"ours {ours:.1f} fps = {ours / peer['lidarcap_ready_fps']:.2f}x the peer")
    if moving is not None:
        report["moving"] = moving
        print(f"moving sensor (linear, {moving['speed_mps']:g} m/s) with {moving['people']} people: full sweeps "
              f"{moving['moving_fps']:.1f} fps = {moving['ratio']:.2f}x the static sensor's {moving['static_fps']:.1f} fps "
              f"(same run; target: >= 0.5x)")
    if report["rows"]:  # the run's headline figures on one line
        first = report["rows"][0]
        parts = [f"LiDARCap-ready {first['lidarcap_ready_fps']:.1f} fps"
                 + (f" ({report['peer']['ratio']:.2f}x the peer)" if "peer" in report else ""),
                 f"full sweeps {first['pipeline_fps']:.1f} fps ({first['efficiency']:.2f}x raw)",
                 f"{first['beam']['model']} / thin {first['beam']['cost_ratio']:.2f}"]
        if moving is not None:
            parts.append(f"moving / static {moving['ratio']:.2f}")
        print(f"summary, {first['people']} people: " + ", ".join(parts))
    if args.json:
        write_text_atomic(args.json, json.dumps(report, indent=1) + "\n")
        print(f"wrote {args.json}")
    return 0


PASSES = 5  # every rate is the best of this many passes, the passes of compared rates alternating


def _timed(frames, run_passes: list) -> list[float]:
    """Frames/s of each of ``run_passes`` (``frames``: frames per pass, one count or one per pass
    function): the best of ``PASSES`` passes after one warm-up (compiled kernels load, Dr.Jit
    and Warp compile), the functions' passes alternating so that compared rates see the same
    machine (a shared machine's speed drifts by tens of per cent over seconds)."""
    frames = frames if isinstance(frames, list) else [frames] * len(run_passes)
    best = [np.inf] * len(run_passes)
    for run in run_passes:
        run()
    for _ in range(PASSES):
        for i, run in enumerate(run_passes):
            t = time.perf_counter()
            run()
            best[i] = min(best[i], time.perf_counter() - t)
    return [n / b for n, b in zip(frames, best)]


def _moving(args: argparse.Namespace, k: int, full, built, static_sweeps) -> dict:
    """Full labelled sweeps of shard ``full`` (static sensor, ``built``; one pass:
    ``static_sweeps``) and of the same shard with the sensor driving at ``args.moving_speed``
    m/s, passes alternating: frames/s of each and their ratio."""
    # lazy: loads when the command runs (--help imports only numpy)
    from simlidar.generate.shard import build_shard, iter_frames

    spec = _spec(args.sensor, args.columns, k, args.frames, args.block_columns,
                 platform={"type": "linear", "speed_mps": args.moving_speed})
    spec = replace(spec, simulation=full.simulation)
    moving_built = build_shard(spec)

    def moving_sweeps() -> None:
        for _ in iter_frames(spec, moving_built):
            pass

    static_fps, moving_fps = _timed(args.frames, [static_sweeps, moving_sweeps])
    return {"people": k, "speed_mps": args.moving_speed, "static_fps": static_fps, "moving_fps": moving_fps,
            "ratio": moving_fps / static_fps}


def _raw_pass(backend: str, scene, people, static, reps: int):
    """One pass of the naive simulator's cast with ``backend`` (``reps`` frames): the scene and
    every person (a dynamic mesh re-posed per frame) in one caster, every ray of the sweep."""
    # lazy: loads when the command runs (--help imports only numpy)
    from simlidar.raycast import make_raycaster

    caster = make_raycaster(backend)
    for m in scene.meshes:
        caster.add_mesh(m.name, m.vertices, m.faces)
    for i, p in enumerate(people):
        caster.add_mesh(f"person{i}", p.posed(np.array([0.0]))[0][0], p.body.faces_np, dynamic=True)
    poses = [[p.posed(np.array([0.1 * (f + 1)]))[0][0] for p in people] for f in range(reps)]

    def run_pass() -> None:
        for f in range(reps):
            for i, v in enumerate(poses[f]):
                caster.set_vertices(f"person{i}", v)
            caster.cast(static.origins_w, static.dirs_w)

    return run_pass


def _peer(built, body_model: str):
    """(one pass of the peer script over given times, its per-frame point counts) on the shard's
    first person, same sensor, mount and times as ours; None without the bench extra."""
    # lazy: loads when the command runs (--help imports only numpy)
    from simlidar.body import read_body_arrays
    from simlidar.bench.peer import PeerScript

    sensor, scene, people, sim = built
    static = sim.static
    try:
        peer = PeerScript(people[0], sensor, static.world_from_sensor, read_body_arrays(body_model),
                          scene.ground_z)  # fmt: skip
    except ImportError as e:
        print(f"peer script skipped: {e} (pip install -e \".[bench]\"; Open3D needs the system's libusb-1.0-0)")
        return None
    counts: list[int] = []

    def run_pass(times_s: np.ndarray) -> None:
        counts[:] = [peer.frame(float(ts))[2] for ts in times_s]

    return run_pass, counts
