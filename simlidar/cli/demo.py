"""``simlidar demo``: the open body walking 12 -> 28 m from the lidarhuman26m sensor in the patio.

Two motions (walking, jogging) x two bodies (the mean shape and one drawn), so the LiDARCap export
has a real test split: one motion with one body for training, the other motion with the other
body for testing (the two mixed pairs are simulated too, but the disjoint split cannot use them).
``simlidar demo && lidarcap train --data demo_out --out run --epochs 1 && lidarcap eval --ckpt
run/last.pt --data demo_out`` is the newcomer path.
"""

from __future__ import annotations

import argparse
import shutil
import time
from pathlib import Path

from simlidar.cli.generate import export, summarize
from simlidar.errors import fail

DEMO_CONFIG = {
    "name": "demo",
    "seed": 0,
    "duration_s": 10.0,
    "sensors": ["lidarhuman26m"],
    "scenes": ["patio"],
    "motions": [{"name": "walking", "speed": 1.6}, {"name": "running", "speed": 0.6}],
    "bodies": {"model": "open", "population": "mean", "count": 2},
    "placements": [{"type": "line", "from": 12.0, "to": 28.0, "azimuth_deg": 0.0}],
    "simulation": {"store": "all"},
}


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("demo", help="the first thing to run: a person walking 12 -> 28 m away in the patio")
    p.add_argument("--out", default="demo_out", help="output directory (default: demo_out)")
    p.add_argument("--resume", action="store_true", help="finish an interrupted demo")
    p.add_argument("--workers", type=int, default=2, help="worker processes (default 2)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    # lazy: loads when the command runs (--help imports only numpy)
    from simlidar.formats.sequence import SequenceFile
    from simlidar.generate.config import load_generation_config
    from simlidar.generate.engine import read_manifest, run_generation
    from simlidar.viz.preview import person_distance_m, write_preview

    out = Path(args.out)
    cfg = load_generation_config(DEMO_CONFIG, source="simlidar demo")
    old = read_manifest(out)
    if old is not None and not args.resume:
        if old.get("config", {}).get("name") != "demo":
            raise fail(str(out), None, "holds another dataset; choose another --out")
        shutil.rmtree(out / "sequences", ignore_errors=True)
        (out / "manifest.json").unlink()
    t = time.perf_counter()
    manifest = run_generation(cfg, out, workers=args.workers, resume=args.resume)
    print(summarize(manifest))
    print(export(cfg, out, manifest))
    seq_path = out / manifest["shards"][0]["file"]
    png = write_preview(seq_path, out / "preview.png")
    with SequenceFile(seq_path) as seq:
        n = seq.people("num_points")[:, 0]
        d = person_distance_m(seq, 0)
    print(f"person: {n.min()}-{n.max()} points (mean {n.mean():.0f}) at {d.min():.1f}-{d.max():.1f} m")
    files = [str(out / n) for n in ("lidarcap_train.hdf5", "lidarcap_test.hdf5") if (out / n).is_file()]
    print(f"wrote {len(manifest['shards'])} sequences under {out / 'sequences'}, {', '.join(files)}, {png} "
          f"in {time.perf_counter() - t:.1f} s")
    print(f"next: lidarcap train --data {out} --out run --epochs 1 && lidarcap eval --ckpt run/last.pt --data {out}")
    return 0
