"""Evaluate a model (and the mean-pose baseline) on a LiDARCap-format file with the six metrics.

Ground truth and predictions both go through the SMPL layer with beta = 0 and no translation
(the official protocol). The P++/GRU variant has no rotations: its stage-1 joints are scored and
PVE is NaN. The mean-pose baseline predicts the mean training pose (chordal mean per joint,
stored in the checkpoint) for every frame.
"""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np
import torch

from lidarcap.data import read_labels
from lidarcap.inference import predict_frames
from lidarcap.metrics import pve, summarise
from lidarcap.model import LiDARCap

CHUNK = 512  # frames per SMPL-layer call (vertices are large)


@torch.no_grad()
def posed(body: torch.nn.Module, rotations: torch.Tensor | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Joints (N, 24, 3) and vertices (N, V, 3) of the body, beta = 0, no translation."""
    out = body(torch.as_tensor(rotations, dtype=body.dtype, device=body.v_template.device))
    return out.joints.cpu().numpy().astype(np.float64), out.vertices.cpu().numpy().astype(np.float64)


def score_rotations(body, pred_rot, gt_pose, seq_ids, fps) -> dict[str, float]:
    """Metrics of per-frame rotations (N, 24, 3, 3) against ground-truth axis-angle poses (N, 72)."""
    pj, gj, pv = [], [], []
    for i in range(0, len(gt_pose), CHUNK):
        gt_j, gt_v = posed(body, gt_pose[i : i + CHUNK])
        pr_j, pr_v = posed(body, pred_rot[i : i + CHUNK])
        pj.append(pr_j)
        gj.append(gt_j)
        pv.append(pve(pr_v, gt_v))
    return summarise(np.concatenate(pj), np.concatenate(gj), np.concatenate(pv), seq_ids, fps)


def gt_joints(body, gt_pose: np.ndarray) -> np.ndarray:
    return np.concatenate([posed(body, gt_pose[i : i + CHUNK])[0] for i in range(0, len(gt_pose), CHUNK)])


def evaluate_file(
    model: LiDARCap,
    body: torch.nn.Module,
    path: str | Path,
    mean_rotmats: np.ndarray | None = None,
    batch_size: int = 8,
    device: str = "cpu",
) -> dict[str, dict[str, float]]:
    """{"model": metrics, ["mean_pose": metrics]} on every frame of ``path``."""
    labels = read_labels(path)
    with h5py.File(path, "r") as f:
        pred = predict_frames(model, f["point_clouds"], labels.seq_ids, batch_size, device)
    if pred.rotmats is not None:
        results = {"model": score_rotations(body, pred.rotmats, labels.pose, labels.seq_ids, labels.fps)}
    else:
        results = {"model": summarise(pred.joints, gt_joints(body, labels.pose), None, labels.seq_ids, labels.fps)}
    if mean_rotmats is not None:
        const = np.repeat(np.asarray(mean_rotmats)[None], len(labels), axis=0)
        results["mean_pose"] = score_rotations(body, const, labels.pose, labels.seq_ids, labels.fps)
    return results
