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
from simlidar.body import load_body
from simlidar.errors import fail
from simlidar.formats.lidarcap import fix_points_num
from simlidar.formats.sequence import SequenceFile
from simlidar.realscan import read_frames
from simlidar.errors import SimlidarError
from simlidar.formats.locate import file_kind
from simlidar.realscan.kitti import is_kitti_path
from simlidar.sensor import load_sensor
from lidarcap.data import REQUIRED_KEYS, read_labels
from lidarcap.inference import predict_frames
from lidarcap.model import LiDARCap
from lidarcap.real import crop_track, crown_offset_m, is_recording, person_crops, predict_tracks, read_crop_file, track_people


def points_from_sequence(path: str | Path, person: int = 1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-frame person points (N, 512, 3), sequence ids (N,) and frame indices (N,) from a
    simlidar sequence file (docs/FORMAT.md): the points of instance ``person`` in each frame that
    has any, fixed to 512 as the LiDARCap export does; a frame without points ends a sequence."""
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


HDF5_SUFFIXES = (".h5", ".hdf5")


def is_simlidar_input(path: str | Path) -> bool:
    """True for the simulator's own inputs (a LiDARCap-format HDF5 or a sequence file); False for
    a real scan (``lidarcap.real``)."""
    path = Path(path)
    if path.suffix.lower() not in HDF5_SUFFIXES or not path.is_file():
        return False
    try:
        file_kind(path)
    except SimlidarError:  # another HDF5 (a point file) or none
        return False
    return True


def real_tracks(input_path: str | Path, boxes: str | None, topic: str | None, sensor: str | None, margin_m: float = 0.2,
                min_points: int = 1) -> tuple[list, list, list[str]]:
    """(frames, tracks, lines about boxes left out) of a real scan with boxes (any layout of
    ``simlidar.realscan.read_frames``), or of a ready crop (a point file without --boxes)."""
    path = Path(input_path)
    kitti = is_kitti_path(path)
    if boxes is None and not kitti and not is_recording(path) and path.is_file():
        frame = read_crop_file(path)
        return [frame], [crop_track(frame)], []
    if boxes is None and not kitti:
        raise fail(str(path), "--boxes", "a box file (JSON/CSV, or an mmdetection3d info .pkl) for the people in this scan")
    frames = read_frames(path, boxes=boxes, topic=topic)
    spec = sensor or frames[0].sensor
    per_frame, skipped = person_crops(frames, sensor=load_sensor(spec) if spec else None, margin_m=margin_m, min_points=min_points)
    tracks = track_people(per_frame, is_recording(path))
    if not tracks:
        raise fail(str(path), "boxes", f"at least one person box with {min_points}+ points (none in {len(frames)} frame(s))"
                   + (f"; {skipped[0]}" if skipped else ""))  # fmt: skip
    return frames, tracks, skipped


def predict_real(model: LiDARCap, body_name: str, convention: str, input_path: str | Path, out_path: str | Path,
                 boxes: str | None = None, topic: str | None = None, sensor: str | None = None, batch_size: int = 8,
                 device: str = "cpu") -> tuple[Path, list, list, list[str]]:
    """``lidarcap predict`` on a real scan (``lidarcap.real``): writes ``out_path`` (.npz) with one
    row per predicted person-frame: ``frame_id`` (str), ``box_index``, ``track``, ``track_frames``
    (frames the track holds), ``repeated`` (the window repeated frames), ``joints`` (24, 3) and
    ``pelvis`` (3,) sensor frame m, ``facing_rad``, ``height_m``, ``box_centre`` (3,), ``box_yaw_rad``,
    ``box_height_m`` and ``pose`` (72,) when the model predicts rotations. Returns (path, frames,
    predictions, lines about boxes left out)."""
    frames, tracks, skipped = real_tracks(input_path, boxes, topic, sensor)
    preds = predict_tracks(model, tracks, crown_offset_m(load_body(body_name), convention), batch_size, device)
    rows = [(k, i, p) for k, p in enumerate(preds) for i in range(len(p.track.crops))]
    crops = [p.track.crops[i] for _, i, p in rows]
    arrays = {
        "frame_id": np.array([c.frame_id for c in crops]), "box_index": np.array([c.box_index for c in crops], dtype=np.int64),
        "track": np.array([k for k, _, _ in rows], dtype=np.int64),
        "track_frames": np.array([len(p.track.crops) for _, _, p in rows], dtype=np.int64),
        "repeated": np.array([p.repeated for _, _, p in rows]), "joints": np.stack([p.joints[i] for _, i, p in rows]),
        "pelvis": np.stack([p.pelvis[i] for _, i, p in rows]), "facing_rad": np.array([p.facing_rad[i] for _, i, p in rows]),
        "height_m": np.array([p.height_m[i] for _, i, p in rows]), "box_centre": np.array([c.box.centre for c in crops], dtype=np.float64),
        "box_yaw_rad": np.array([c.box.yaw for c in crops]), "box_height_m": np.array([c.box.size[2] for c in crops], dtype=np.float64),
    }  # fmt: skip
    if preds[0].pose is not None:
        arrays["pose"] = np.stack([p.pose[i] for _, i, p in rows])
    out_path = Path(out_path)
    with atomic_path(out_path, suffix=".npz") as tmp:
        with open(tmp, "wb") as f:
            np.savez(f, **arrays)
    return out_path, frames, preds, skipped
