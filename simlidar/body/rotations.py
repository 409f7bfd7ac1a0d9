"""The project's one rotation-conversion module (batched, differentiable torch functions).

Conventions: axis-angle vectors are (..., 3) in radians (direction = axis, norm = angle);
rotation matrices are (..., 3, 3) acting on column vectors (``x' = R @ x``); quaternions are
(..., 4) as (w, x, y, z); the 6D representation (Zhou et al., CVPR 2019) is (..., 6) laid out
as LiDARCap/SPIN do: ``x.view(-1, 3, 2)`` gives the first two columns of the matrix, and
Gram–Schmidt orthonormalises them.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

_SMALL_ANGLE2 = 1e-8  # below this squared angle (rad^2) Taylor series replace sin/cos ratios


def _skew(v: torch.Tensor) -> torch.Tensor:
    """(..., 3) -> (..., 3, 3) cross-product matrix [v]_x."""
    x, y, z = v.unbind(-1)
    o = torch.zeros_like(x)
    return torch.stack([o, -z, y, z, o, -x, -y, x, o], dim=-1).reshape(*v.shape[:-1], 3, 3)


def axis_angle_to_matrix(aa: torch.Tensor) -> torch.Tensor:
    """Rodrigues' formula: (..., 3) axis-angle (rad) -> (..., 3, 3) rotation matrix.

    Exact and differentiable at and near zero (Taylor series for tiny angles, no NaN gradients).
    """
    theta2 = (aa * aa).sum(-1, keepdim=True)
    small = theta2 < _SMALL_ANGLE2
    safe2 = torch.where(small, torch.ones_like(theta2), theta2)
    theta = safe2.sqrt()
    a = torch.where(small, 1.0 - theta2 / 6.0, torch.sin(theta) / theta)
    b = torch.where(small, 0.5 - theta2 / 24.0, (1.0 - torch.cos(theta)) / safe2)
    k = _skew(aa)
    eye = torch.eye(3, dtype=aa.dtype, device=aa.device).expand(k.shape)
    return eye + a[..., None] * k + b[..., None] * (k @ k)


def matrix_to_quaternion(m: torch.Tensor) -> torch.Tensor:
    """(..., 3, 3) rotation matrix -> (..., 4) unit quaternion (w, x, y, z) with w >= 0.

    Picks the numerically best of the four Shepperd candidates per matrix.
    """
    m00, m01, m02 = m[..., 0, 0], m[..., 0, 1], m[..., 0, 2]
    m10, m11, m12 = m[..., 1, 0], m[..., 1, 1], m[..., 1, 2]
    m20, m21, m22 = m[..., 2, 0], m[..., 2, 1], m[..., 2, 2]
    q_abs = torch.sqrt(
        torch.clamp(
            torch.stack(
                [1 + m00 + m11 + m22, 1 + m00 - m11 - m22, 1 - m00 + m11 - m22, 1 - m00 - m11 + m22], dim=-1
            ),
            min=1e-12,
        )
    )
    cands = torch.stack(
        [
            torch.stack([q_abs[..., 0] ** 2, m21 - m12, m02 - m20, m10 - m01], dim=-1),
            torch.stack([m21 - m12, q_abs[..., 1] ** 2, m10 + m01, m02 + m20], dim=-1),
            torch.stack([m02 - m20, m10 + m01, q_abs[..., 2] ** 2, m12 + m21], dim=-1),
            torch.stack([m10 - m01, m20 + m02, m21 + m12, q_abs[..., 3] ** 2], dim=-1),
        ],
        dim=-2,
    ) / (2.0 * q_abs[..., None])
    best = q_abs.argmax(dim=-1)
    q = torch.gather(cands, -2, best[..., None, None].expand(*best.shape, 1, 4)).squeeze(-2)
    q = F.normalize(q, dim=-1)
    return torch.where(q[..., :1] < 0, -q, q)


def quaternion_to_axis_angle(q: torch.Tensor) -> torch.Tensor:
    """(..., 4) quaternion (w, x, y, z) -> (..., 3) axis-angle with angle in [0, pi]."""
    q = torch.where(q[..., :1] < 0, -q, q)
    xyz = q[..., 1:]
    s2 = (xyz * xyz).sum(-1, keepdim=True)
    small = s2 < _SMALL_ANGLE2
    s = torch.where(small, torch.ones_like(s2), s2).sqrt()
    angle = 2.0 * torch.atan2(s, q[..., :1])
    # angle / sin(angle/2) -> 2 (1 + s^2/6 ...) for tiny rotations
    factor = torch.where(small, 2.0 / q[..., :1].clamp(min=1e-12), angle / s)
    return xyz * factor


def matrix_to_axis_angle(m: torch.Tensor) -> torch.Tensor:
    """(..., 3, 3) rotation matrix -> (..., 3) axis-angle (rad), angle in [0, pi]."""
    return quaternion_to_axis_angle(matrix_to_quaternion(m))


def rotation_6d_to_matrix(x: torch.Tensor) -> torch.Tensor:
    """(..., 6) 6D rotation -> (..., 3, 3), LiDARCap's ``view(-1, 3, 2)`` Gram–Schmidt convention.

    The six numbers are the first two matrix columns interleaved row by row
    (r00, r01, r10, r11, r20, r21); the result's columns are b1, b2, b1 x b2.
    """
    lead = x.shape[:-1]
    x = x.reshape(-1, 3, 2)
    a1, a2 = x[:, :, 0], x[:, :, 1]
    b1 = F.normalize(a1, dim=-1)
    b2 = F.normalize(a2 - (b1 * a2).sum(-1, keepdim=True) * b1, dim=-1)
    b3 = torch.cross(b1, b2, dim=-1)
    return torch.stack([b1, b2, b3], dim=-1).reshape(*lead, 3, 3)


def matrix_to_rotation_6d(m: torch.Tensor) -> torch.Tensor:
    """(..., 3, 3) -> (..., 6): the first two columns, in the ``view(-1, 3, 2)`` layout."""
    return m[..., :, :2].reshape(*m.shape[:-2], 6)


def axis_angle_to_rotation_6d(aa: torch.Tensor) -> torch.Tensor:
    """(..., 3) axis-angle -> (..., 6) in LiDARCap's layout."""
    return matrix_to_rotation_6d(axis_angle_to_matrix(aa))


def rotation_6d_to_axis_angle(x: torch.Tensor) -> torch.Tensor:
    """(..., 6) in LiDARCap's layout -> (..., 3) axis-angle."""
    return matrix_to_axis_angle(rotation_6d_to_matrix(x))
