"""PointNet++ single-scale grouping (SSG) encoder in plain, vectorised PyTorch.

Matches the ``pointnet2_ops`` modules the official LiDARCap code uses: farthest-point sampling
starting at point 0, ball query returning the first ``nsample`` neighbours in index order (padded
with the first one found), neighbour coordinates relative to their centre (metres, not divided by
the radius), xyz concatenated to the features, shared 1x1 Conv2d + BatchNorm + ReLU MLPs, max
pooling.

Sampling and grouping are indices only (no gradient flows through them), so they are computed
where it is cheapest: given by the data pipeline (``lidarcap.grouping.group_frames``, once per
frame), else by the compiled kernels on CPU tensors, else by the torch functions below (any
device, CUDA included; the reference the compiled kernels match index for index).

The first layer of each sampling level's MLP is linear in [xyz - centre, features], so it is
applied to every point before the gather and the centre's share subtracted after (exact up to
float rounding; each of the N points once instead of each of the S x K grouped copies).
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

from lidarcap import grouping, rowops
from lidarcap.grouping import LEVELS


def farthest_point_sample(xyz: torch.Tensor, npoint: int) -> torch.Tensor:
    """Indices (B, npoint) of ``npoint`` farthest points of each cloud ``xyz`` (B, N, 3), starting at 0.

    The (B, N, N) squared-distance matrix is computed once; each iteration is a row gather.
    """
    b, n, _ = xyz.shape
    d2 = torch.cdist(xyz, xyz, compute_mode="donot_use_mm_for_euclid_dist").pow_(2)
    idx = torch.zeros(b, npoint, dtype=torch.long, device=xyz.device)
    dist = torch.full((b, n), float("inf"), dtype=xyz.dtype, device=xyz.device)
    rows = torch.arange(b, device=xyz.device)
    farthest = torch.zeros(b, dtype=torch.long, device=xyz.device)
    for i in range(npoint):
        idx[:, i] = farthest
        dist = torch.minimum(dist, d2[rows, farthest])
        farthest = dist.argmax(-1)
    return idx


def ball_query(radius: float, nsample: int, xyz: torch.Tensor, centres: torch.Tensor) -> torch.Tensor:
    """Indices (B, S, nsample) of the first ``nsample`` points of ``xyz`` (B, N, 3) within ``radius``
    (m) of each centre (B, S, 3), in point-index order; missing slots repeat the first neighbour.

    Every centre is one of the points (FPS), so each ball holds at least its centre.
    """
    n = xyz.shape[1]
    d2 = torch.cdist(centres, xyz, compute_mode="donot_use_mm_for_euclid_dist").pow_(2)  # (B, S, N)
    order = torch.arange(n, device=xyz.device).expand_as(d2)
    keyed = torch.where(d2 < radius * radius, order, torch.full_like(order, n))
    first = keyed.topk(min(nsample, n), dim=-1, largest=False, sorted=True).values
    first = torch.where(first == n, first[..., :1], first)
    if nsample > n:  # fewer points than neighbour slots: repeat the first neighbour
        first = torch.cat([first, first[..., :1].expand(*first.shape[:-1], nsample - n)], dim=-1)
    return first


def reference_groups(points: torch.Tensor, levels=LEVELS) -> dict[str, torch.Tensor]:
    """``lidarcap.grouping.group_frames`` with the torch functions above: both sampling levels of
    frames (F, N, 3) on any device (keys fps1, ball1, fps2, ball2; int64)."""
    out, xyz = {}, points
    with torch.no_grad():
        for i, (npoint, radius, nsample) in enumerate(levels, 1):
            out[f"fps{i}"] = farthest_point_sample(xyz, npoint)
            centres = gather_points(xyz, out[f"fps{i}"])
            out[f"ball{i}"] = ball_query(radius, nsample, xyz, centres)
            xyz = centres
    return out


def gather_points(x: torch.Tensor, idx: torch.Tensor) -> torch.Tensor:
    """Gather rows of ``x`` (B, N, C) with ``idx`` (B, ...) -> (B, ..., C)."""
    b = x.shape[0]
    flat = idx.reshape(b, -1)
    out = torch.gather(x, 1, flat.unsqueeze(-1).expand(-1, -1, x.shape[-1]))
    return out.reshape(*idx.shape, x.shape[-1])


def _shared_mlp(channels: list[int]) -> nn.Sequential:
    layers: list[nn.Module] = []
    for c_in, c_out in zip(channels[:-1], channels[1:]):
        layers += [nn.Conv2d(c_in, c_out, 1, bias=False), nn.BatchNorm2d(c_out), nn.ReLU(inplace=True)]
    return nn.Sequential(*layers)


class SetAbstraction(nn.Module):
    """One SA level: sample ``npoint`` centres, group neighbours within ``radius``, MLP, max-pool.

    ``npoint=None`` is the global level (group all points, absolute xyz, one output point).
    """

    def __init__(self, npoint: int | None, radius: float | None, nsample: int | None, in_features: int, mlp: list[int]):
        super().__init__()
        self.npoint, self.radius, self.nsample = npoint, radius, nsample
        self.mlp = _shared_mlp([in_features + 3, *mlp])

    def forward(self, xyz: torch.Tensor, features: torch.Tensor | None, groups: tuple[torch.Tensor, torch.Tensor] | None = None
                ) -> tuple[torch.Tensor | None, torch.Tensor]:
        """xyz (B, N, 3) m, features (B, N, C) or None, groups (centre indices (B, S), neighbour
        indices (B, S, K)) or None -> (centres (B, S, 3) or None, features (B, S, C'))."""
        if self.npoint is None:
            grouped = xyz.unsqueeze(1)  # (B, 1, N, 3)
            if features is not None:
                grouped = torch.cat([grouped, features.unsqueeze(1)], dim=-1)
            h = self.mlp(grouped.permute(0, 3, 1, 2))  # (B, C', 1, N)
            return None, h.max(dim=-1).values.transpose(1, 2)
        fps_idx, ball_idx = groups if groups is not None else sample_and_group(xyz, self.npoint, self.radius, self.nsample)
        centres = gather_points(xyz, fps_idx)
        first = self.mlp[0].weight.flatten(1)  # (C1, 3 + C): the first 1x1 conv, no bias
        per_point = xyz @ first[:, :3].T
        if features is not None:
            per_point = per_point + features @ first[:, 3:].T
        grouped = gather_points(per_point, ball_idx) - (centres @ first[:, :3].T).unsqueeze(2)  # (B, S, K, C1)
        h = self.mlp[1:](grouped.permute(0, 3, 1, 2))  # (B, C', S, K)
        return centres, h.max(dim=-1).values.transpose(1, 2)


def sample_and_group(xyz: torch.Tensor, npoint: int, radius: float, nsample: int) -> tuple[torch.Tensor, torch.Tensor]:
    """Centre indices (B, npoint) by FPS and their neighbour indices (B, npoint, nsample) by ball
    query: the compiled kernels for CPU tensors, the torch reference elsewhere."""
    if xyz.device.type == "cpu":
        pts = xyz.detach().numpy()
        fps_idx = grouping.farthest_point_sample(pts, npoint)
        ball_idx = grouping.ball_query(radius, nsample, pts, np.take_along_axis(pts, fps_idx[..., None], axis=1))
        return torch.from_numpy(fps_idx), torch.from_numpy(ball_idx)
    with torch.no_grad():
        fps_idx = farthest_point_sample(xyz, npoint)
        return fps_idx, ball_query(radius, nsample, xyz, gather_points(xyz, fps_idx))


def scaled(channels: int, width: float) -> int:
    """``channels`` scaled by ``width`` (1.0 = the official size), at least 4."""
    return max(4, int(round(channels * width)))


def _weighted_stats(x: np.ndarray, w: np.ndarray, n: float, gamma: torch.Tensor, eps: float):
    """BatchNorm's batch mean and biased variance (float64) of rows x weighted by w over n
    positions, and 1 / sqrt(var + eps) and gamma / sqrt(var + eps) in x's dtype."""
    sums = rowops.bn_stats(x, w) / n
    mean, var = sums[0], np.maximum(sums[1] - sums[0] ** 2, 0.0)
    inv = 1.0 / np.sqrt(var + eps)
    g = gamma.detach().numpy().astype(np.float64)
    return mean, var, inv.astype(x.dtype), (inv * g).astype(x.dtype)


class _WeightedBatchNormReLU(torch.autograd.Function):
    """relu(BatchNorm(x)) in training mode over rows x (R, C) standing for w (R,) dense positions
    each (weighted batch statistics: mean and biased variance over the n = sum(w) positions), with
    the closed-form backward; compiled (``lidarcap.rowops``)."""

    @staticmethod
    def forward(ctx, x, w, n, gamma, beta, eps):
        xn, wn = x.detach().contiguous().numpy(), w.numpy()
        mean, var, inv, scale = _weighted_stats(xn, wn, n, gamma, eps)
        y = np.empty_like(xn)
        rowops.bn_relu_apply(xn, mean.astype(xn.dtype), scale, beta.detach().numpy(), y)
        ctx.save_for_backward(x, torch.from_numpy(y), w)
        ctx.stats = (mean.astype(xn.dtype), inv, n)
        ctx.gamma = gamma.detach().numpy()
        return torch.from_numpy(y), torch.from_numpy(mean), torch.from_numpy(var)

    @staticmethod
    def backward(ctx, dy, _dmean, _dvar):
        x, y, w = (t.detach().numpy() for t in ctx.saved_tensors)
        mean, inv, n = ctx.stats
        dyn = dy.contiguous().numpy()
        sums = rowops.bn_relu_grad_sums(dyn, y, x, mean, inv)
        dx = np.empty_like(x)
        rowops.bn_relu_grad_input(dyn, y, x, w, mean, inv, ctx.gamma, sums[0].astype(x.dtype), sums[1].astype(x.dtype),
                                  x.dtype.type(n), dx)  # fmt: skip
        dgamma, dbeta = (torch.from_numpy(sums[i].astype(x.dtype)) for i in (1, 0))
        return torch.from_numpy(dx), None, None, dgamma, dbeta, None


class _WeightedBatchNormReLUMax(torch.autograd.Function):
    """segment_max(relu(BatchNorm(x))) in training mode: ``_WeightedBatchNormReLU`` and max
    pooling over runs of rows ``offsets`` in one compiled pass, the normalised rows never stored;
    the backward runs over the (S, C) maxima and gives the two functions' gradients bit for bit."""

    @staticmethod
    def forward(ctx, x, w, n, gamma, beta, eps, offsets):
        xn, wn, on = x.detach().contiguous().numpy(), w.numpy(), offsets.numpy()
        mean, var, inv, scale = _weighted_stats(xn, wn, n, gamma, eps)
        best, arg, at = rowops.bn_relu_segment_max(xn, on, mean.astype(xn.dtype), scale, beta.detach().numpy())
        ctx.save_for_backward(x, w, offsets)
        ctx.pooled = (best, arg, at)
        ctx.stats = (mean.astype(xn.dtype), inv, n)
        ctx.gamma = gamma.detach().numpy()
        return torch.from_numpy(best), torch.from_numpy(mean), torch.from_numpy(var)

    @staticmethod
    def backward(ctx, g, _dmean, _dvar):
        x, w, offsets = (t.detach().numpy() for t in ctx.saved_tensors)
        best, arg, at = ctx.pooled
        mean, inv, n = ctx.stats
        gn = g.contiguous().numpy()
        sums = rowops.bn_relu_max_grad_sums(gn, best, arg, at, len(x), mean, inv)
        dx = np.empty_like(x)
        rowops.bn_relu_max_grad_input(gn, best, arg, x, w, offsets, mean, inv, ctx.gamma, sums[0].astype(x.dtype),
                                      sums[1].astype(x.dtype), x.dtype.type(n), dx)  # fmt: skip
        dgamma, dbeta = (torch.from_numpy(sums[i].astype(x.dtype)) for i in (1, 0))
        return torch.from_numpy(dx), None, None, dgamma, dbeta, None, None


def _update_running(bn: nn.BatchNorm2d, mean: torch.Tensor, var: torch.Tensor, n: float) -> None:
    """BatchNorm's running estimates from a batch's mean and biased variance over n positions."""
    with torch.no_grad():
        m = bn.momentum if bn.momentum is not None else 1.0 / float(bn.num_batches_tracked + 1)
        bn.running_mean.mul_(1 - m).add_(m * mean.to(bn.running_mean.dtype))
        bn.running_var.mul_(1 - m).add_(m * var.to(bn.running_var.dtype) * n / (n - 1))
        bn.num_batches_tracked.add_(1)


def weighted_batch_norm_relu(x: torch.Tensor, w: torch.Tensor, bn: nn.BatchNorm2d) -> torch.Tensor:
    """relu(``bn``(rows)) for rows x (R, C) that stand for ``w`` (R,) dense positions each: in
    training the batch statistics weigh each row by its count (biased variance for the
    normalisation, unbiased for the running estimate, as BatchNorm does over the dense positions)."""
    if not bn.training:
        return F.relu(F.batch_norm(x, bn.running_mean, bn.running_var, bn.weight, bn.bias, False, 0.0, bn.eps))
    n = float(w.sum(dtype=torch.float64))
    y, mean, var = _WeightedBatchNormReLU.apply(x, w, n, bn.weight, bn.bias, bn.eps)
    _update_running(bn, mean, var, n)
    return y


def _mlp_rows(layers: nn.Sequential, x: torch.Tensor, w: torch.Tensor, segment: torch.Tensor, segments: int
              ) -> torch.Tensor:
    """A shared MLP (1x1 Conv2d without bias, then BatchNorm2d + ReLU) applied to rows (R, C), then
    max-pooled over the runs of rows ``segment`` (R,) (ascending ids, every id in [0, segments))."""
    *body, last = [layer for layer in layers if isinstance(layer, (nn.Conv2d, nn.BatchNorm2d))]
    for layer in body:
        if isinstance(layer, nn.Conv2d):
            x = x @ layer.weight.flatten(1).T
        else:
            x = weighted_batch_norm_relu(x, w, layer)  # the ReLU that follows is fused here
    if not last.training:
        return segment_max(weighted_batch_norm_relu(x, w, last), segment, segments)
    offsets = torch.searchsorted(segment, torch.arange(segments + 1, dtype=segment.dtype))
    n = float(w.sum(dtype=torch.float64))
    pooled, mean, var = _WeightedBatchNormReLUMax.apply(x, w, n, last.weight, last.bias, last.eps, offsets)
    _update_running(last, mean, var, n)
    return pooled


class _GatherDiff(torch.autograd.Function):
    """a[ia] - b[ib] for rows a (Na, C), b (Nb, C): one compiled pass, and its gradient scattered
    in one (``lidarcap.rowops``; the same sums, in the same order, as index_select's backward)."""

    @staticmethod
    def forward(ctx, a, b, ia, ib):
        ctx.save_for_backward(ia, ib)
        ctx.sizes = (a.shape[0], b.shape[0])
        an, bn = a.detach().contiguous().numpy(), b.detach().contiguous().numpy()
        return torch.from_numpy(rowops.gather_diff(an, bn, ia.numpy(), ib.numpy()))

    @staticmethod
    def backward(ctx, d):
        ia, ib = ctx.saved_tensors
        da, db = rowops.scatter_diff(d.contiguous().numpy(), ia.numpy(), ib.numpy(), *ctx.sizes)
        return torch.from_numpy(da), torch.from_numpy(db), None, None


def gather_diff(a: torch.Tensor, b: torch.Tensor, ia: torch.Tensor, ib: torch.Tensor) -> torch.Tensor:
    """``a.index_select(0, ia) - b.index_select(0, ib)`` (CPU tensors)."""
    return _GatherDiff.apply(a, b, ia, ib)


class _SegmentMax(torch.autograd.Function):
    @staticmethod
    def forward(ctx, x, offsets):
        arg = torch.from_numpy(rowops.segment_argmax(x.detach().numpy(), offsets.numpy()))
        ctx.save_for_backward(arg)
        ctx.rows = x.shape[0]
        return x.gather(0, arg)

    @staticmethod
    def backward(ctx, grad):
        (arg,) = ctx.saved_tensors
        return grad.new_zeros(ctx.rows, grad.shape[1]).scatter_(0, arg, grad), None


def segment_max(x: torch.Tensor, segment: torch.Tensor, n: int) -> torch.Tensor:
    """Per-segment maximum of rows x (R, C) -> (n, C); ``segment`` (R,) ascending, every id in
    [0, n) present (runs of rows). The gradient goes to the (first) maximum, as ``torch.max``."""
    offsets = torch.searchsorted(segment, torch.arange(n + 1, dtype=segment.dtype))
    return _SegmentMax.apply(x, offsets)


class PointNet2Encoder(nn.Module):
    """LiDARCap's PointNet++ SSG: (B, N, 3) points (m, centred) -> (B, scaled(1024, width)) global
    descriptor. ``width`` scales every MLP's channels (1.0 = the official [64,64,128], [128,128,256],
    [256,512,1024]); sampling and grouping are unchanged.

    On CPU tensors the encoder runs on the distinct grouped rows only (``dedupe``, default on:
    ``lidarcap.grouping.dedupe_plan``): the same function as the dense path up to float rounding,
    with BatchNorm's batch statistics weighted by each row's repeats."""

    def __init__(self, width: float = 1.0, dedupe: bool = True) -> None:
        super().__init__()
        mlps = [[scaled(c, width) for c in mlp] for mlp in ([64, 64, 128], [128, 128, 256], [256, 512, 1024])]
        self.out_features = mlps[-1][-1]
        self.dedupe = dedupe
        (n1, r1, k1), (n2, r2, k2) = LEVELS
        self.levels = nn.ModuleList(
            [
                SetAbstraction(n1, r1, k1, 0, mlps[0]),
                SetAbstraction(n2, r2, k2, mlps[0][-1], mlps[1]),
                SetAbstraction(None, None, None, mlps[1][-1], mlps[2]),
            ]
        )

    def forward(self, points: torch.Tensor, groups: dict[str, torch.Tensor] | None = None) -> torch.Tensor:
        """points (B, N, 3) -> (B, out_features); ``groups``: the data pipeline's precomputed
        indices (``lidarcap.grouping.group_frames`` keys, leading dimension B) or None."""
        if self.dedupe and points.device.type == "cpu":
            return self._forward_rows(points, groups)
        xyz, features = points, None
        for i, level in enumerate(self.levels):
            g = (groups[f"fps{i + 1}"], groups[f"ball{i + 1}"]) if groups is not None and level.npoint is not None else None
            centres, features = level(xyz, features, g)
            xyz = centres if centres is not None else xyz
        return features.squeeze(1)

    def _forward_rows(self, points: torch.Tensor, groups: dict[str, torch.Tensor] | None) -> torch.Tensor:
        """The dense forward on distinct rows: level 1 on distinct (centre, neighbour) pairs, level 2
        on the distinct level-1 centres, the global level on the distinct level-2 centres."""
        pts = points.detach().numpy()
        g = {k: v.numpy() for k, v in groups.items()} if groups is not None else grouping.group_frames(pts, parallel=True)
        plan = {k: torch.from_numpy(v) for k, v in grouping.dedupe_plan(pts, g).items()}
        for k in ("p1_weight", "p2_weight", "u2_weight"):
            plan[k] = plan[k].to(points.dtype)
        sa1, sa2, top = self.levels
        xyz = points.reshape(-1, 3)
        w1 = sa1.mlp[0].weight.flatten(1)  # (C1, 3): the first layer, applied before the gather
        c1 = xyz.index_select(0, plan["u1_point"])  # (U1, 3) distinct level-1 centres
        rows = gather_diff(xyz @ w1.T, c1 @ w1.T, plan["p1_point"], plan["p1_centre"])
        f1 = _mlp_rows(sa1.mlp[1:], rows, plan["p1_weight"], plan["p1_centre"], len(c1))
        w2 = sa2.mlp[0].weight.flatten(1)  # (C1', 3 + C)
        per_centre = c1 @ w2[:, :3].T + f1 @ w2[:, 3:].T
        c2 = c1.index_select(0, plan["u2_row"])  # (U2, 3) distinct level-2 centres
        rows = gather_diff(per_centre, c2 @ w2[:, :3].T, plan["p2_point"], plan["p2_centre"])
        f2 = _mlp_rows(sa2.mlp[1:], rows, plan["p2_weight"], plan["p2_centre"], len(c2))
        return _mlp_rows(top.mlp, torch.cat([c2, f2], dim=1), plan["u2_weight"], plan["u2_frame"], points.shape[0])
