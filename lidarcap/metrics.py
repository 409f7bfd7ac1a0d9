"""The six LiDARCap metrics, as the official evaluation computes them (docs/LIDARCAP.md, Metrics).

Inputs are per-frame arrays in metres: joints (N, 24, 3) from SMPL with beta = 0 and no
translation, vertices (N, V, 3) likewise. Per-frame errors are returned in metres; ``summarise``
reports millimetres (MPJPE, PA-MPJPE, PVE, Accel in mm/frame^2), fractions (PCK) and m/s^2.

- MPJPE: mean joint distance after subtracting the pelvis (joint 0) from both.
- PA-MPJPE: mean joint distance after a per-frame similarity Procrustes (scale, rotation,
  translation) of the prediction onto the ground truth.
- PVE: mean vertex distance, no root alignment.
- PCK@k: fraction of root-aligned joint errors strictly below k x 0.5127067 m (the official torso
  length): 0.154 m at k = 0.3, 0.256 m at k = 0.5.
- Accel: the official *acceleration error*: norm of (second finite difference of the predicted
  root-aligned joints minus that of the ground truth), averaged over joints and frames, in
  mm/frame^2; x fps^2 / 1000 gives m/s^2. Triplets of frames spanning a sequence boundary are
  skipped (the official code differences across them).
"""

from __future__ import annotations

import numpy as np

TORSO_LENGTH_M = 0.5127067


def root_align(joints: np.ndarray) -> np.ndarray:
    """(N, J, 3) -> joints minus the pelvis (joint 0) of each frame."""
    joints = np.asarray(joints, dtype=np.float64)
    return joints - joints[:, :1]


def mpjpe(pred: np.ndarray, gt: np.ndarray) -> np.ndarray:
    """Per-frame root-aligned mean per-joint position error (N,), metres."""
    return np.linalg.norm(root_align(pred) - root_align(gt), axis=-1).mean(-1)


def procrustes_align(pred: np.ndarray, gt: np.ndarray) -> np.ndarray:
    """Per frame, the similarity transform s R x + t of ``pred`` (N, J, 3) closest to ``gt``; returns it applied."""
    pred = np.asarray(pred, dtype=np.float64)
    gt = np.asarray(gt, dtype=np.float64)
    mu_p, mu_g = pred.mean(1, keepdims=True), gt.mean(1, keepdims=True)
    x, y = pred - mu_p, gt - mu_g
    k = np.einsum("nji,njk->nik", x, y)  # (N, 3, 3) = X^T Y
    u, _, vt = np.linalg.svd(k)
    z = np.ones((len(pred), 3))
    z[:, -1] = np.sign(np.linalg.det(u @ vt))
    r = np.einsum("nij,nj,njk->nik", u, z, vt)  # rotation applied as x @ r
    var = (x**2).sum((1, 2))
    scale = np.einsum("nii->n", np.einsum("nji,njk->nik", x @ r, y)) / np.where(var > 0, var, 1.0)
    return scale[:, None, None] * (x @ r) + mu_g


def pa_mpjpe(pred: np.ndarray, gt: np.ndarray) -> np.ndarray:
    """Per-frame mean joint error after similarity Procrustes (N,), metres."""
    return np.linalg.norm(procrustes_align(pred, gt) - np.asarray(gt, dtype=np.float64), axis=-1).mean(-1)


def pve(pred_vertices: np.ndarray, gt_vertices: np.ndarray) -> np.ndarray:
    """Per-frame mean vertex error without root alignment (N,), metres."""
    diff = np.asarray(pred_vertices, dtype=np.float64) - np.asarray(gt_vertices, dtype=np.float64)
    return np.linalg.norm(diff, axis=-1).mean(-1)


def pck(pred: np.ndarray, gt: np.ndarray, k: float) -> float:
    """Fraction of root-aligned joint errors below ``k`` x 0.5127067 m."""
    dist = np.linalg.norm(root_align(pred) - root_align(gt), axis=-1)
    return float((dist < k * TORSO_LENGTH_M).mean())


def accel_error(pred: np.ndarray, gt: np.ndarray, seq_ids: np.ndarray | None = None) -> np.ndarray:
    """Per-triplet acceleration error (M,), metres/frame^2, over triplets inside one sequence.

    ``seq_ids`` (N,) labels each frame's sequence (frames of a sequence consecutive); None means
    one sequence.
    """
    p, g = root_align(pred), root_align(gt)
    acc = (p[:-2] - 2 * p[1:-1] + p[2:]) - (g[:-2] - 2 * g[1:-1] + g[2:])
    err = np.linalg.norm(acc, axis=-1).mean(-1)
    if seq_ids is None:
        return err
    s = np.asarray(seq_ids)
    same = (s[:-2] == s[1:-1]) & (s[1:-1] == s[2:])
    return err[same]


def summarise(
    pred_joints: np.ndarray,
    gt_joints: np.ndarray,
    pve_frames: np.ndarray | None,
    seq_ids: np.ndarray | None,
    fps: float,
) -> dict[str, float]:
    """The six metrics (mm, fractions, mm/frame^2 and m/s^2) of per-frame joints (N, 24, 3).

    ``pve_frames`` (N,) is ``pve(...)`` computed chunk by chunk (vertices are large); None gives NaN.
    """
    acc = accel_error(pred_joints, gt_joints, seq_ids)
    acc_mm = float(acc.mean() * 1000.0) if acc.size else float("nan")
    return {
        "mpjpe_mm": float(mpjpe(pred_joints, gt_joints).mean() * 1000.0),
        "pa_mpjpe_mm": float(pa_mpjpe(pred_joints, gt_joints).mean() * 1000.0),
        "pve_mm": float(np.mean(pve_frames) * 1000.0) if pve_frames is not None else float("nan"),
        "pck_0.3": pck(pred_joints, gt_joints, 0.3),
        "pck_0.5": pck(pred_joints, gt_joints, 0.5),
        "accel_mm_per_frame2": acc_mm,
        "accel_m_per_s2": acc_mm * fps * fps / 1000.0,
    }


METRIC_LABELS = {
    "mpjpe_mm": "MPJPE (mm)",
    "pa_mpjpe_mm": "PA-MPJPE (mm)",
    "pve_mm": "PVE (mm)",
    "pck_0.3": "PCK@0.3",
    "pck_0.5": "PCK@0.5",
    "accel_mm_per_frame2": "Accel (mm/frame^2)",
    "accel_m_per_s2": "Accel (m/s^2)",
}


def format_table(columns: dict[str, dict[str, float]]) -> str:
    """A plain-text table: one row per metric, one column per named result (e.g. model, baseline)."""
    names = list(columns)
    width = max(len(v) for v in METRIC_LABELS.values())
    lines = [" " * width + "".join(f"{n:>16}" for n in names)]
    for key, label in METRIC_LABELS.items():
        cells = "".join(f"{columns[n][key]:>16.{3 if key.startswith('pck') else 2}f}" for n in names)
        lines.append(f"{label:<{width}}" + cells)
    return "\n".join(lines)
