"""``lidarcap predict``: poses for every frame of a sequence file, written to an .npz.

Output keys: ``pose`` (N, 72) axis-angle in the sensor frame (root first; absent for P++/GRU),
``rotmats`` (N, 24, 3, 3), ``joints`` (N, 24, 3) stage-1 joints about the points' centroid,
``centroid`` (N, 3) sensor frame, ``pelvis`` (N, 3) sensor frame (with the translation head),
``seq_id`` (N,). Metres, radians.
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


def points_from_sequence(path: str | Path, person: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Per-frame person points (N, 512, 3) and sequence ids (N,) from a simlidar sequence file.

    Placeholder until docs/FORMAT.md fixes the sequence schema (CSR points with per-point
    instance labels): it will select the points of instance ``person`` per frame, drop NaNs, and
    fix each frame to 512 points (repeat when fewer, sample when more). Until then only
    LiDARCap-format files are accepted (``read_input_points``).
    """
    raise fail(str(path), None, f"a LiDARCap-format HDF5 (simlidar sequence files, person {person}, are not readable yet)")


def read_input_points(path: str | Path, person: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Points (N, 512, 3) and seq ids (N,) of a LiDARCap-format file, else of a simlidar sequence."""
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
        return np.asarray(f["point_clouds"][:], dtype=np.float64), labels.seq_ids


def predict_file(model: LiDARCap, input_path: str | Path, out_path: str | Path, person: int = 1, batch_size: int = 8, device: str = "cpu") -> Path:
    points, seq_ids = read_input_points(input_path, person)
    pred = predict_frames(model, points, seq_ids, batch_size, device)
    arrays = {"joints": pred.joints, "centroid": pred.centroid, "seq_id": seq_ids}
    if pred.rotmats is not None:
        arrays.update(pose=pred.pose(), rotmats=pred.rotmats)
    if pred.pelvis is not None:
        arrays["pelvis"] = pred.pelvis
    out_path = Path(out_path)
    with atomic_path(out_path, suffix=".npz") as tmp:
        with open(tmp, "wb") as f:
            np.savez(f, **arrays)
    return out_path
