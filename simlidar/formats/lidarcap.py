"""LiDARCap training files (``lidarcap_train.hdf5`` / ``lidarcap_test.hdf5``), official keys:

    pose (N,72)  shape (N,10)  trans (N,3)  point_clouds (N,512,3)  points_num (N,)  full_joints (N,24,3)

all float64 as in the official files, in the LiDAR's (sensor) frame: the root orientation and
translation are converted into the sensor frame as DESIGN.md §3 says, and the points are the
person's returns in the sensor frame. One person per frame; consecutive frames of one person
with at least ``min_points`` points form one sequence (attribute ``sequence_starts``). Points are
fixed to 512 as the official preprocessing does: fewer are repeated whole and topped up from the
start, more are sampled (here without replacement, seeded). ``full_joints`` follow the attribute
``full_joints_convention``: ``official`` = SMPL joints with beta = 0 and no translation (as the
official files), ``posed`` = the person's betas plus ``trans`` (sensor frame).

The split puts no motion clip and no body in both files: a person-sequence goes to test when its
motion is a test motion and its body a test body, to train when neither is, and is left out
otherwise; ``lidarcap_split.json`` lists where every sequence went.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import h5py
import numpy as np
import torch

from simlidar.atomic import atomic_path, write_text_atomic
from simlidar.formats.sequence import SequenceFile

NUM_POINTS = 512
KEYS = {"pose": (72,), "shape": (10,), "trans": (3,), "point_clouds": (NUM_POINTS, 3), "points_num": (), "full_joints": (24, 3)}


def fix_points_num(points: np.ndarray, rng: np.random.Generator, num: int = NUM_POINTS) -> np.ndarray:
    """(n,3) -> (num,3): NaNs removed; fewer than ``num`` repeated whole then topped up from the
    start, more sampled without replacement."""
    points = points[~np.isnan(points).any(axis=1)]
    n = len(points)
    if n == 0:
        raise ValueError("no points to fix")
    if n < num:
        reps = np.tile(points, (num // n, 1))
        return np.concatenate([reps, reps[: num % n]], axis=0)
    return points[np.sort(rng.choice(n, num, replace=False))]


def _pick(keys: list[str], fraction: float) -> set[str]:
    """A deterministic ~fraction of ``keys`` (by hash), at least one and not all when possible."""
    if len(keys) < 2 or fraction <= 0:
        return set()
    ranked = sorted(keys, key=lambda k: hashlib.sha256(k.encode()).hexdigest())
    n = min(len(keys) - 1, max(1, int(round(fraction * len(keys)))))
    return set(ranked[:n])


class _Appender:
    def __init__(self, f: h5py.File):
        self.ds = {k: f.create_dataset(k, shape=(0, *s), maxshape=(None, *s), dtype="float64" if k != "points_num" else "int64",
                                       chunks=(64, *s), track_times=False) for k, s in KEYS.items()}
        self.n = 0
        self.starts: list[int] = []

    def add(self, arrays: dict[str, np.ndarray]) -> None:
        m = len(arrays["pose"])
        self.starts.append(self.n)
        for k, ds in self.ds.items():
            ds.resize((self.n + m, *ds.shape[1:]))
            ds[self.n:] = arrays[k]
        self.n += m


def export_lidarcap(out_dir: str | Path, manifest: dict, body_model: str = "open", test_fraction: float = 0.25,
                    full_joints: str = "official", min_points: int = 1, seed: int = 0) -> dict:
    """Write ``lidarcap_{train,test}.hdf5`` and ``lidarcap_split.json`` into ``out_dir`` from the
    finished shards listed in ``manifest``. Returns the split summary."""
    from simlidar.body import load_body

    out = Path(out_dir)
    body = load_body(body_model, dtype=torch.float64)
    # every (file, person) with its motion clip and body
    items = []
    rates = set()
    for e in manifest["shards"]:
        with SequenceFile(out / e["file"]) as seq:
            people = json.loads(seq.attrs["people"])
            times = seq.f["frames/time_s"][()]
            rates.add(round(1.0 / float(np.median(np.diff(times))), 6) if len(times) > 1 else 10.0)
        for k, p in enumerate(people):
            items.append((e["file"], k, json.dumps(p["motion"], sort_keys=True), str(p["body"])))
    test_m = _pick(sorted({i[2] for i in items}), test_fraction)
    test_b = _pick(sorted({i[3] for i in items}), test_fraction)
    fps = min(rates) if rates else 10.0  # one rate per file; mixed-rate datasets record the lowest
    rng = np.random.default_rng([seed, 0x11DA])
    split_log = []
    with atomic_path(out / "lidarcap_train.hdf5") as tmp_tr, atomic_path(out / "lidarcap_test.hdf5") as tmp_te:
        with h5py.File(tmp_tr, "w", libver=("earliest", "v110")) as ftr, h5py.File(tmp_te, "w", libver=("earliest", "v110")) as fte:
            app = {"train": _Appender(ftr), "test": _Appender(fte)}
            for file, k, mkey, bkey in items:
                split = ("test" if bkey in test_b else None) if mkey in test_m else ("train" if bkey not in test_b else None)
                if split is None:
                    split_log.append({"file": file, "person": k + 1, "split": "unused", "reason": "motion and body in different splits"})
                    continue
                for arrays, (a, b) in _person_sequences(out / file, k, body, full_joints, min_points, rng):
                    split_log.append({"file": file, "person": k + 1, "frames": [a, b], "split": split,
                                      "start": app[split].n, "length": b - a})
                    app[split].add(arrays)
            for f, name in ((ftr, "train"), (fte, "test")):
                f.attrs["sequence_starts"] = np.asarray(app[name].starts, dtype=np.int64)
                f.attrs["full_joints_convention"] = full_joints
                f.attrs["frame"] = "LiDAR (sensor) frame: x forward, y left, z up, metres"
                f.attrs["body_model"] = body_model
                f.attrs["fps"] = fps
                f.attrs["num_points_fix"] = "fewer: repeat whole + top up from start; more: sample without replacement"
            counts = {n: a.n for n, a in app.items()}
    summary = {"train_frames": counts["train"], "test_frames": counts["test"], "test_motions": sorted(test_m),
               "test_bodies": sorted(test_b), "full_joints_convention": full_joints, "sequences": split_log}
    if not test_m or not test_b:
        summary["note"] = "fewer than two motions or two bodies: no disjoint split possible, everything went to train"
    write_text_atomic(out / "lidarcap_split.json", json.dumps(summary, indent=1, sort_keys=True) + "\n")
    return summary


def _person_sequences(path: Path, k: int, body, full_joints: str, min_points: int, rng: np.random.Generator):
    """Yield (arrays for the official keys, (first, end) frame) for each run of frames in which
    person ``k`` (0-based) has at least ``min_points`` points."""
    with SequenceFile(path) as seq:
        npts = seq.people("num_points")[:, k]
        ok = npts >= max(1, min_points)
        if not ok.any():
            return
        edges = np.flatnonzero(np.diff(np.concatenate([[0], ok.astype(np.int8), [0]])))
        betas = seq.people("betas")[k]
        pose_s = seq.people("pose_sensor")[:, k]
        trans_s = seq.people("trans_sensor")[:, k]
        inst = seq.f["points/instance"]
        xyz_ds = [seq.f["points/x"], seq.f["points/y"], seq.f["points/z"]]
        for a, b in zip(edges[::2], edges[1::2]):
            clouds = np.empty((b - a, NUM_POINTS, 3))
            num = np.empty(b - a, dtype=np.int64)
            for f in range(a, b):
                lo, hi = int(seq.offsets[f]), int(seq.offsets[f + 1])
                sel = inst[lo:hi] == k + 1
                pts = np.stack([d[lo:hi][sel] for d in xyz_ds], axis=1).astype(np.float64)
                clouds[f - a] = fix_points_num(pts, rng)
                num[f - a] = min(NUM_POINTS, len(pts))
            with torch.no_grad():
                if full_joints == "official":
                    joints = body(pose_s[a:b]).joints.numpy()
                else:
                    joints = body(pose_s[a:b], np.broadcast_to(betas, (b - a, len(betas))), trans_s[a:b]).joints.numpy()
            shape = np.zeros((b - a, 10))
            shape[:, : min(10, len(betas))] = betas[:10]
            yield {"pose": pose_s[a:b], "shape": shape, "trans": trans_s[a:b], "point_clouds": clouds,
                   "points_num": num, "full_joints": joints}, (int(a), int(b))
