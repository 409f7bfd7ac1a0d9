"""Rotation helpers on numpy arrays, built on the project's one conversion module.

Axis-angle <-> matrix conversions go through ``simlidar.body.rotations`` (float64 torch); Euler
angles (BVH channel orders, generator poses) go through scipy. Matrices act on column vectors.
"""

from __future__ import annotations

import numpy as np
import torch
from scipy.spatial.transform import Rotation

from simlidar.body import rotations as _rot


def aa_to_mat(aa: np.ndarray) -> np.ndarray:
    """(..., 3) axis-angle (rad) -> (..., 3, 3) rotation matrices (float64)."""
    return _rot.axis_angle_to_matrix(torch.as_tensor(np.asarray(aa, dtype=np.float64))).numpy()


def mat_to_aa(m: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotation matrices -> (..., 3) axis-angle (rad), angle in [0, pi]."""
    return _rot.matrix_to_axis_angle(torch.as_tensor(np.asarray(m, dtype=np.float64))).numpy()


def euler(order: str, angles: np.ndarray) -> np.ndarray:
    """Intrinsic Euler angles (rad) -> matrices. ``order`` like "ZXY" means R = Rz @ Rx @ Ry.

    ``angles`` is (..., len(order)); returns (..., 3, 3).
    """
    a = np.asarray(angles, dtype=np.float64)
    flat = a.reshape(-1, len(order))
    return Rotation.from_euler(order.upper(), flat).as_matrix().reshape(*a.shape[:-1], 3, 3)


def to_euler(order: str, m: np.ndarray) -> np.ndarray:
    """Matrices (..., 3, 3) -> intrinsic Euler angles (..., 3) in rad for ``order`` (e.g. "ZXY")."""
    m = np.asarray(m, dtype=np.float64)
    return Rotation.from_matrix(m.reshape(-1, 3, 3)).as_euler(order.upper()).reshape(*m.shape[:-2], 3)


def axis_rot(axis: str, angle: np.ndarray) -> np.ndarray:
    """Rotation by ``angle`` (rad, any shape) about "x", "y" or "z" -> (..., 3, 3)."""
    angle = np.asarray(angle, dtype=np.float64)
    aa = np.zeros(angle.shape + (3,))
    aa[..., "xyz".index(axis)] = angle
    return aa_to_mat(aa)


def aim(rest_dir: np.ndarray, target_dir: np.ndarray) -> np.ndarray:
    """The smallest rotation carrying ``rest_dir`` (3,) onto ``target_dir`` (..., 3) -> (..., 3, 3)."""
    a = np.asarray(rest_dir, dtype=np.float64)
    a = a / np.linalg.norm(a)
    b = np.asarray(target_dir, dtype=np.float64)
    b = b / np.linalg.norm(b, axis=-1, keepdims=True)
    axis = np.cross(np.broadcast_to(a, b.shape), b)
    s = np.linalg.norm(axis, axis=-1, keepdims=True)
    c = (b * a).sum(-1, keepdims=True)
    angle = np.arctan2(s, c)
    # antiparallel: any axis perpendicular to a
    perp = np.cross(a, [1.0, 0, 0] if abs(a[0]) < 0.9 else [0, 1.0, 0])
    axis = np.where(s > 1e-12, axis / np.maximum(s, 1e-300), perp / np.linalg.norm(perp))
    return aa_to_mat(axis * angle)

