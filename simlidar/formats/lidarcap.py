"""LiDARCap training files (``lidarcap_train.hdf5`` / ``lidarcap_test.hdf5``) that the official
LiDARCap code (jingyi-zhang/LiDARCap) reads as released. ``docs/LIDARCAP.md`` states the contract:

    pose (N,72)  shape (N,10)  trans (N,3)  point_clouds (N,512,3)  points_num (N,)
    full_joints (N,24,3)  boundary_label (N,512)                      all float64

plus our own ``is_padding`` (N,) uint8 and attributes (``sequence_starts``, ``fps``, ...), which
the official loader ignores. Frame: the LiDAR's (sensor) frame; root orientation and translation
converted into it as docs/CONVENTIONS.md says; points are the person's returns in that frame.

- Windows: the official loader cuts window i = frames 16i .. 16i+15 of the file blindly, so every
  person-sequence is padded to a multiple of 16 by repeating its last frame (as the official
  preprocessing does); padded frames have ``is_padding`` = 1 and ``sequence_starts`` counts them.
  Every written file holds a non-zero multiple of 16 frames; an empty split is not written.
- Points: the person's returns, NaNs removed, fixed to 512 exactly as the official preprocessing:
  n < 512 points are repeated in place (``np.repeat``: 0,0,..,1,1,..) 512 // n times and topped
  up with the first 512 % n rows of that; n >= 512 are drawn with replacement (seeded).
  ``points_num`` = min(512, n).
- ``boundary_label`` (read unconditionally by the official loader): per stored point, 1.0 where
  the point lies on the person, 0.0 where not. With the default exact crop every stored point is
  the person's; a realistic crop (``Crop``: a box around the tracked person, ground removed by a
  plane fit, attribute ``crop``) also keeps ground near the feet, mixed pixels and nearby objects.
- ``full_joints`` (attribute ``full_joints_convention``): ``official`` = SMPL's ``J_regressor``
  applied to the posed vertices with beta = 0 and no translation (what the official
  preprocessing, loss and metrics use); ``fk`` = the forward-kinematics skeleton, beta = 0, no
  translation; ``posed`` = the FK skeleton with the person's betas plus ``trans``.

- ``image_path`` (ours, not an official key; only when a sequence of the export has a camera,
  docs/GENERATE.md "Cameras"): per frame, variable-length UTF-8, the RGB image of the sequence's
  first camera whose mid-exposure time is nearest the frame's labels time (``people/time_s``),
  relative to the folder of the LiDARCap file (``cameras/<sequence>/<camera>/rgb/000003.png``);
  empty for a sequence without a camera. The official loader ignores it.

The split puts no motion clip and no body in both files: a person-sequence goes to test when its
motion is a test motion and its body a test body, to train when neither is, and is left out
otherwise; ``lidarcap_split.json`` lists where every sequence went.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np
import torch

from simlidar.atomic import write_text_atomic
from simlidar.body import load_body
from simlidar.camera.sequence import camera_frames
from simlidar.formats.hdf5_out import hdf5_atomic
from simlidar.formats.sequence import SequenceFile
from simlidar.limits import parse_json

NUM_POINTS = 512
WINDOW = 16  # the official loader's window length
KEYS = {"pose": (72,), "shape": (10,), "trans": (3,), "point_clouds": (NUM_POINTS, 3), "points_num": (),
        "full_joints": (24, 3), "boundary_label": (NUM_POINTS,)}  # fmt: skip
JOINT_CONVENTIONS = ("official", "fk", "posed")
IMAGE_KEY = "image_path"  # ours, not an official key: the nearest camera image of each frame


def fill_rows(n: int, rng: np.random.Generator, num: int = NUM_POINTS) -> np.ndarray:
    """Row indices (num,) of the official 512-point fill of n >= 1 points: n < num repeated in
    place (each row num // n times) and topped up with the first num % n rows of that; n >= num
    drawn with replacement from ``rng``."""
    if n < 1:
        raise ValueError("no points to fix")
    if n < num:
        rep = np.repeat(np.arange(n), num // n)
        return np.concatenate([rep, rep[: num % n]])
    return rng.integers(0, n, num)


def fix_points_num(points: np.ndarray, rng: np.random.Generator, num: int = NUM_POINTS) -> np.ndarray:
    """(n, 3) -> (num, 3) as the official preprocessing: NaN rows removed, then ``fill_rows``."""
    points = points[~np.isnan(points).any(axis=1)]
    return points[fill_rows(len(points), rng, num)]


def pad_to_window(arrays: dict[str, np.ndarray], window: int = WINDOW) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """Pad every per-frame array of one sequence to a multiple of ``window`` frames by repeating
    its last frame (the official preprocessing); returns (padded arrays, is_padding (N,) uint8)."""
    n = len(next(iter(arrays.values())))
    extra = -n % window
    take = np.concatenate([np.arange(n), np.full(extra, n - 1)])
    padding = np.zeros(n + extra, dtype=np.uint8)
    padding[n:] = 1
    return {k: v[take] for k, v in arrays.items()}, padding


def _pick(keys: list[str], fraction: float) -> set[str]:
    """A deterministic ~fraction of ``keys`` (by hash), at least one and not all when possible."""
    if len(keys) < 2 or fraction <= 0:
        return set()
    ranked = sorted(keys, key=lambda k: hashlib.sha256(k.encode()).hexdigest())
    n = min(len(keys) - 1, max(1, int(round(fraction * len(keys)))))
    return set(ranked[:n])


class _NoFrames(Exception):
    """A split received no frames (its temporary file is dropped)."""


class _Appender:
    """Streams padded person-sequences into one file's resizable datasets."""

    def __init__(self, f: h5py.File, images: bool = False):
        shapes = {**KEYS, "is_padding": ()}
        self.ds = {k: f.create_dataset(k, shape=(0, *s), maxshape=(None, *s), dtype="uint8" if k == "is_padding" else "float64",
                                       chunks=(64, *s), track_times=False) for k, s in shapes.items()}  # fmt: skip
        if images:  # ours: the nearest camera image of each frame (only when a sequence has a camera)
            self.ds[IMAGE_KEY] = f.create_dataset(IMAGE_KEY, shape=(0,), maxshape=(None,), dtype=h5py.string_dtype("utf-8"),
                                                  chunks=(64,), track_times=False)
        self.n = 0
        self.starts: list[int] = []

    def add(self, arrays: dict[str, np.ndarray]) -> int:
        """Append one sequence (padded here); returns its padded length."""
        padded, padding = pad_to_window(arrays)
        padded["is_padding"] = padding
        m = len(padding)
        self.starts.append(self.n)
        if IMAGE_KEY in self.ds and IMAGE_KEY not in padded:  # a sequence without a camera
            padded[IMAGE_KEY] = np.full(m, "", dtype=object)
        for k, ds in self.ds.items():
            ds.resize((self.n + m, *ds.shape[1:]))
            ds[self.n:] = padded[k]
        self.n += m
        return m


def export_lidarcap(out_dir: str | Path, manifest: dict, body_model: str = "open", test_fraction: float = 0.25,
                    full_joints: str = "official", min_points: int = 1, seed: int = 0, crop: Crop | Segmented | None = None) -> dict:
    """Write ``lidarcap_{train,test}.hdf5`` and ``lidarcap_split.json`` into ``out_dir`` from the
    finished shards listed in ``manifest``. A split without frames is not written (and a stale
    file of that name is removed). Returns the split summary."""
    if full_joints not in JOINT_CONVENTIONS:
        raise ValueError(f"full_joints must be one of {JOINT_CONVENTIONS}, got {full_joints!r}")
    out = Path(out_dir)
    body = load_body(body_model, dtype=torch.float64)
    # every (file, person) with its motion clip and body
    items = []
    rates = set()
    images = False
    for e in manifest["shards"]:
        with SequenceFile(out / e["file"]) as seq:
            images = images or "cameras" in seq.f
            people = parse_json(seq.attrs["people"], f"{seq.path}: people")
            times = seq.f["frames/time_s"][()]
            rates.add(round(1.0 / float(np.median(np.diff(times))), 6) if len(times) > 1 else 10.0)
        for k, p in enumerate(people):
            items.append((e["file"], k, json.dumps(p["motion"], sort_keys=True), str(p["body"])))
    test_m = _pick(sorted({i[2] for i in items}), test_fraction)
    test_b = _pick(sorted({i[3] for i in items}), test_fraction)
    fps = min(rates) if rates else 10.0  # one rate per file; mixed-rate datasets record the lowest
    rng = np.random.default_rng([seed, 0x11DA])
    split_log, plan = [], {"train": [], "test": []}
    for file, k, mkey, bkey in items:
        split = ("test" if bkey in test_b else None) if mkey in test_m else ("train" if bkey not in test_b else None)
        if split is None:
            split_log.append({"file": file, "person": k + 1, "split": "unused", "reason": "motion and body in different splits"})
        else:
            plan[split].append((file, k))
    counts = {}
    for name, people in plan.items():
        final = out / f"lidarcap_{name}.hdf5"
        try:
            with hdf5_atomic(final, libver=("earliest", "v110")) as f:
                app = _Appender(f, images)
                for file, k in people:
                    for arrays, (a, b) in _person_sequences(out / file, k, body, full_joints, min_points, rng, crop,
                                                            image_root=out if images else None):
                        start = app.n
                        length = app.add(arrays)
                        split_log.append({"file": file, "person": k + 1, "frames": [a, b], "split": name,
                                          "start": start, "length": length, "padding": length - (b - a)})  # fmt: skip
                counts[name] = app.n
                if app.n == 0:
                    raise _NoFrames  # never an empty file: the official loader and eval crash on one
                f.attrs["sequence_starts"] = np.asarray(app.starts, dtype=np.int64)
                f.attrs["full_joints_convention"] = full_joints
                f.attrs["frame"] = "LiDAR (sensor) frame: x forward, y left, z up, metres"
                f.attrs["body_model"] = body_model
                f.attrs["fps"] = fps
                f.attrs["window"] = WINDOW
                f.attrs["num_points_fix"] = "official: fewer repeated in place (np.repeat) and topped up from the start; more drawn with replacement"
                f.attrs["boundary_label"] = "1.0 where the stored point lies on the person, 0.0 where not"
                if crop is not None:  # exact crops keep the attributes (and bytes) of earlier exports
                    f.attrs["crop"] = json.dumps(crop.record())
                if images:
                    f.attrs[IMAGE_KEY] = ("ours, not an official LiDARCap key: per frame the RGB image of the sequence's first "
                                          "camera nearest in time to the frame's labels (people/time_s), relative to this "
                                          "file's folder; empty for a sequence without a camera")
        except _NoFrames:
            final.unlink(missing_ok=True)  # a stale file from an earlier export must not survive
    summary = {"train_frames": counts["train"], "test_frames": counts["test"], "test_motions": sorted(test_m),
               "test_bodies": sorted(test_b), "full_joints_convention": full_joints, "window": WINDOW,
               "files": [f"lidarcap_{n}.hdf5" for n in ("train", "test") if counts[n] > 0], "sequences": split_log}  # fmt: skip
    if test_fraction <= 0:
        summary["note"] = "test_fraction 0: everything went to train; no test file written"
    elif not test_m or not test_b:
        summary["note"] = "fewer than two motions or two bodies: no disjoint split possible, everything went to train; no test file written"
    elif counts["test"] == 0:
        summary["note"] = "the test split has no frames: no test file written"
    write_text_atomic(out / "lidarcap_split.json", json.dumps(summary, indent=1, sort_keys=True) + "\n")
    return summary


@dataclass(frozen=True)
class Segmented:
    """What a background-erasing segmentation keeps (LiDARHuman26M's "we preprocessed the data by
    erasing the background"): the person's points less its mixed returns, the beams whose energy
    came from the person and another surface within the range resolution and whose range lies
    between the two (field ``mixed``; a thin-ray dataset has none, and keeps every person point).
    A frame whose every point is mixed keeps them all."""

    def record(self) -> dict:
        return {"mode": "segmented"}


@dataclass(frozen=True)
class Crop:
    """A realistic crop, as a real capture pipeline cuts a person out of a sweep: every point
    inside a box around the tracked person (the joints' horizontal extent plus ``margin_m``, from
    ``margin_m`` below the lowest joint to ``margin_m`` above the highest, world frame), minus the
    ground: a plane z = a x + b y + c fitted by least squares to the box's points below the
    lowest joint, and every point within ``ground_threshold_m`` of it removed. Ground points near
    the feet beyond the threshold (range noise), mixed-pixel points and nearby objects survive,
    as they do in real crops; ``boundary_label`` says which points are the person's."""

    margin_m: float = 0.3
    ground_threshold_m: float = 0.1

    def record(self) -> dict:
        return {"mode": "realistic", "margin_m": self.margin_m, "ground_threshold_m": self.ground_threshold_m}

    def select(self, xyz_w: np.ndarray, joints_w: np.ndarray) -> np.ndarray:
        """Bool (P,) of the frame's points (world, metres) kept for a person with joints (24, 3)."""
        lo, hi = joints_w.min(0) - self.margin_m, joints_w.max(0) + self.margin_m
        box = np.all((xyz_w >= lo) & (xyz_w <= hi), axis=1)
        low = box & (xyz_w[:, 2] < joints_w[:, 2].min())
        if low.sum() < 3:
            return box
        a = np.c_[xyz_w[low, :2], np.ones(int(low.sum()))]
        coef, *_ = np.linalg.lstsq(a, xyz_w[low, 2], rcond=None)
        height = xyz_w[:, 2] - (xyz_w[:, :2] @ coef[:2] + coef[2])
        return box & (height > self.ground_threshold_m)


def _person_sequences(path: Path, k: int, body, full_joints: str, min_points: int, rng: np.random.Generator,
                      crop: Crop | Segmented | None = None, image_root: Path | None = None):
    """Yield (arrays for the official keys, (first, end) frame) for each run of frames in which
    person ``k`` (0-based) has at least ``min_points`` points. ``crop`` None keeps the person's
    points only (exact); ``Segmented`` those less the mixed returns; a ``Crop`` keeps what a real
    pipeline's crop keeps. With ``image_root``
    and a camera in the sequence, also ``image_path``: each frame's nearest RGB image, relative
    to ``image_root``."""
    streams = []
    if image_root is not None:
        streams = camera_frames(path)
    with SequenceFile(path) as seq:
        npts = seq.people("num_points")[:, k]
        ok = npts >= max(1, min_points)
        if not ok.any():
            return
        edges = np.flatnonzero(np.diff(np.concatenate([[0], ok.astype(np.int8), [0]])))
        betas = seq.people("betas")[k]
        pose_s = seq.people("pose_sensor")[:, k]
        trans_s = seq.people("trans_sensor")[:, k]
        joints_w = seq.people("joints_world")[:, k] if isinstance(crop, Crop) else None
        poses_w = seq.f["frames/world_from_sensor"] if isinstance(crop, Crop) else None
        inst = seq.f["points/instance"]
        mixed = seq.f["points/mixed"] if isinstance(crop, Segmented) and "points/mixed" in seq.f else None
        xyz_ds = [seq.f["points/x"], seq.f["points/y"], seq.f["points/z"]]
        for a, b in zip(edges[::2], edges[1::2]):
            clouds = np.empty((b - a, NUM_POINTS, 3))
            labels = np.empty((b - a, NUM_POINTS))
            num = np.empty(b - a, dtype=np.int64)
            for f in range(a, b):
                lo, hi = int(seq.offsets[f]), int(seq.offsets[f + 1])
                on_person = inst[lo:hi] == k + 1
                xyz = np.stack([d[lo:hi] for d in xyz_ds], axis=1).astype(np.float64)
                if crop is None:
                    sel = on_person
                elif isinstance(crop, Segmented):
                    sel = on_person if mixed is None else on_person & (mixed[lo:hi] == 0)
                    if not sel.any():
                        sel = on_person
                else:  # the crop does not know the labels: it may lose the soles of the feet, as real crops do
                    T = poses_w[f]
                    sel = crop.select(xyz @ T[:3, :3].T + T[:3, 3], joints_w[f].astype(np.float64))
                    if not sel.any():
                        sel = on_person
                keep = np.flatnonzero(sel)
                rows = keep[fill_rows(len(keep), rng)]
                clouds[f - a] = xyz[rows]
                labels[f - a] = on_person[rows]
                num[f - a] = min(NUM_POINTS, len(keep))
            with torch.no_grad():
                if full_joints == "official":
                    joints = body.regressed_joints(pose_s[a:b]).numpy()
                elif full_joints == "fk":
                    joints = body.posed_joints(pose_s[a:b]).numpy()
                else:
                    joints = body.posed_joints(pose_s[a:b], np.broadcast_to(betas, (b - a, len(betas))), trans_s[a:b]).numpy()
            shape = np.zeros((b - a, 10))
            shape[:, : min(10, len(betas))] = betas[:10]
            arrays = {"pose": pose_s[a:b], "shape": shape, "trans": trans_s[a:b], "point_clouds": clouds,
                      "points_num": num.astype(np.float64), "full_joints": joints, "boundary_label": labels}
            if streams:
                cam, times = streams[0], seq.people("time_s")[a:b, k]
                root = Path(image_root).resolve()
                arrays[IMAGE_KEY] = np.array([Path(os.path.relpath(cam.images["rgb"][cam.nearest(t)], root)).as_posix()
                                              for t in times], dtype=object)
            yield arrays, (int(a), int(b))
