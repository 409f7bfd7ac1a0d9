"""One batched SMPL linear blend skinning in PyTorch (the project's only LBS).

Follows SMPL (Loper et al. 2015) and the smplx package step by step:
shape blend shapes -> joint regression -> pose blend shapes (optional) -> forward kinematics
over the kinematic tree -> skinning. All positions are metres in the body's model frame
(SMPL: y-up, facing +z, left at +x). Rotations are local (parent-relative) rotation matrices.
Works with and without autograd.
"""

from __future__ import annotations

import torch


def shape_joints(betas: torch.Tensor, j_template: torch.Tensor, j_shapedirs: torch.Tensor) -> torch.Tensor:
    """Rest joints (B, J, 3) from betas (B, K): ``J = J_reg @ (v_template + S beta)``.

    ``j_template`` (J, 3) and ``j_shapedirs`` (J, 3, K) are the regressor already applied to the
    template and to the shape directions (exactly equal by linearity, and J x V cheaper).
    """
    k = betas.shape[1]
    return j_template + torch.einsum("bk,jdk->bjd", betas, j_shapedirs[..., :k])


def shape_vertices(betas: torch.Tensor, v_template: torch.Tensor, shapedirs_flat: torch.Tensor) -> torch.Tensor:
    """Shaped rest vertices (B, V, 3) = v_template (V, 3) + betas (B, K) @ shapedirs_flat (K, V*3).

    ``shapedirs_flat`` is SMPL's (V, 3, K) shapedirs reshaped to (V*3, K) and transposed,
    stored contiguously (one fast GEMM).
    """
    b, k = betas.shape
    offs = torch.addmm(v_template.reshape(1, -1), betas, shapedirs_flat[:k])
    return offs.reshape(b, -1, 3)


def forward_kinematics(
    rotmats: torch.Tensor, joints: torch.Tensor, parents: list[int]
) -> tuple[torch.Tensor, torch.Tensor]:
    """Chain local rotations down the tree (SMPL's batch_rigid_transform).

    rotmats (B, J, 3, 3) local rotations; joints (B, J, 3) rest joint positions; ``parents[0]``
    is -1 and every parent precedes its children. Returns the posed joints (B, J, 3) and the
    skinning transforms (B, J, 3, 4) that carry a rest-pose point to its posed place (rest joint
    subtracted, as in SMPL).
    """
    rel = joints.clone()
    rel[:, 1:] = joints[:, 1:] - joints[:, parents[1:]]
    rot_world: list[torch.Tensor] = [rotmats[:, 0]]
    pos_world: list[torch.Tensor] = [rel[:, 0]]
    for j in range(1, len(parents)):
        p = parents[j]
        rot_world.append(rot_world[p] @ rotmats[:, j])
        pos_world.append(pos_world[p] + (rot_world[p] @ rel[:, j, :, None])[..., 0])
    r = torch.stack(rot_world, dim=1)
    posed = torch.stack(pos_world, dim=1)
    t = posed - (r @ joints[..., None])[..., 0]
    return posed, torch.cat([r, t[..., None]], dim=-1)


def pose_feature(rotmats: torch.Tensor) -> torch.Tensor:
    """SMPL's pose-corrective input: (R_j - I) for joints 1.., flattened to (B, (J-1)*9)."""
    eye = torch.eye(3, dtype=rotmats.dtype, device=rotmats.device)
    return (rotmats[:, 1:] - eye).reshape(rotmats.shape[0], -1)


def skin(vertices: torch.Tensor, transforms: torch.Tensor, weights: torch.Tensor, chunk: int = 1024) -> torch.Tensor:
    """Linear blend skinning: vertices (B, V, 3), transforms (B, J, 3, 4), weights (V, J) dense.

    Blends the 3x4 transforms per vertex with one matmul, then applies them. Without autograd
    the vertices are processed in cache-sized chunks of ``chunk`` (the blended transforms of all
    vertices, B x V x 12 floats, would not fit in cache: 42 MB at B = 64), ~2.5x faster.
    """
    b, j = transforms.shape[:2]
    needs_grad = torch.is_grad_enabled() and (vertices.requires_grad or transforms.requires_grad or weights.requires_grad)
    if needs_grad:
        t = (weights @ transforms.reshape(b, j, 12)).reshape(b, -1, 3, 4)
        return (t[..., :3] @ vertices[..., None])[..., 0] + t[..., 3]
    tm = transforms.reshape(b, j, 12).permute(1, 0, 2).reshape(j, b * 12)
    vt = vertices.transpose(0, 1)  # (V, B, 3)
    out = torch.empty((vertices.shape[1], b, 3), dtype=vertices.dtype, device=vertices.device)
    for s in range(0, vertices.shape[1], chunk):
        t = torch.mm(weights[s : s + chunk], tm).view(-1, b, 3, 4)
        v = vt[s : s + chunk]
        o = out[s : s + chunk]
        torch.mul(t[..., 0], v[..., 0:1], out=o)
        o.addcmul_(t[..., 1], v[..., 1:2]).addcmul_(t[..., 2], v[..., 2:3]).add_(t[..., 3])
    return out.transpose(0, 1)


def lbs(
    betas: torch.Tensor,
    rotmats: torch.Tensor,
    v_template: torch.Tensor,
    shapedirs_flat: torch.Tensor,
    j_template: torch.Tensor,
    j_shapedirs: torch.Tensor,
    parents: list[int],
    weights: torch.Tensor,
    posedirs: torch.Tensor | None = None,
    fk_dtype: torch.dtype = torch.float64,
) -> tuple[torch.Tensor, torch.Tensor]:
    """Pose SMPL-format bodies. Returns (vertices (B, V, 3), joints (B, J, 3)), model frame, metres.

    betas (B, K), shapedirs_flat (K, V*3) (see ``shape_vertices``); rotmats (B, J, 3, 3) local rotations (root
    first); posedirs ((J-1)*9, V*3) or None for a model without pose blend shapes. Forward
    kinematics runs in ``fk_dtype`` (float64 by default: cheap, and exact enough for long chains).
    """
    dtype = v_template.dtype
    rest_j = shape_joints(betas, j_template, j_shapedirs)
    v = shape_vertices(betas, v_template, shapedirs_flat)
    if posedirs is not None:
        v = v + (pose_feature(rotmats) @ posedirs).reshape(v.shape)
    posed_j, transforms = forward_kinematics(rotmats.to(fk_dtype), rest_j.to(fk_dtype), parents)
    verts = skin(v, transforms.to(dtype), weights)
    return verts, posed_j.to(dtype)
