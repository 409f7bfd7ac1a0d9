"""Reader for the LiDARHuman26M release layout, converted to LiDARCap-format HDF5 files.

Layout (docs/LIDARCAP.md): ``labels/3d/segment/<seq>/000001.ply`` (the person's points, LiDAR
frame, metres) and ``labels/3d/pose/<seq>/000001.json`` (keys ``beta`` (10), ``pose`` (72),
``trans`` (3)); ``images/<seq>/`` is not needed. Train sequences 5, 6, 8, 25-28, 30-40, 42;
test 7, 24, 29, 41; 10 Hz. Frames are paired by file stem; a frame missing either file, or
whose cloud holds no finite point, is skipped. The output is what the official preprocessing
writes (``simlidar.formats.lidarcap``: points fixed to 512 the official way, every sequence
padded to a multiple of 16 with its last frame, ``boundary_label``, regressed ``full_joints``),
plus ``seq_id`` and ``is_padding``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
import trimesh

from simlidar.formats.hdf5_out import hdf5_atomic
from simlidar.errors import fail
from simlidar.formats.lidarcap import NUM_POINTS, fix_points_num, pad_to_window
from simlidar.limits import read_json
from simlidar.scene.mesh_file import check_mesh_header

TRAIN_SEQUENCES = (5, 6, 8, 25, 26, 27, 28, *range(30, 41), 42)
TEST_SEQUENCES = (7, 24, 29, 41)
FPS = 10.0


def read_frame_points(path: Path) -> np.ndarray:
    check_mesh_header(path)  # a declared point count the file cannot hold is refused before trimesh reads it
    try:
        geom = trimesh.load(path, process=False)
    except Exception as e:  # trimesh raises many types on a broken file
        raise fail(str(path), None, f"a readable PLY point cloud ({e})") from None
    return np.asarray(geom.vertices, dtype=np.float64).reshape(-1, 3)


def read_frame_pose(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    try:
        d = read_json(path, "LiDARHuman26M pose")
        pose, beta, trans = (np.asarray(d[k], dtype=np.float64).reshape(-1) for k in ("pose", "beta", "trans"))
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise fail(str(path), None, f"JSON with numeric 'pose' (72), 'beta' (10), 'trans' (3) ({e})") from None
    if pose.shape != (72,) or beta.shape != (10,) or trans.shape != (3,):
        raise fail(str(path), "pose/beta/trans", f"lengths 72/10/3, got {pose.size}/{beta.size}/{trans.size}")
    return pose, beta, trans


def read_sequence(root: str | Path, seq: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
    """One sequence as LiDARCap arrays (without ``full_joints``)."""
    root = Path(root)
    seg, pose_dir = root / "labels/3d/segment" / str(seq), root / "labels/3d/pose" / str(seq)
    if not seg.is_dir() or not pose_dir.is_dir():
        raise fail(str(root), f"labels/3d/segment|pose/{seq}", "folders of the LiDARHuman26M release (missing)")
    stems = sorted({p.stem for p in seg.glob("*.ply")} & {p.stem for p in pose_dir.glob("*.json")})
    if not stems:
        raise fail(str(seg), None, "paired NNNNNN.ply / NNNNNN.json frames (none found)")
    pts, nums, poses, betas, transl = [], [], [], [], []
    for stem in stems:
        raw = read_frame_points(seg / f"{stem}.ply")
        raw = raw[np.isfinite(raw).all(1)]
        if len(raw) == 0:
            continue
        pose, beta, trans = read_frame_pose(pose_dir / f"{stem}.json")
        pts.append(fix_points_num(raw, rng))
        nums.append(float(min(NUM_POINTS, len(raw))))
        poses.append(pose)
        betas.append(beta)
        transl.append(trans)
    return {
        "point_clouds": np.stack(pts), "points_num": np.asarray(nums), "pose": np.stack(poses),
        "shape": np.stack(betas), "trans": np.stack(transl),
    }  # fmt: skip


def convert(root: str | Path, out_path: str | Path, sequences: tuple[int, ...], body: torch.nn.Module, seed: int = 0) -> Path:
    """Write the given sequences as one LiDARCap-format file with ``seq_id``, ``is_padding``, ``fps``
    and ``full_joints`` (``J_regressor`` x posed vertices of ``body``, beta = 0, no translation:
    the official convention; use the real SMPL for the official numbers)."""
    rng = np.random.default_rng(seed)
    parts = []
    for s in sequences:
        seq = read_sequence(root, s, rng)
        seq["boundary_label"] = np.ones((len(seq["pose"]), NUM_POINTS))
        seq["seq_id"] = np.full(len(seq["pose"]), s, dtype=np.int64)
        padded, padding = pad_to_window(seq)
        padded["is_padding"] = padding
        parts.append(padded)
    data = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    with torch.no_grad():
        data["full_joints"] = body.regressed_joints(torch.as_tensor(data["pose"], dtype=body.dtype)).numpy().astype(np.float64)
    with hdf5_atomic(out_path, suffix=".hdf5") as f:
        for k, v in data.items():
            f[k] = v
        f.attrs["fps"] = FPS
        f.attrs["full_joints_convention"] = "official"
        f.attrs["source"] = f"LiDARHuman26M sequences {list(sequences)}"
    return Path(out_path)
