"""PointNet++ single-scale grouping (SSG) encoder in plain, vectorised PyTorch.

Matches the ``pointnet2_ops`` modules the official LiDARCap code uses: farthest-point sampling
starting at point 0, ball query returning the first ``nsample`` neighbours in index order (padded
with the first one found), neighbour coordinates relative to their centre (metres, not divided by
the radius), xyz concatenated to the features, shared 1x1 Conv2d + BatchNorm + ReLU MLPs, max
pooling. Runs on whatever device the input is on (CUDA included); the only Python loop is the one
over FPS iterations, vectorised over all clouds of the batch.
"""

from __future__ import annotations

import torch
import torch.nn as nn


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

    def forward(self, xyz: torch.Tensor, features: torch.Tensor | None) -> tuple[torch.Tensor | None, torch.Tensor]:
        """xyz (B, N, 3) m, features (B, N, C) or None -> (centres (B, S, 3) or None, features (B, S, C'))."""
        if self.npoint is None:
            grouped = xyz.unsqueeze(1)  # (B, 1, N, 3)
            if features is not None:
                grouped = torch.cat([grouped, features.unsqueeze(1)], dim=-1)
            centres = None
        else:
            centres = gather_points(xyz, farthest_point_sample(xyz, self.npoint))
            idx = ball_query(self.radius, self.nsample, xyz, centres)  # (B, S, K)
            grouped = gather_points(xyz, idx) - centres.unsqueeze(2)
            if features is not None:
                grouped = torch.cat([grouped, gather_points(features, idx)], dim=-1)
        h = self.mlp(grouped.permute(0, 3, 1, 2))  # (B, C', S, K)
        return centres, h.max(dim=-1).values.transpose(1, 2)


def scaled(channels: int, width: float) -> int:
    """``channels`` scaled by ``width`` (1.0 = the official size), at least 4."""
    return max(4, int(round(channels * width)))


class PointNet2Encoder(nn.Module):
    """LiDARCap's PointNet++ SSG: (B, N, 3) points (m, centred) -> (B, scaled(1024, width)) global
    descriptor. ``width`` scales every MLP's channels (1.0 = the official [64,64,128], [128,128,256],
    [256,512,1024]); sampling and grouping are unchanged."""

    def __init__(self, width: float = 1.0) -> None:
        super().__init__()
        mlps = [[scaled(c, width) for c in mlp] for mlp in ([64, 64, 128], [128, 128, 256], [256, 512, 1024])]
        self.out_features = mlps[-1][-1]
        self.levels = nn.ModuleList(
            [
                SetAbstraction(256, 0.2, 32, 0, mlps[0]),
                SetAbstraction(128, 0.4, 32, mlps[0][-1], mlps[1]),
                SetAbstraction(None, None, None, mlps[1][-1], mlps[2]),
            ]
        )

    def forward(self, points: torch.Tensor) -> torch.Tensor:
        xyz, features = points, None
        for level in self.levels:
            centres, features = level(xyz, features)
            xyz = centres if centres is not None else xyz
        return features.squeeze(1)
