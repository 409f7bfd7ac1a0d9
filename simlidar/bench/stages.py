"""Where one frame's time goes, stage by stage: a LiDARCap-ready frame and a drive-by frame.

    python -m simlidar.bench.stages [--frames 40] [--repeats 3] [--yaw-rate DEG_S] [--cases ready,drive-by]

On one thread (``set_threads(1)``: nothing made ready aside, so every stage is seen in the
calling thread; one torch thread, as generation shards run), after a warm-up pass, it times the
frames of two shards through ``iter_frames`` and the stage functions each calls:

- LiDARCap-ready: os1-128 at 2048 columns in ``patio``, one walking person at 12-20 m,
  ``scope: people`` (the bench's LiDARCap-ready shard), plus ``fix_points_num`` of the person;
- drive-by: ``configs/drive-by.yaml`` (HDL-64E at 1024 columns on a car at 10 m/s down
  ``street``, two people, ``block_columns: 8``, ``scope: all``).

Stages (the outermost call of each counts; what no stage holds is "other": the frame loop,
labels' packing, the ground-truth dict): scene: rays posed (the platform's rays into the world),
scene: cast (the static scene's ray cast of a moving sweep), scene: tables (the per-ray tables
of a moving sweep's scan: labels, intensity, weak-drop probability), planning (the people's
windows, blocks, key poses: ``plan_people``), labels (``person_labels``), people cast
(``cast_plans``: the batch's people cast), sweep state (``RayState.of``), returns (the beam
model's ``sweep_returns``: people's hits into the entries, the return model), points (the point
assembler), 512 fill (``fix_points_num``). Prints ms per frame and the share of the frame; the
medians of ``--repeats`` passes. It patches module attributes only, so the same file runs on an
older tree (``PYTHONPATH=<tree> python path/to/stages.py``) for a before/after table.
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import threading
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

_TOTALS: dict[str, float] = defaultdict(float)
_ACTIVE = threading.local()


def _timed(stage: str, fn):
    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        active = getattr(_ACTIVE, "stages", None)
        if active is None:
            active = _ACTIVE.stages = set()
        if stage in active:  # the outermost call of a stage counts
            return fn(*args, **kwargs)
        active.add(stage)
        t = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            _TOTALS[stage] += time.perf_counter() - t
            active.discard(stage)

    return wrapper


_PATCHED: list[tuple[object, str, object]] = []  # (owner, attribute, what it held): undone by _restore


def _patch(obj, name: str, stage: str) -> None:
    raw = obj.__dict__.get(name) if isinstance(obj, type) else getattr(obj, name, None)
    if raw is None:
        return
    _PATCHED.append((obj, name, raw))
    if isinstance(raw, classmethod):
        setattr(obj, name, classmethod(_timed(stage, raw.__func__)))
    else:
        setattr(obj, name, _timed(stage, raw))


def _instrument() -> None:
    # lazy: loads when the command runs
    import simlidar.generate.shard as shard
    import simlidar.platform as platforms
    import simlidar.simulate.scene_scan as scene_scan
    import simlidar.simulate.sweep as sweep
    from simlidar.sensor.beams import BEAM_MODELS

    for name in dir(platforms):
        kind = getattr(platforms, name)
        if isinstance(kind, type) and issubclass(kind, platforms.Platform):
            for method in ("rays_in_world", "rays_at_firings"):
                _patch(kind, method, "scene: rays posed")
    _patch(scene_scan, "_static_scan", "scene: tables")
    _patch(shard, "plan_people", "planning")
    _patch(shard, "person_labels", "labels")
    _patch(shard, "cast_plans", "people cast")
    _patch(sweep.RayState, "of", "sweep state")
    _patch(sweep, "_points", "points")
    for name in BEAM_MODELS.types:
        _patch(BEAM_MODELS[name], "sweep_returns", "returns")
    # the scene cast: whatever casts a moving sweep's rays (cast_moving's caster), less the stages inside it
    import simlidar.simulate.simulator as simulator

    _patch(simulator, "cast_moving", "scene scan")


def _restore() -> None:
    while _PATCHED:
        obj, name, raw = _PATCHED.pop()
        setattr(obj, name, raw)


STAGES = ("scene: rays posed", "scene: cast", "scene: tables", "planning", "labels", "people cast", "sweep state",
          "returns", "points", "512 fill")


def _shards(frames: int, yaw_rate_deg_s: float = 0.0, cases: str = "ready,drive-by"):
    # lazy: loads when the command runs
    import yaml
    from dataclasses import replace

    from simlidar.bench.pipeline import _spec
    from simlidar.generate.config import load_generation_config

    ready = _spec("os1-128", 2048, 1, frames, 1)
    ready = replace(ready, simulation=ready.simulation.model_copy(update={"scope": "people"}))
    import simlidar

    raw = yaml.safe_load((Path(simlidar.__file__).resolve().parents[1] / "configs" / "drive-by.yaml").read_text())
    raw["duration_s"] = frames / 10.0
    turn = ""
    if yaw_rate_deg_s:
        raw["sensors"][0]["platform"]["yaw_rate_deg_s"] = yaw_rate_deg_s
        turn = f", turning {yaw_rate_deg_s:g} deg/s"
    drive = load_generation_config(raw, source="drive-by").shards[0]
    shards = {"ready": ("LiDARCap-ready (os1-128 2048, patio, 1 person, scope people)", (ready, True)),
              "drive-by": (f"drive-by (configs/drive-by.yaml: hdl-64e 1024, street, 10 m/s{turn}, 2 people, scope all)",
                           (drive, False))}
    return dict(shards[c.strip()] for c in cases.split(","))


def _pass(spec, built, lidarcap: bool, rng) -> tuple[float, int]:
    # lazy: loads when the command runs
    from simlidar.formats.lidarcap import fix_points_num
    from simlidar.generate.shard import iter_frames

    fill = _timed("512 fill", fix_points_num)
    t, n = time.perf_counter(), 0
    for _, _, pts, _ in iter_frames(spec, built):
        n += 1
        if lidarcap:
            sel = pts["instance"] == 1
            if sel.any():
                fill(pts.xyz[sel].astype(np.float64), rng)
    return time.perf_counter() - t, n


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m simlidar.bench.stages", description=__doc__.split("\n")[0])
    p.add_argument("--frames", type=int, default=40, help="frames per pass (default 40)")
    p.add_argument("--repeats", type=int, default=3, help="timed passes per shard, the median reported (default 3)")
    p.add_argument("--yaw-rate", type=float, default=0.0, help="the drive-by's car turning at this rate, deg/s (default 0: straight)")
    p.add_argument("--cases", default="ready,drive-by", help="which frames to time: ready, drive-by (default both)")
    args = p.parse_args(argv)
    # lazy: loads when the command runs
    import torch

    from simlidar.parallel import set_threads

    torch_threads = torch.get_num_threads()
    torch.set_num_threads(1)
    set_threads(1)
    _instrument()
    try:
        _report(args)
    finally:
        _restore()
        set_threads(None)
        torch.set_num_threads(torch_threads)
    return 0


def _report(args: argparse.Namespace) -> None:
    # lazy: loads when the command runs
    from simlidar.generate.shard import build_shard

    rng = np.random.default_rng(0)
    for title, (spec, lidarcap) in _shards(args.frames, args.yaw_rate, args.cases).items():
        built = build_shard(spec)
        _pass(spec, built, lidarcap, rng)  # warm-up: compiled kernels load, Mitsuba builds its scene
        runs = []
        for _ in range(args.repeats):
            _TOTALS.clear()
            wall, n = _pass(spec, built, lidarcap, rng)
            stages = dict(_TOTALS)
            scan = stages.pop("scene scan", 0.0)
            stages["scene: cast"] = max(0.0, scan - stages.get("scene: rays posed", 0.0) - stages.get("scene: tables", 0.0))
            runs.append((wall / n, {k: v / n for k, v in stages.items()}))
        frame = float(np.median([r[0] for r in runs]))
        per = {k: float(np.median([r[1].get(k, 0.0) for r in runs])) for k in STAGES}
        per["other"] = max(0.0, frame - sum(per.values()))
        print(f"{title}: {frame * 1e3:.2f} ms per frame ({1.0 / frame:.1f} frames/s, one thread, median of "
              f"{args.repeats} x {args.frames} frames)")
        for k, v in per.items():
            if v > 0:
                print(f"  {k:<18} {v * 1e3:7.2f} ms {100 * v / frame:5.1f} %")


if __name__ == "__main__":
    with contextlib.suppress(BrokenPipeError):
        raise SystemExit(main())
