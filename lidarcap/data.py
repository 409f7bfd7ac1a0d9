"""LiDARCap-format HDF5 files (docs/LIDARCAP.md, the file contract) as T = 16 frame windows for training and evaluation.

A file holds N frames: ``pose`` (N, 72) axis-angle, ``shape`` (N, 10), ``trans`` (N, 3),
``point_clouds`` (N, 512, 3) metres in the sensor frame, ``points_num`` (N,), ``full_joints``
(N, 24, 3); optionally ``seq_id`` (N,) int labelling each frame's sequence (frames of a sequence
consecutive; absent: simlidar's ``sequence_starts`` attribute, else one sequence), ``is_padding``
(N,) marking frames that only pad a sequence to a multiple of 16 (scored by no metric, as the
official evaluation trims predictions to the real frames) and a file attribute ``fps`` (default
10, LiDARHuman26M).

Centring: every frame's points are shifted by their own centroid (the mean of the 512 stored
points, repeats included), never by the ground-truth translation (the official loader subtracts
``trans``, which leaks the label at test time). Targets are in that centred frame's orientation:
joints of the SMPL layer with beta = 0 and no translation — by default SMPL's regressed joints
(``J_regressor`` x posed vertices, the official ``full_joints``), or the FK skeleton — which the
root alignment of the metrics makes independent of the offset.

Windows never cross a sequence boundary; training windows are non-overlapping (stride T, the
remainder of each sequence dropped, as the official loader does).

PointNet++'s sampling and grouping depend on the points only, so training windows can carry them
(``groups=True``: ``lidarcap.grouping`` indices per frame, computed once per window and kept,
int16, when the points are not augmented; computed on the augmented points every time when they are).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np
import torch
from torch.utils.data import Dataset

from simlidar.errors import fail
from simlidar.limits import check_dataset
from lidarcap.grouping import group_frames

SEQLEN = 16
DEFAULT_FPS = 10.0
JOINT_CONVENTIONS = ("regressed", "fk")
REQUIRED_KEYS = {
    "pose": (72,),
    "shape": (10,),
    "trans": (3,),
    "point_clouds": (512, 3),
    "points_num": (),
}


@dataclass
class FrameLabels:
    """The small per-frame arrays of a file (everything but the points), float64 / int64."""

    pose: np.ndarray  # (N, 72)
    shape: np.ndarray  # (N, 10)
    trans: np.ndarray  # (N, 3)
    points_num: np.ndarray  # (N,)
    seq_ids: np.ndarray  # (N,)
    full_joints: np.ndarray | None  # (N, 24, 3) as stored, if present
    fps: float
    is_padding: np.ndarray  # (N,) bool: frames that only pad a sequence (never scored)

    def __len__(self) -> int:
        return len(self.pose)


def read_labels(path: str | Path) -> FrameLabels:
    """Validate a LiDARCap-format file and read its per-frame labels (not the points)."""
    path = Path(path)
    if not path.is_file():
        raise fail(str(path), None, "a LiDARCap-format HDF5 file (not found)")
    try:
        f = h5py.File(path, "r")
    except OSError as e:
        raise fail(str(path), None, f"a readable HDF5 file ({e})") from None
    with f:
        n = None
        for key, tail in REQUIRED_KEYS.items():
            want = "(" + ", ".join([str(n or "N"), *map(str, tail)]) + ")"
            if key not in f:
                raise fail(str(path), key, f"a dataset of shape {want} (missing)")
            check_dataset(str(path), f[key])
            shp = f[key].shape
            if shp[1:] != tail or (n is not None and shp[0] != n):
                raise fail(str(path), key, f"shape {want}, got {shp}")
            n = shp[0]
        seq = _sequence_ids(f, n)
        if seq.shape != (n,):
            raise fail(str(path), "seq_id", f"shape ({n},), got {seq.shape}")
        full_joints = np.asarray(f["full_joints"][:], dtype=np.float64) if "full_joints" in f else None
        padding = np.asarray(f["is_padding"][:], dtype=bool) if "is_padding" in f else np.zeros(n, dtype=bool)
        if padding.shape != (n,):
            raise fail(str(path), "is_padding", f"shape ({n},), got {padding.shape}")
        labels = FrameLabels(
            pose=np.asarray(f["pose"][:], dtype=np.float64),
            shape=np.asarray(f["shape"][:], dtype=np.float64),
            trans=np.asarray(f["trans"][:], dtype=np.float64),
            points_num=np.asarray(f["points_num"][:], dtype=np.int64),
            seq_ids=seq,
            full_joints=full_joints,
            fps=float(f.attrs.get("fps", DEFAULT_FPS)),
            is_padding=padding,
        )
    if not np.isfinite(labels.pose).all():
        raise fail(str(path), "pose", "finite axis-angle values (found NaN or inf)")
    return labels


def _sequence_ids(f: h5py.File, n: int) -> np.ndarray:
    """Per-frame sequence ids: the ``seq_id`` dataset, else simlidar's ``sequence_starts``
    attribute (first row of each sequence; the official key set stays untouched), else one sequence."""
    if "seq_id" in f:
        return np.asarray(f["seq_id"][:], dtype=np.int64)
    starts = np.asarray(f.attrs.get("sequence_starts", [0]), dtype=np.int64)
    ids = np.zeros(n, dtype=np.int64)
    if n and len(starts) > 1:
        ids[starts[1:][starts[1:] < n]] = 1
        ids = np.cumsum(ids)
    return ids


def sequence_ranges(seq_ids: np.ndarray) -> list[tuple[int, int]]:
    """[start, stop) frame ranges of the runs of equal ``seq_ids``."""
    cuts = np.flatnonzero(np.diff(seq_ids) != 0) + 1
    edges = np.concatenate([[0], cuts, [len(seq_ids)]])
    return [(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:]) if b > a]


def training_windows(seq_ids: np.ndarray, seqlen: int = SEQLEN) -> np.ndarray:
    """Start frames of non-overlapping windows inside each sequence (remainders dropped)."""
    starts = [np.arange(a, b - seqlen + 1, seqlen) for a, b in sequence_ranges(seq_ids)]
    return np.concatenate(starts).astype(np.int64) if starts else np.zeros(0, dtype=np.int64)


def covering_windows(seq_ids: np.ndarray, seqlen: int = SEQLEN) -> np.ndarray:
    """(W, seqlen) frame indices whose windows cover every frame, never crossing a boundary.

    Windows start every ``seqlen`` frames; a sequence's last window ends on its last frame
    (overlapping the previous one); a sequence shorter than ``seqlen`` repeats its last frame.
    """
    out = []
    for a, b in sequence_ranges(seq_ids):
        starts = list(range(a, max(b - seqlen, a) + 1, seqlen))
        if starts[-1] + seqlen < b:
            starts.append(b - seqlen)
        out.append(np.minimum(np.asarray(starts)[:, None] + np.arange(seqlen), b - 1))
    return np.concatenate(out) if out else np.zeros((0, seqlen), dtype=np.int64)


def centre_points(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Shift each frame (..., N, 3) by its points' centroid; returns (centred float32, centroids (..., 3))."""
    centroid = points.mean(axis=-2)
    return (points - centroid[..., None, :]).astype(np.float32), centroid


def augment(points: torch.Tensor, points_num: torch.Tensor) -> torch.Tensor:
    """The official training augmentation of one window (T, N, 3), with torch's RNG.

    Scale the window by U(0.9, 1.1); drop a random fraction min(u (1 - 50 / min points_num), 0.5)
    of the points (replaced by the window's first point, as the official loader does); add
    Gaussian jitter of sigma 0.01 m clipped to +-0.05 m. Targets are left unchanged, as there.
    """
    out = points * torch.empty(()).uniform_(0.9, 1.1)
    low = float(points_num.min().clamp(min=1))
    ratio = min(max(float(torch.rand(())) * (1.0 - 50.0 / low), 0.0), 0.5)
    drop = torch.rand(points.shape[:2]) <= ratio
    out = torch.where(drop[..., None], out[0, 0], out)
    return out + (0.01 * torch.randn_like(out)).clamp(-0.05, 0.05)


def joints_of(body: torch.nn.Module, rotations, convention: str = "regressed") -> torch.Tensor:
    """Joints (B, 24, 3) of the body with beta = 0 and no translation: ``regressed`` = SMPL's
    ``J_regressor`` x posed vertices (the official convention), ``fk`` = the skeleton."""
    if convention == "regressed":
        return body.regressed_joints(rotations)
    if convention == "fk":
        return body.posed_joints(rotations)
    raise ValueError(f"joints convention must be one of {JOINT_CONVENTIONS}, got {convention!r}")


def body_targets(body: torch.nn.Module, pose: np.ndarray, shape: np.ndarray, trans: np.ndarray,
                 convention: str = "regressed", chunk: int = 2048):
    """Joints (N, 24, 3) of the body with beta = 0 and no translation (``joints_of``), and the true
    pelvis (N, 3) (FK joint 0 with the frame's betas plus translation), float32, from per-frame labels."""
    joints, pelvis = [], []
    with torch.no_grad():
        for i in range(0, len(pose), chunk):
            p = torch.as_tensor(pose[i : i + chunk], dtype=body.dtype)
            joints.append(joints_of(body, p, convention).cpu().numpy())
            j0 = body.rest_joints(torch.as_tensor(shape[i : i + chunk], dtype=body.dtype))[:, 0].cpu().numpy()
            pelvis.append(j0 + trans[i : i + chunk])
    if not joints:
        return np.zeros((0, 24, 3), np.float32), np.zeros((0, 3), np.float32)
    return np.concatenate(joints).astype(np.float32), np.concatenate(pelvis).astype(np.float32)


class LiDARCapWindows(Dataset):
    """Windows of ``seqlen`` frames of one LiDARCap-format file.

    Items: "points" (T, 512, 3) float32 centred (augmented if asked), "pose" (T, 72), "joints"
    (T, 24, 3) targets, "pelvis_offset" (T, 3) true pelvis minus the points' centroid, "points_num"
    (T,), "start" (first frame index). Targets come from ``body`` with beta = 0 in the model's joint
    ``convention`` (consistent with its SMPL layer) unless ``joints_from_file``, which uses the
    stored ``full_joints``.
    """

    def __init__(self, path: str | Path, body: torch.nn.Module, augment: bool = False, seqlen: int = SEQLEN,
                 joints_from_file: bool = False, convention: str = "regressed", groups: bool = False):
        self.path = Path(path)
        self.groups = groups
        self._group_cache: dict[int, dict[str, np.ndarray]] = {}
        self.labels = read_labels(self.path)
        self.seqlen = seqlen
        self.augment = augment
        self.starts = training_windows(self.labels.seq_ids, seqlen)
        self.joints, self.pelvis = body_targets(body, self.labels.pose, self.labels.shape, self.labels.trans, convention)
        if joints_from_file:
            if self.labels.full_joints is None:
                raise fail(str(self.path), "full_joints", "dataset of shape (N, 24, 3) (missing)")
            self.joints = self.labels.full_joints.astype(np.float32)
        self._file: h5py.File | None = None

    def __len__(self) -> int:
        return len(self.starts)

    def read_points(self, lo: int, hi: int) -> np.ndarray:
        """Stored points of frames [lo, hi) (hi - lo, 512, 3), opened lazily (once per worker)."""
        if self._file is None:
            self._file = h5py.File(self.path, "r")
        return np.asarray(self._file["point_clouds"][lo:hi], dtype=np.float64)

    def __getitem__(self, i: int) -> dict[str, torch.Tensor]:
        lo = int(self.starts[i])
        hi = lo + self.seqlen
        points, centroid = centre_points(self.read_points(lo, hi))
        pts = torch.from_numpy(points)
        num = torch.from_numpy(self.labels.points_num[lo:hi])
        if self.augment:
            pts = augment(pts, num)
        item = self._grouping(i, pts) if self.groups else {}
        return {
            **item,
            "points": pts,
            "pose": torch.from_numpy(self.labels.pose[lo:hi].astype(np.float32)),
            "joints": torch.from_numpy(self.joints[lo:hi]),
            "pelvis_offset": torch.from_numpy((self.pelvis[lo:hi] - centroid).astype(np.float32)),
            "points_num": num,
            "start": torch.tensor(lo),
        }

    def _grouping(self, i: int, points: torch.Tensor) -> dict[str, torch.Tensor]:
        """PointNet++ indices of window ``i``'s (centred, possibly augmented) frames (int64 tensors)."""
        cached = self._group_cache.get(i)
        if cached is None:
            cached = group_frames(points.numpy(), dtype=np.int16)
            if not self.augment:
                self._group_cache[i] = cached
        return {k: torch.from_numpy(v.astype(np.int64)) for k, v in cached.items()}

    def __getstate__(self) -> dict:  # h5py handles do not cross process boundaries
        state = dict(self.__dict__)
        state["_file"] = None
        return state


def find_split(data: str | Path, split: str) -> Path:
    """``data`` itself when it is a file, else ``data``/lidarcap_{split}.hdf5; a clear error when
    that is missing or holds no frames."""
    data = Path(data)
    path = data if data.is_file() else data / f"lidarcap_{split}.hdf5"
    if not path.is_file():
        where = str(data) if data.is_dir() else str(path)
        raise fail(where, None if path == data else f"lidarcap_{split}.hdf5",
                   "a LiDARCap-format file (not found)" + (" in the --data folder" if data.is_dir() else ""))  # fmt: skip
    try:
        with h5py.File(path, "r") as f:
            frames = f["pose"].shape[0] if "pose" in f else None
    except OSError as e:
        raise fail(str(path), None, f"a readable HDF5 file ({e})") from None
    if frames == 0:
        raise fail(str(path), "pose", "at least one frame (the file is empty)")
    return path
