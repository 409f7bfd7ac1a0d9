"""``lidarcap predict``: poses for every frame of a sequence file, written to an .npz.

Output keys: ``pose`` (N, 72) axis-angle in the sensor frame (root first; absent for P++/GRU),
``rotmats`` (N, 24, 3, 3), ``joints`` (N, 24, 3) stage-1 joints about the points' centroid,
``centroid`` (N, 3) sensor frame, ``pelvis`` (N, 3) sensor frame (with the translation head),
``seq_id`` (N,), ``frame`` (N,) the input frame each row belongs to (a simlidar sequence's frames
without points on the person are skipped). Metres, radians.
"""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np

from simlidar.atomic import atomic_path
from simlidar.errors import fail
from lidarcap.data import REQUIRED_KEYS, read_labels
from lidarcap.inference import predict_frames
from lidarcap.model import LiDARCap


def points_from_sequence(path: str | Path, person: int = 1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-frame person points (N, 512, 3), sequence ids (N,) and frame indices (N,) from a
    simlidar sequence file (docs/FORMAT.md): the points of instance ``person`` in each frame that
    has any, fixed to 512 as the LiDARCap export does; a frame without points ends a sequence."""
    from simlidar.formats.lidarcap import fix_points_num
    from simlidar.formats.sequence import SequenceFile

    try:
        seq = SequenceFile(path)
    except (OSError, KeyError) as e:
        raise fail(str(path), None, f"a LiDARCap-format HDF5 or a simlidar sequence file ({e})") from None
    with seq:
        k_people = seq.f["people/betas"].shape[0]
        if not 1 <= person <= k_people:
            raise fail(str(path), "--person", f"a person in 1..{k_people}, got {person}")
        rng = np.random.default_rng(0)
        clouds, frames, ids = [], [], []
        sid = 0
        for f in range(len(seq)):
            pts = seq.frame(f, ["x", "y", "z", "instance"])
            sel = pts["instance"] == person
            if not sel.any():
                sid += 1 if frames and frames[-1] == f - 1 else 0
                continue
            xyz = np.stack([pts["x"][sel], pts["y"][sel], pts["z"][sel]], 1).astype(np.float64)
            clouds.append(fix_points_num(xyz, rng))
            frames.append(f)
            ids.append(sid)
    if not clouds:
        raise fail(str(path), f"person {person}", "at least one frame with points on the person")
    return np.stack(clouds), np.asarray(ids, dtype=np.int64), np.asarray(frames, dtype=np.int64)


def read_input_points(path: str | Path, person: int = 1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Points (N, 512, 3), seq ids (N,) and frame indices (N,) of a LiDARCap-format file, else of
    a simlidar sequence file."""
    path = Path(path)
    try:
        with h5py.File(path, "r") as f:
            lidarcap_format = all(k in f for k in REQUIRED_KEYS)
    except OSError as e:
        raise fail(str(path), None, f"a readable HDF5 file ({e})") from None
    if not lidarcap_format:
        return points_from_sequence(path, person)
    labels = read_labels(path)
    with h5py.File(path, "r") as f:
        return np.asarray(f["point_clouds"][:], dtype=np.float64), labels.seq_ids, np.arange(len(labels.seq_ids))


def predict_file(model: LiDARCap, input_path: str | Path, out_path: str | Path, person: int = 1, batch_size: int = 8, device: str = "cpu") -> Path:
    points, seq_ids, frames = read_input_points(input_path, person)
    pred = predict_frames(model, points, seq_ids, batch_size, device)
    arrays = {"joints": pred.joints, "centroid": pred.centroid, "seq_id": seq_ids, "frame": frames}
    if pred.rotmats is not None:
        arrays.update(pose=pred.pose(), rotmats=pred.rotmats)
    if pred.pelvis is not None:
        arrays["pelvis"] = pred.pelvis
    out_path = Path(out_path)
    with atomic_path(out_path, suffix=".npz") as tmp:
        with open(tmp, "wb") as f:
            np.savez(f, **arrays)
    return out_path
