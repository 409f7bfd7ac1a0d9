"""One batched SMPL linear blend skinning in PyTorch (the project's only LBS).

Follows SMPL (Loper et al. 2015) and the smplx package step by step:
shape blend shapes -> joint regression -> pose blend shapes (optional) -> forward kinematics
over the kinematic tree -> skinning. All positions are metres in the body's model frame
(SMPL: y-up, facing +z, left at +x). Rotations are local (parent-relative) rotation matrices.
Works with and without autograd.
"""

from __future__ import annotations

import weakref

import numpy as np
import torch
from numba import njit

from simlidar.parallel import runs, thread_map


def shape_joints(betas: torch.Tensor, j_template: torch.Tensor, j_shapedirs: torch.Tensor) -> torch.Tensor:
    """Rest joints (B, J, 3) from betas (B, K): ``J = J_reg @ (v_template + S beta)``.

    ``j_template`` (J, 3) and ``j_shapedirs`` (J, 3, K) are the regressor already applied to the
    template and to the shape directions (exactly equal by linearity, and J x V cheaper).
    """
    k = betas.shape[1]
    return _per_shape(betas, lambda b: j_template + torch.einsum("bk,jdk->bjd", b, j_shapedirs[..., :k]))


def shape_vertices(betas: torch.Tensor, v_template: torch.Tensor, shapedirs_flat: torch.Tensor) -> torch.Tensor:
    """Shaped rest vertices (B, V, 3) = v_template (V, 3) + betas (B, K) @ shapedirs_flat (K, V*3).

    ``shapedirs_flat`` is SMPL's (V, 3, K) shapedirs reshaped to (V*3, K) and transposed,
    stored contiguously (one fast GEMM).
    """
    k = betas.shape[1]
    return _per_shape(betas, lambda b: torch.addmm(v_template.reshape(1, -1), b, shapedirs_flat[:k]).reshape(
        b.shape[0], -1, 3))


def _per_shape(betas: torch.Tensor, fn) -> torch.Tensor:
    """``fn(betas)`` (a product with the shape directions). Without autograd it is evaluated once
    per distinct row of ``betas``, one row at a time: a body's rest shape then does not depend on
    the batch it was posed in (a matrix product's rounding depends on the number of rows) — and
    the many poses of one person are shaped once."""
    if torch.is_grad_enabled() and betas.requires_grad:
        return fn(betas)
    uniq, inverse = torch.unique(betas, dim=0, return_inverse=True)
    if uniq.shape[0] == 1:  # one shape (a person's poses): shaped once, shared by every row
        one = fn(uniq)
        return one.expand(betas.shape[0], *one.shape[1:])
    return torch.cat([fn(uniq[i : i + 1]) for i in range(uniq.shape[0])])[inverse]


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


def skin(vertices: torch.Tensor, transforms: torch.Tensor, weights: torch.Tensor, chunk: int = 1024,
         trans: torch.Tensor | None = None) -> torch.Tensor:
    """Linear blend skinning: vertices (B, V, 3), transforms (B, J, 3, 4), weights (V, J) dense;
    ``trans`` (B, 3) is added to every vertex of its pose.

    Without autograd, on the CPU: one compiled loop over each vertex's non-zero weights (the poses
    spread over ``simlidar.parallel`` threads)
    (``_skin_sparse``: a vertex has at most a handful), accumulated in float64 whatever the input
    dtype, the same operations in the same order for every vertex of every pose — so a pose's
    vertices do not depend on what else is in the batch (generation batches frames freely).
    With autograd or on another device: blends the 3x4 transforms per vertex with one matmul
    (cache-sized chunks of ``chunk`` vertices without autograd), in the vertices' dtype.
    """
    b, j = transforms.shape[:2]
    needs_grad = torch.is_grad_enabled() and (vertices.requires_grad or transforms.requires_grad or weights.requires_grad)
    if not needs_grad and vertices.device.type == "cpu":
        start, joint, w = _sparse_weights(weights)
        # one shape posed many times (an expanded tensor): read its one copy
        shared = vertices.shape[0] > 1 and vertices.stride(0) == 0
        rest = np.ascontiguousarray((vertices[:1] if shared else vertices).numpy())
        row = np.zeros(b, np.int64) if shared else np.arange(b, dtype=np.int64)
        out = np.empty((b,) + rest.shape[1:], dtype=rest.dtype)
        offset = np.zeros((b, 3)) if trans is None else trans.double().numpy().reshape(b, 3)
        tf = transforms.double().contiguous().numpy()
        # the poses in contiguous runs on the kernel threads (each pose computed on its own)
        thread_map(lambda r: _skin_sparse(rest, row[r], tf[r], start, joint, w, offset[r], out[r]), runs(b))
        return torch.from_numpy(out)
    transforms = transforms.to(vertices.dtype)
    if trans is not None:  # a translation is one more rigid part of every transform
        transforms = transforms.clone()
        transforms[..., 3] += trans.to(vertices.dtype)[:, None]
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


_SPARSE: dict[int, tuple] = {}  # id(weights) -> (weak reference to it, its CSR rows)


def _sparse_weights(weights: torch.Tensor) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The non-zero skin weights as CSR rows (start (V+1,), joint, weight float64), cached per tensor."""
    got = _SPARSE.get(id(weights))
    if got is None or got[0]() is not weights:
        w = weights.detach().double().numpy()
        v, jnt = np.nonzero(w)
        start = np.concatenate([[0], np.cumsum(np.bincount(v, minlength=w.shape[0]))]).astype(np.int64)
        key = id(weights)
        got = _SPARSE[key] = (weakref.ref(weights, lambda _: _SPARSE.pop(key, None)), (start, jnt.astype(np.int64), w[v, jnt]))
    return got[1]


@njit(cache=True, nogil=True)
def _skin_sparse(rest, row, transforms, start, joint, weight, offset, out):  # pragma: no cover (compiled)
    """out[b, v] = (sum_i w_i T[b, j_i]) [rest[row[b], v]; 1] + offset[b], the sum over vertex v's
    non-zero weights in CSR order, in float64."""
    for b in range(out.shape[0]):
        src = row[b]
        for v in range(out.shape[1]):
            m00 = m01 = m02 = m03 = m10 = m11 = m12 = m13 = m20 = m21 = m22 = m23 = 0.0
            for i in range(start[v], start[v + 1]):
                j = joint[i]
                w = weight[i]
                m00 += w * transforms[b, j, 0, 0]
                m01 += w * transforms[b, j, 0, 1]
                m02 += w * transforms[b, j, 0, 2]
                m03 += w * transforms[b, j, 0, 3]
                m10 += w * transforms[b, j, 1, 0]
                m11 += w * transforms[b, j, 1, 1]
                m12 += w * transforms[b, j, 1, 2]
                m13 += w * transforms[b, j, 1, 3]
                m20 += w * transforms[b, j, 2, 0]
                m21 += w * transforms[b, j, 2, 1]
                m22 += w * transforms[b, j, 2, 2]
                m23 += w * transforms[b, j, 2, 3]
            x, y, z = np.float64(rest[src, v, 0]), np.float64(rest[src, v, 1]), np.float64(rest[src, v, 2])
            out[b, v, 0] = m00 * x + m01 * y + m02 * z + m03 + offset[b, 0]
            out[b, v, 1] = m10 * x + m11 * y + m12 * z + m13 + offset[b, 1]
            out[b, v, 2] = m20 * x + m21 * y + m22 * z + m23 + offset[b, 2]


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
    trans: torch.Tensor | None = None,
) -> tuple[torch.Tensor, torch.Tensor]:
    """Pose SMPL-format bodies. Returns (vertices (B, V, 3), joints (B, J, 3)), model frame, metres.

    betas (B, K), shapedirs_flat (K, V*3) (see ``shape_vertices``); rotmats (B, J, 3, 3) local rotations (root
    first); posedirs ((J-1)*9, V*3) or None for a model without pose blend shapes. Forward
    kinematics runs in ``fk_dtype`` (float64 by default: cheap, and exact enough for long chains).
    ``trans`` (B, 3): a translation added to vertices and joints (model frame, metres).
    """
    dtype = v_template.dtype
    rest_j = shape_joints(betas, j_template, j_shapedirs)
    v = shape_vertices(betas, v_template, shapedirs_flat)
    if posedirs is not None:
        v = v + (pose_feature(rotmats) @ posedirs).reshape(v.shape)
    posed_j, transforms = forward_kinematics(rotmats.to(fk_dtype), rest_j.to(fk_dtype), parents)
    verts = skin(v, transforms, weights, trans=trans)
    joints = posed_j.to(dtype)
    return verts, joints if trans is None else joints + trans.to(dtype)[:, None]
