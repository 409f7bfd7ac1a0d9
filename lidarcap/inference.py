"""Run a model over every frame of a file (windows that cover all frames, never crossing a
sequence boundary), and the mean-pose baseline."""

from __future__ import annotations

from dataclasses import dataclass

import h5py
import numpy as np
import torch

from simlidar.body.rotations import axis_angle_to_matrix, matrix_to_axis_angle
from lidarcap.data import SEQLEN, centre_points, covering_windows
from lidarcap.model import LiDARCap


@dataclass
class FramePredictions:
    """Per-frame outputs (N frames), sensor-frame orientation, metres.

    joints: stage-1 joints (N, 24, 3), centred frame; rotmats: local SMPL rotations (N, 24, 3, 3)
    or None (P++/GRU variant); pelvis: estimated pelvis position (N, 3) in the sensor frame, or None
    without the translation head; centroid: the observed points' centroid (N, 3).
    """

    joints: np.ndarray
    rotmats: np.ndarray | None
    pelvis: np.ndarray | None
    centroid: np.ndarray

    def pose(self) -> np.ndarray | None:
        """Axis-angle pose (N, 72), or None without rotations."""
        if self.rotmats is None:
            return None
        return matrix_to_axis_angle(torch.from_numpy(self.rotmats)).reshape(-1, 72).numpy()


@torch.no_grad()
def predict_frames(
    model: LiDARCap, points: h5py.Dataset | np.ndarray, seq_ids: np.ndarray, batch_size: int = 8, device: str = "cpu"
) -> FramePredictions:
    """Predict every frame of ``points`` (N, 512, 3) sensor-frame metres (an HDF5 dataset is read
    window batch by window batch)."""
    model.eval()
    windows = covering_windows(seq_ids, SEQLEN)
    n = len(seq_ids)
    joints = np.zeros((n, 24, 3), np.float32)
    rotmats = np.zeros((n, 24, 3, 3), np.float32) if model.ik is not None else None
    pelvis = np.zeros((n, 3), np.float32) if model.trans_head is not None else None
    centroid = np.zeros((n, 3), np.float64)
    for i in range(0, len(windows), batch_size):
        idx = windows[i : i + batch_size]  # (b, T) frame indices, increasing within the batch
        lo, hi = int(idx.min()), int(idx.max()) + 1
        block = np.asarray(points[lo:hi], dtype=np.float64)[idx - lo]  # (b, T, 512, 3)
        centred, cen = centre_points(block)
        out = model(torch.from_numpy(centred).to(device))
        flat = idx.reshape(-1)
        joints[flat] = out["joints"].cpu().numpy().reshape(-1, 24, 3)
        centroid[flat] = cen.reshape(-1, 3)
        if rotmats is not None:
            rotmats[flat] = out["rotmats"].cpu().numpy().reshape(-1, 24, 3, 3)
        if pelvis is not None:
            pelvis[flat] = out["pelvis_offset"].cpu().numpy().reshape(-1, 3) + cen.reshape(-1, 3)
    return FramePredictions(joints, rotmats, pelvis, centroid)


def mean_rotations(pose: np.ndarray) -> np.ndarray:
    """Chordal mean per joint of axis-angle poses (N, 72): (24, 3, 3) rotations nearest the mean matrix."""
    rot = axis_angle_to_matrix(torch.as_tensor(pose, dtype=torch.float64).reshape(-1, 24, 3)).mean(0).numpy()
    u, _, vt = np.linalg.svd(rot)
    d = np.sign(np.linalg.det(u @ vt))
    u[:, :, -1] *= d[:, None]
    return u @ vt
