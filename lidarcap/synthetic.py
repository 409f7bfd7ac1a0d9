"""Small synthetic inputs for tests and benchmarks: a stick-figure SMPL-format body file and a
LiDARCap-format HDF5 of points sampled on that body. Not training data (use ``simlidar generate``).
"""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np
import torch

from simlidar.atomic import atomic_path
from simlidar.body.skeleton import SMPL_PARENTS

# approximate SMPL rest joints (m, y-up, facing +z, left at +x)
_REST_JOINTS = np.array(
    [
        [0.0, 0.0, 0.0], [0.06, -0.09, 0.0], [-0.06, -0.09, 0.0], [0.0, 0.11, 0.0], [0.1, -0.47, 0.0],
        [-0.1, -0.47, 0.0], [0.0, 0.24, 0.0], [0.09, -0.87, -0.04], [-0.09, -0.87, -0.04], [0.0, 0.29, 0.02],
        [0.11, -0.93, 0.08], [-0.11, -0.93, 0.08], [0.0, 0.5, -0.01], [0.08, 0.41, 0.0], [-0.08, 0.41, 0.0],
        [0.0, 0.57, 0.04], [0.17, 0.44, -0.01], [-0.17, 0.44, -0.01], [0.43, 0.42, -0.03], [-0.43, 0.42, -0.03],
        [0.69, 0.43, -0.03], [-0.69, 0.43, -0.03], [0.77, 0.42, -0.04], [-0.77, 0.42, -0.04],
    ]
)  # fmt: skip


def write_stick_body(path: str | Path, vertices_per_joint: int = 8, seed: int = 0) -> Path:
    """Write an SMPL-format .npz (official key names): a few vertices rigidly skinned to each joint."""
    rng = np.random.default_rng(seed)
    nj = len(SMPL_PARENTS)
    owner = np.repeat(np.arange(nj), vertices_per_joint)
    v = _REST_JOINTS[owner] + rng.normal(0, 0.03, (len(owner), 3))
    weights = np.eye(nj)[owner]
    jreg = weights.T / vertices_per_joint
    v = v - (jreg @ v - _REST_JOINTS)[owner]  # regressed joints land exactly on the rest joints
    shapedirs = rng.normal(0, 0.005, (len(owner), 3, 10))
    faces = np.stack([np.arange(len(owner)), np.roll(np.arange(len(owner)), 1), np.roll(np.arange(len(owner)), 2)], 1)
    kintree = np.stack([np.array(SMPL_PARENTS), np.arange(nj)]).astype(np.int64)
    path = Path(path)
    with atomic_path(path, suffix=".npz") as tmp:
        with open(tmp, "wb") as f:
            np.savez(f, v_template=v, shapedirs=shapedirs, J_regressor=jreg, weights=weights, kintree_table=kintree, f=faces)
    return path


def write_synthetic_lidarcap(
    path: str | Path, body: torch.nn.Module, frames_per_seq: tuple[int, ...] = (40, 24), seed: int = 0, fps: float = 10.0
) -> Path:
    """Write a LiDARCap-format file: smooth random poses, points = noisy body vertices + translation.

    Points and labels share one frame (the body's, offset by ``trans`` about 15 m ahead); one
    ``seq_id`` per sequence; ``full_joints`` = regressed joints with beta = 0 and no translation
(official convention).
    """
    rng = np.random.default_rng(seed)
    n = sum(frames_per_seq)
    seq = np.repeat(np.arange(len(frames_per_seq)), frames_per_seq)
    phase = rng.uniform(0, 2 * np.pi, 72)
    amp = rng.uniform(0.0, 0.4, 72)
    t = np.arange(n)[:, None] / fps
    pose = amp * np.sin(2 * np.pi * 0.5 * t + phase + seq[:, None])
    shape = np.repeat(rng.normal(0, 1, (len(frames_per_seq), 10)), frames_per_seq, axis=0)
    trans = np.array([15.0, 0.0, 1.0]) + 0.3 * np.sin(t * np.array([0.7, 1.1, 0.0]))
    with torch.no_grad():
        verts = body(torch.as_tensor(pose, dtype=body.dtype), torch.as_tensor(shape, dtype=body.dtype)).vertices.numpy()
        full_joints = body.regressed_joints(torch.as_tensor(pose, dtype=body.dtype)).numpy()
    pick = rng.integers(0, verts.shape[1], (n, 512))
    points = np.take_along_axis(verts, pick[..., None], axis=1) + trans[:, None] + rng.normal(0, 0.01, (n, 512, 3))
    points_num = np.full(n, min(512, verts.shape[1]))
    path = Path(path)
    with atomic_path(path, suffix=".hdf5") as tmp:
        with h5py.File(tmp, "w") as f:
            f["pose"], f["shape"], f["trans"] = pose, shape, trans
            f["point_clouds"], f["points_num"], f["full_joints"] = points, points_num, full_joints
            f["seq_id"] = seq
            f.attrs["fps"] = fps
    return path
