"""Check a generated dataset: manifest, checksums, schema, shapes, NaNs, label ranges, every
camera image a sequence records (and the manifest's digest of them), and no temporary files
left by an interrupted write."""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np

from simlidar.atomic import leftover_temporaries
from simlidar.camera.sequence import camera_frames
from simlidar.formats.lidarcap import IMAGE_KEY as LIDARCAP_IMAGE_KEY, KEYS as LIDARCAP_KEYS
from simlidar.formats.sequence import PEOPLE_FIELDS
from simlidar.generate.engine import MANIFEST
from simlidar.generate.digest import camera_digest, sha256_file
from simlidar.scene import CLASS_NAMES
from simlidar.point_fields import POINT_FIELDS
from simlidar.errors import SimlidarError
from simlidar.limits import parse_yaml, read_json


def validate_dataset(out_dir: str | Path) -> list[str]:
    """Return the list of problems found in ``out_dir`` (empty when the dataset is sound)."""
    out = Path(out_dir)
    problems: list[str] = []
    mpath = out / MANIFEST
    if not mpath.is_file():
        return [f"{mpath}: missing manifest"]
    try:
        manifest = read_json(mpath, "manifest")
    except SimlidarError as e:
        return [str(e)]
    for tmp in leftover_temporaries(out):
        problems.append(f"{tmp}: temporary file left by an interrupted write; re-run with --resume (it removes them)")
    if not manifest.get("complete"):
        problems.append(f"{mpath}: incomplete ({len(manifest.get('shards', []))}/{manifest.get('num_shards')} shards); run generate --resume")
    for e in manifest.get("shards", []):
        f = out / e["file"]
        if not f.is_file():
            problems.append(f"{f}: listed in the manifest but missing")
            continue
        if sha256_file(f) != e["sha256"]:
            problems.append(f"{f}: checksum differs from the manifest")
        problems += _check_sequence(f)
        problems += _check_cameras(out, f, e)
    for name in ("lidarcap_train.hdf5", "lidarcap_test.hdf5"):
        if (out / name).is_file():
            problems += _check_lidarcap(out / name)
    return problems


def _check_sequence(path: Path) -> list[str]:
    try:
        with h5py.File(path, "r") as f:
            return _check_open_sequence(path, f)
    except (OSError, KeyError, ValueError) as e:
        return [f"{path}: unreadable ({e})"]


def _check_open_sequence(path: Path, f: h5py.File) -> list[str]:
    p: list[str] = []
    for key in [f"points/{k}" for k in POINT_FIELDS] + ["frames/offsets", "frames/time_s", "frames/world_from_sensor", "people/betas"] + [f"people/{k}" for k in PEOPLE_FIELDS]:
        if key not in f:
            p.append(f"{path}: missing dataset {key}")
    if p:
        return p
    n_pts = len(f["points/x"])
    for k in POINT_FIELDS:
        if len(f[f"points/{k}"]) != n_pts:
            p.append(f"{path}: points/{k} has {len(f[f'points/{k}'])} rows, expected {n_pts}")
    off = f["frames/offsets"][()]
    n_frames = len(f["frames/time_s"])
    if len(off) != n_frames + 1 or off[0] != 0 or off[-1] != n_pts or np.any(np.diff(off) < 0):
        p.append(f"{path}: frames/offsets is not a CSR index of {n_frames} frames over {n_pts} points")
    k_people = f["people/betas"].shape[0]
    for k, (shape, _) in PEOPLE_FIELDS.items():
        if f[f"people/{k}"].shape != (n_frames, k_people, *shape):
            p.append(f"{path}: people/{k} has shape {f[f'people/{k}'].shape}, expected {(n_frames, k_people, *shape)}")
        elif np.issubdtype(f[f"people/{k}"].dtype, np.floating) and not np.all(np.isfinite(f[f"people/{k}"][()])):
            p.append(f"{path}: people/{k} holds NaN or inf")
    for k in ("x", "y", "z", "range", "intensity", "time"):
        if not np.all(np.isfinite(f[f"points/{k}"][()])):
            p.append(f"{path}: points/{k} holds NaN or inf")
    checks = {
        "label": (0, max(CLASS_NAMES)), "instance": (0, k_people), "body_part": (-1, 23),
        "ring": (0, _num_beams(f) - 1),
    }
    for k, (lo, hi) in checks.items():
        a = f[f"points/{k}"][()]
        if len(a) and (a.min() < lo or a.max() > hi):
            p.append(f"{path}: points/{k} outside [{lo}, {hi}]")
    inst, part, lab = f["points/instance"][()], f["points/body_part"][()], f["points/label"][()]
    if np.any((inst > 0) != (part >= 0)) or np.any((inst > 0) != (lab == 1)):
        p.append(f"{path}: person points and body-part/semantic labels disagree")
    # points per (frame, person) from the labels, in one bincount over frame * (K+1) + instance
    frame_of = np.repeat(np.arange(n_frames), np.diff(off))
    counted = np.bincount(frame_of * (k_people + 1) + inst, minlength=n_frames * (k_people + 1))
    counted = counted.reshape(n_frames, k_people + 1)[:, 1:]
    if not np.array_equal(counted, f["people/num_points"][()]):
        p.append(f"{path}: people/num_points disagrees with the per-point instance labels")
    return p


def _check_cameras(out: Path, path: Path, entry: dict) -> list[str]:
    """Every image a sequence's cameras record exists; the frames' arrays agree; the manifest's
    cameras are the sequence's and their files match its digests."""
    try:
        streams = camera_frames(path)
        with h5py.File(path, "r") as f:
            n_frames = len(f["frames/time_s"])
    except (OSError, KeyError, ValueError) as e:
        return [f"{path}: cameras unreadable ({e})"]
    p: list[str] = []
    for cam in streams:
        n = len(cam.time_s)
        if cam.lidar_frame.shape != (n,) or cam.world_from_camera.shape != (n, 4, 4):
            p.append(f"{path}: cameras/{cam.name}: lidar_frame or world_from_camera does not have {n} frames")
        elif not (np.all(np.isfinite(cam.time_s)) and np.all(np.isfinite(cam.world_from_camera))):
            p.append(f"{path}: cameras/{cam.name}: time_s or world_from_camera holds NaN or inf")
        elif n and (cam.lidar_frame.min() < 0 or cam.lidar_frame.max() >= n_frames):
            p.append(f"{path}: cameras/{cam.name}: lidar_frame outside [0, {n_frames - 1}]")
        missing = [q for paths in cam.images.values() for q in paths if not q.is_file()]
        if missing:
            p.append(f"{missing[0]}: recorded by {path.name} (camera {cam.name}) but missing"
                     + (f" (and {len(missing) - 1} more)" if len(missing) > 1 else ""))
    listed = {c["name"]: c for c in entry.get("cameras", [])}
    if sorted(listed) != sorted(c.name for c in streams):
        p.append(f"{path}: cameras {sorted(c.name for c in streams)} but the manifest lists {sorted(listed)}")
    for name, c in listed.items():
        try:
            same = camera_digest(out / c["folder"], int(c["frames"])) == c["sha256"]
        except (OSError, KeyError, ValueError):
            same = False
        if not same and not any(q.startswith(f"{path}: cameras") or "but missing" in q for q in p):
            p.append(f"{out / c.get('folder', '?')}: camera images differ from the manifest's digest")
    return p


def _num_beams(f: h5py.File) -> int:
    """Beams of the sensor recorded in a sequence file's attributes (its resolved YAML)."""
    return len(parse_yaml(f.attrs["sensor"], f"{f.filename}: sensor")["elevation_deg"])


def _check_lidarcap(path: Path) -> list[str]:
    p: list[str] = []
    with h5py.File(path, "r") as f:
        missing = sorted(set(LIDARCAP_KEYS) - set(f.keys()))
        if missing:
            return [f"{path}: missing keys {missing}"]
        n = f["pose"].shape[0]
        if n == 0 or n % 16:  # the official loader cuts windows of 16 blindly; its eval needs N = 16 k > 0
            p.append(f"{path}: {n} frames, expected a non-zero multiple of 16 (every sequence padded)")
        starts = np.asarray(f.attrs.get("sequence_starts", []), dtype=np.int64)
        if len(starts) and np.any(np.diff(np.concatenate([starts, [n]])) % 16):
            p.append(f"{path}: a sequence whose padded length is not a multiple of 16 (a window would cross it)")
        for k, shape in LIDARCAP_KEYS.items():
            if f[k].shape != (n, *shape):
                p.append(f"{path}: {k} has shape {f[k].shape}, expected {(n, *shape)}")
            elif not np.all(np.isfinite(f[k][()])):
                p.append(f"{path}: {k} holds NaN or inf")
        num = f["points_num"][()]
        if n and (num.min() < 1 or num.max() > 512):
            p.append(f"{path}: points_num outside [1, 512]")
        if LIDARCAP_IMAGE_KEY in f:  # ours: each frame's nearest camera image, relative to the file's folder
            names = [v.decode() if isinstance(v, bytes) else str(v) for v in f[LIDARCAP_IMAGE_KEY][()]]
            if len(names) != n:
                p.append(f"{path}: {LIDARCAP_IMAGE_KEY} has {len(names)} rows, expected {n}")
            gone = sorted({q for q in names if q and not (path.parent / q).is_file()})
            if gone:
                p.append(f"{path}: {LIDARCAP_IMAGE_KEY} names {len(gone)} missing image(s), e.g. {gone[0]}")
    return p
