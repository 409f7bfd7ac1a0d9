"""AMASS motion files (.npz): SMPL, SMPL-H and SMPL-X layouts -> the 24-joint SMPL ``Motion``.

Layouts read:
- SMPL / SMPL-H: ``poses`` (T, 72) or (T, 156) (52 joints: 22 body + 15 per hand), ``trans``
  (T, 3), ``mocap_framerate`` (or ``mocap_frame_rate``), ``betas`` (16 or 10), ``gender``.
- SMPL-X: ``root_orient`` (T, 3), ``pose_body`` (T, 63), ``trans``, ``mocap_frame_rate``; a
  ``poses`` (T, 165) array is used when those are missing (first 22 joints are the body).

The 22 body joints are shared with SMPL. SMPL's L_hand / R_hand (joints 22, 23) are set to zero:
SMPL-H/X finger joints (index, middle, ... bases) are rotations of other bones, not of SMPL's
hand bone, so the hand stays flat (rest) — a finger pose never bends the whole SMPL hand.
Betas beyond the first 10 are dropped (SMPL-X betas live in another shape space; we keep them
as an approximation). AMASS is already z-up in metres, like our world.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from simlidar.atomic import atomic_path
from simlidar.errors import fail
from simlidar.motion.motion import Motion


def _array(data, path: str, key: str, shape_last: tuple[int, ...] | None = None) -> np.ndarray:
    try:
        a = np.asarray(data[key], dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise fail(path, key, "a numeric array") from e
    if shape_last is not None and (a.ndim != 2 or a.shape[1] not in shape_last):
        raise fail(path, key, f"shape (T, {' or '.join(map(str, shape_last))}), got {a.shape}")
    if not np.isfinite(a).all():
        bad = int(np.argwhere(~np.isfinite(a.reshape(a.shape[0], -1) if a.ndim else a.reshape(1, 1)))[0][0])
        raise fail(path, key, f"finite numbers (NaN or inf at frame {bad})")
    return a


def _frame_rate(data, path: str) -> float:
    for key in ("mocap_framerate", "mocap_frame_rate", "fps"):
        if key in data:
            fps = float(_array(data, path, key).reshape(-1)[0])
            if fps <= 0:
                raise fail(path, key, f"a positive frame rate, got {fps}")
            return fps
    raise fail(path, "mocap_framerate", "a frame-rate key (mocap_framerate or mocap_frame_rate)")


def load_amass(path: str | os.PathLike, data) -> Motion:
    """Read an opened AMASS .npz (``data`` maps key -> array) into a 24-joint SMPL Motion."""
    path = str(path)
    if "trans" not in data:
        raise fail(path, "trans", "a key of an AMASS file (root translation (T, 3))")
    if "root_orient" in data and "pose_body" in data:  # SMPL-X layout
        root = _array(data, path, "root_orient", (3,))
        body = _array(data, path, "pose_body", (63,))
        body66 = np.concatenate([root, body], axis=1)
    elif "poses" in data:
        poses = _array(data, path, "poses", (72, 156, 165))
        body66 = poses[:, :66]
    else:
        raise fail(path, "poses", "a key of an AMASS file (poses, or root_orient + pose_body)")
    trans = _array(data, path, "trans", (3,))
    if trans.shape[0] != body66.shape[0]:
        raise fail(path, "trans", f"{body66.shape[0]} frames like the poses, got {trans.shape[0]}")
    fps = _frame_rate(data, path)
    betas = _array(data, path, "betas").reshape(-1)[:10] if "betas" in data else None
    gender = str(np.asarray(data["gender"]).reshape(-1)[0]) if "gender" in data else None
    if gender is not None and gender.startswith("b'"):
        gender = gender[2:-1]
    poses72 = np.concatenate([body66, np.zeros((body66.shape[0], 6))], axis=1)
    return Motion(poses72, trans, fps, betas=betas, gender=gender, name=Path(path).stem, source=path)


def save_amass(motion: Motion, path: str | os.PathLike) -> Path:
    """Write ``motion`` as an AMASS SMPL-H .npz (poses (T, 156) with zero fingers, betas (16,))."""
    path = Path(path)
    poses = np.zeros((motion.num_frames, 156))
    poses[:, :66] = motion.poses[:, :66]
    betas = np.zeros(16)
    if motion.betas is not None:
        betas[:10] = motion.betas
    with atomic_path(path, suffix=".npz") as tmp:
        with open(tmp, "wb") as f:
            np.savez(
                f, poses=poses, trans=motion.trans, mocap_framerate=motion.fps, betas=betas,
                gender=np.array(motion.gender or "neutral"), dmpls=np.zeros((motion.num_frames, 8)),
            )  # fmt: skip
    return path
