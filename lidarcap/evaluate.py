"""Evaluate a model (and the mean-pose baseline) on a LiDARCap-format file with the six metrics.

Ground truth and predictions both go through the SMPL layer with beta = 0 and no translation
(the official protocol); joints are SMPL's regressed joints (``J_regressor`` x posed vertices, as
the official metrics) unless the model was trained on FK joints. Frames marked ``is_padding`` (a
sequence's last frame repeated up to a multiple of 16) are predicted but not scored, as the
official evaluation trims predictions to the real frames. The P++/GRU variant has no rotations: its stage-1 joints are scored and
PVE is NaN. The mean-pose baseline predicts the mean training pose (chordal mean per joint,
stored in the checkpoint) for every frame.
"""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np
import torch

from lidarcap.data import joints_of, read_labels
from lidarcap.inference import FramePredictions, predict_frames
from lidarcap.metrics import pve, summarise
from lidarcap.model import LiDARCap

CHUNK = 512  # frames per SMPL-layer call (vertices are large)


@torch.no_grad()
def posed(body: torch.nn.Module, rotations: torch.Tensor | np.ndarray, convention: str = "regressed") -> tuple[np.ndarray, np.ndarray]:
    """Joints (N, 24, 3) in ``convention`` and vertices (N, V, 3) of the body, beta = 0, no translation."""
    out = body(torch.as_tensor(rotations, dtype=body.dtype, device=body.v_template.device))
    joints = body.regress(out.vertices) if convention == "regressed" else out.joints
    return joints.cpu().numpy().astype(np.float64), out.vertices.cpu().numpy().astype(np.float64)


def score_rotations(body, pred_rot, gt_pose, seq_ids, fps, convention: str = "regressed") -> dict[str, float]:
    """Metrics of per-frame rotations (N, 24, 3, 3) against ground-truth axis-angle poses (N, 72)."""
    pj, gj, pv = [], [], []
    for i in range(0, len(gt_pose), CHUNK):
        gt_j, gt_v = posed(body, gt_pose[i : i + CHUNK], convention)
        pr_j, pr_v = posed(body, pred_rot[i : i + CHUNK], convention)
        pj.append(pr_j)
        gj.append(gt_j)
        pv.append(pve(pr_v, gt_v))
    return summarise(np.concatenate(pj), np.concatenate(gj), np.concatenate(pv), seq_ids, fps)


@torch.no_grad()
def gt_joints(body, gt_pose: np.ndarray, convention: str = "regressed") -> np.ndarray:
    """Ground-truth joints (N, 24, 3), beta = 0, no translation, float64."""
    parts = [joints_of(body, torch.as_tensor(gt_pose[i : i + CHUNK], dtype=body.dtype, device=body.v_template.device), convention)
             for i in range(0, len(gt_pose), CHUNK)]  # fmt: skip
    return torch.cat(parts).cpu().numpy().astype(np.float64) if parts else np.zeros((0, 24, 3))


def evaluate_file(
    model: LiDARCap,
    body: torch.nn.Module,
    path: str | Path,
    mean_rotmats: np.ndarray | None = None,
    batch_size: int = 8,
    device: str = "cpu",
) -> dict[str, dict[str, float]]:
    """{"model": metrics, ["mean_pose": metrics]} on every real (not padding) frame of ``path``."""
    labels = read_labels(path)
    with h5py.File(path, "r") as f:
        pred = predict_frames(model, f["point_clouds"], labels.seq_ids, batch_size, device)
    real = ~labels.is_padding
    return score_predictions(model, body, pred, labels.pose, labels.seq_ids, labels.fps, mean_rotmats, real)


def score_predictions(model: LiDARCap, body: torch.nn.Module, pred: FramePredictions, pose: np.ndarray, seq_ids: np.ndarray,
                      fps: float, mean_rotmats: np.ndarray | None = None, keep: np.ndarray | None = None) -> dict[str, dict[str, float]]:
    """{"model": metrics, ["mean_pose": metrics]} of per-frame predictions against axis-angle poses
    (N, 72), on the frames ``keep`` (N,) bool (all when None)."""
    convention = model.config.joints
    keep = np.ones(len(pose), dtype=bool) if keep is None else keep
    pose, seq_ids = pose[keep], seq_ids[keep]
    if pred.rotmats is not None:
        results = {"model": score_rotations(body, pred.rotmats[keep], pose, seq_ids, fps, convention)}
    else:
        results = {"model": summarise(pred.joints[keep], gt_joints(body, pose, convention), None, seq_ids, fps)}
    if mean_rotmats is not None:
        const = np.repeat(np.asarray(mean_rotmats)[None], len(pose), axis=0)
        results["mean_pose"] = score_rotations(body, const, pose, seq_ids, fps, convention)
    return results
