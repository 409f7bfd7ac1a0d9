"""``lidarcap stress``: matched simulated test sets per sensor and distance, cached, scored."""

import csv
import json

import numpy as np
import pytest

from simlidar.errors import SimlidarError
from simlidar.formats.sequence import SequenceFile
from lidarcap.checkpoint import save_checkpoint
from lidarcap.cli import main
from lidarcap.inference import mean_rotations
from lidarcap.model import LiDARCap, ModelConfig
from lidarcap.stress import parse_distances, travelling_motions


def test_distance_lists():
    assert parse_distances("12:28:4") == [12.0, 16.0, 20.0, 24.0, 28.0]
    assert parse_distances("12,20.5") == [12.0, 20.5]
    for bad in ("12:28:0", "28:12:4", "a,b", "0.5"):
        with pytest.raises(SimlidarError, match="--distances"):
            parse_distances(bad)


def test_travelling_motions_are_the_ones_that_cover_ground():
    assert travelling_motions(["walking", "waving", "running", "boxing"], 3.2) == {"walking", "running"}


@pytest.mark.slow
def test_stress_sets_are_matched_cached_and_scored(tmp_path, capsys):
    config = ModelConfig(width=0.1)
    ckpt = tmp_path / "ckpt.pt"
    save_checkpoint(ckpt, {"config": config.to_dict(), "model": LiDARCap(config).state_dict(), "epoch": 0,
                           "mean_rotmats": mean_rotations(np.zeros((1, 72)))})  # fmt: skip
    out = tmp_path / "stress"
    args = ["stress", "--ckpt", str(ckpt), "--sensors", "vlp-16,os1-64", "--distances", "12:20:8",
            "--motions", "walking,waving", "--frames", "16", "--bodies", "1", "--out", str(out)]  # fmt: skip
    assert main(args) == 0
    rows = list(csv.DictReader((out / "stress.csv").open()))
    assert [(r["sensor"], float(r["distance_m"])) for r in rows] == [("vlp-16", 12), ("vlp-16", 20), ("os1-64", 12), ("os1-64", 20)]
    pts = {(r["sensor"], float(r["distance_m"])): float(r["points_mean"]) for r in rows}
    for s in ("vlp-16", "os1-64"):  # the person's apparent area falls as 1/d^2
        assert pts[(s, 20)] < 0.7 * pts[(s, 12)]
    assert pts[("os1-64", 12)] > 2 * pts[("vlp-16", 12)]  # 64 beams over 33 deg vs 16 over 30 deg
    for r in rows:
        assert int(r["frames"]) == 32 and 0 <= float(r["pck_0.5"]) <= 1 and float(r["mpjpe_mm"]) > 0
    assert len(list(out.glob("stress_*.png"))) == 6

    # matched: every setting holds the same people (motion seed, azimuth, facing, reflectivity)
    def people(folder):
        files = sorted(folder.glob("sequences/*.h5"))
        out = []
        for f in files:
            with SequenceFile(f) as seq:
                p = json.loads(seq.attrs["people"])[0]
                pl = {k: v for k, v in p["placement"].items() if k not in ("distance", "from", "to")}
                out.append((p["motion"]["name"], p["body"], p["motion_seed"], p["reflectivity"], json.dumps(pl, sort_keys=True)))
        return out

    groups = sorted(d for d in (out / "sets").iterdir() if d.is_dir())
    assert len(groups) == 8  # 2 sensors x 2 distances x (still, moving)
    still = [people(g) for g in groups if "stress-still" in g.name]
    moving = [people(g) for g in groups if "stress-moving" in g.name]
    assert all(p == still[0] for p in still) and all(p == moving[0] for p in moving)
    assert still[0][0][0] == "waving" and moving[0][0][0] == "walking"

    # a rerun reuses the cached sets
    stamps = {p: p.stat().st_mtime_ns for p in (out / "sets").rglob("*.h5*")}
    capsys.readouterr()
    assert main(args) == 0
    assert {p: p.stat().st_mtime_ns for p in (out / "sets").rglob("*.h5*")} == stamps
    assert list(csv.DictReader((out / "stress.csv").open())) == rows
    assert "vlp-16" in capsys.readouterr().out
