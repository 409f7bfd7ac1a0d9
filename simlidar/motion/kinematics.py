"""SMPL joint forward kinematics and rigid foot geometry, through the project's body model.

Everything here is in the model's own frame conventions: local rotations (T, 24, 3, 3), rest
joints (24, 3) in the y-up model frame, positions in metres. ``posed = FK(rotations, rest)``
places the pelvis at its rest position J0; add ``trans`` for SMPL semantics.
"""

from __future__ import annotations

import functools

import numpy as np
from scipy.spatial import ConvexHull
import torch

from simlidar.body import SMPL_PARENTS, load_body
from simlidar.body.lbs import forward_kinematics
from simlidar.motion import rot

FOOT_JOINTS = {"L": (7, 10), "R": (8, 11)}  # ankle, foot (ball) per side


@functools.lru_cache(maxsize=2)
def body_model(name: str = "open"):
    """The body model used for motion geometry (cached), float64."""
    return load_body(name, dtype=torch.float64)


def rest_joints(betas: np.ndarray | None = None, body: str = "open") -> np.ndarray:
    """Rest joints (24, 3), model frame, metres."""
    b = None if betas is None else np.asarray(betas, dtype=np.float64)[None]
    with torch.no_grad():
        return body_model(body).rest_joints(b)[0].numpy()


def joint_fk(local_rot: np.ndarray, rest: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Posed joints (T, 24, 3) and global rotations (T, 24, 3, 3) from local rotations (T, 24, 3, 3)."""
    r = torch.as_tensor(np.asarray(local_rot, dtype=np.float64))
    j = torch.as_tensor(np.broadcast_to(rest, (r.shape[0], 24, 3)).copy())
    posed, transforms = forward_kinematics(r, j, list(SMPL_PARENTS))
    return posed.numpy(), transforms[..., :3].numpy()


def motion_joints(poses: np.ndarray, trans: np.ndarray, betas: np.ndarray | None = None, body: str = "open") -> np.ndarray:
    """World joints (T, 24, 3) of SMPL poses (T, 72) and trans (T, 3)."""
    posed, _ = joint_fk(rot.aa_to_mat(np.asarray(poses).reshape(-1, 24, 3)), rest_joints(betas, body))
    return posed + np.asarray(trans)[:, None]


@functools.lru_cache(maxsize=8)
def _foot_points(betas_key: tuple, body: str) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    m = body_model(body)
    with torch.no_grad():  # rest pose = shaped template
        verts = m(np.zeros((1, 72)), np.array(betas_key, dtype=np.float64)[None]).vertices[0].numpy()
    parts = m.vertex_parts.numpy()
    out = {}
    for side, joints in FOOT_JOINTS.items():
        sel = np.flatnonzero(np.isin(parts, joints))
        # keep the convex hull of each joint's rigid group: a rigid motion maps hull to hull, so the
        # lowest (or any extreme) foot point is always among them, at a fraction of the cost
        keep = np.concatenate([sel[parts[sel] == j][ConvexHull(verts[sel[parts[sel] == j]]).vertices]
                               for j in np.unique(parts[sel])])
        out[side] = (verts[keep], parts[keep])
    return out


def foot_points(betas: np.ndarray | None = None, body: str = "open") -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Per side ("L", "R"): rest vertices (N, 3) skinned mostly to the ankle/foot joints, and that joint."""
    key = tuple(np.zeros(10) if betas is None else np.asarray(betas, dtype=np.float64).reshape(-1)[:10])
    return _foot_points(key, body)


def posed_foot_points(glob_rot: np.ndarray, posed: np.ndarray, rest: np.ndarray, feet) -> dict[str, np.ndarray]:
    """Foot vertices moved rigidly with their joint: per side (T, N, 3). Near-exact for feet (LBS ~ rigid)."""
    out = {}
    for side, (v, j) in feet.items():
        pts = np.empty((len(posed), len(v), 3))
        for u in np.unique(j):  # a handful of joints per foot: one small matmul each
            sel = j == u
            pts[:, sel] = (v[sel] - rest[u]) @ glob_rot[:, u].transpose(0, 2, 1) + posed[:, u, None]
        out[side] = pts
    return out
