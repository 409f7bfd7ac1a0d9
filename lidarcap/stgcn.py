"""ST-GCN (Yan et al., AAAI 2018) on the SMPL kinematic tree, as LiDARCap's inverse-kinematics solver.

Spatial-configuration partition with max hop 1 and the pelvis as centre (hop distances capped
at 1, exactly as the official graph), temporal kernel 5,
blocks 1027->256 (no residual), 256->128 and 128->64 (dropout 0.5), learnable edge importance,
then a 1x1 conv to 6D rotations per joint.
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn as nn

SMPL_PARENTS = (-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 20, 21)


def hop_distance(parents: tuple[int, ...] = SMPL_PARENTS, max_hop: int = 1) -> np.ndarray:
    """(V, V) hop distances on the tree, **capped**: pairs more than ``max_hop`` hops apart are
    ``inf`` (the ST-GCN reference rule the official LiDARCap graph uses, with max_hop = 1)."""
    v = len(parents)
    a = np.eye(v, dtype=np.int64)
    for child, parent in enumerate(parents):
        if parent >= 0:
            a[child, parent] = a[parent, child] = 1
    hop = np.full((v, v), np.inf)
    reach = np.eye(v, dtype=np.int64)
    for d in range(max_hop + 1):  # reach = nodes within d hops (self-links make it cumulative)
        hop[(reach > 0) & np.isinf(hop)] = d
        reach = reach @ a
    return hop


def spatial_partition_adjacency(parents: tuple[int, ...] = SMPL_PARENTS, max_hop: int = 1, centre: int = 0) -> np.ndarray:
    """(3, V, V) adjacency of the spatial-configuration partition, as the official LiDARCap graph.

    Column-normalised adjacency of all pairs within ``max_hop`` (A D^-1), split by comparing each
    pair's (capped) hop distance to the centre (joint 0, the pelvis): entry [k, j, i] weights node
    j's contribution to node i. k = 0: the node itself; k = 1: neighbours j farther from the centre
    than i, and neighbours at the same distance; k = 2: neighbours nearer to it. Because distances
    beyond ``max_hop`` are inf, two joints both more than one hop from the pelvis count as "same
    distance" (k = 1), and a joint one hop away sees every farther neighbour as "farther".
    """
    hop = hop_distance(parents, max_hop)
    adj = (hop <= max_hop).astype(np.float64)
    norm = adj / adj.sum(0, keepdims=True)  # A @ D^-1 (every column has its self-link)
    dj = hop[:, centre][:, None]  # distance of node j (rows) to the centre
    di = hop[:, centre][None, :]  # distance of node i (columns)
    near = hop == 1
    same_or_farther = near & ((dj == di) | (dj > di))
    return np.stack([np.where(hop == 0, norm, 0.0), np.where(same_or_farther, norm, 0.0),
                     np.where(near & (dj < di), norm, 0.0)]).astype(np.float32)  # fmt: skip


class GraphConv(nn.Module):
    """x (N, C, T, V) -> sum_k (W_k x) A_k."""

    def __init__(self, c_in: int, c_out: int, k: int):
        super().__init__()
        self.k = k
        self.conv = nn.Conv2d(c_in, c_out * k, kernel_size=1)

    def forward(self, x: torch.Tensor, a: torch.Tensor) -> torch.Tensor:
        n, _, t, v = x.shape
        x = self.conv(x).view(n, self.k, -1, t, v)
        return torch.einsum("nkctv,kvw->nctw", x, a).contiguous()


class STGCNBlock(nn.Module):
    def __init__(self, c_in: int, c_out: int, k: int, t_kernel: int, dropout: float = 0.0, residual: bool = True):
        super().__init__()
        self.gcn = GraphConv(c_in, c_out, k)
        self.tcn = nn.Sequential(
            nn.BatchNorm2d(c_out),
            nn.ReLU(inplace=True),
            nn.Conv2d(c_out, c_out, (t_kernel, 1), padding=((t_kernel - 1) // 2, 0)),
            nn.BatchNorm2d(c_out),
            nn.Dropout(dropout),
        )
        if not residual:
            self.residual = None
        elif c_in == c_out:
            self.residual = nn.Identity()
        else:
            self.residual = nn.Sequential(nn.Conv2d(c_in, c_out, 1), nn.BatchNorm2d(c_out))
        self.relu = nn.ReLU(inplace=True)

    def forward(self, x: torch.Tensor, a: torch.Tensor) -> torch.Tensor:
        y = self.tcn(self.gcn(x, a))
        if self.residual is not None:
            y = y + self.residual(x)
        return self.relu(y)


class STGCN(nn.Module):
    """(B, T, 24, C_in) joint features -> (B, T, 24, 6) 6D rotations. ``channels``: the three
    blocks' widths (official 256, 128, 64)."""

    def __init__(self, in_channels: int = 3 + 1024, t_kernel: int = 5, channels: tuple[int, int, int] = (256, 128, 64),
                 dropout: float = 0.5):
        super().__init__()
        a = torch.from_numpy(spatial_partition_adjacency())
        self.register_buffer("A", a)
        k, v = a.shape[0], a.shape[1]
        c1, c2, c3 = channels
        self.data_bn = nn.BatchNorm1d(in_channels * v)
        self.blocks = nn.ModuleList(
            [
                STGCNBlock(in_channels, c1, k, t_kernel, residual=False),
                STGCNBlock(c1, c2, k, t_kernel, dropout=dropout),
                STGCNBlock(c2, c3, k, t_kernel, dropout=dropout),
            ]
        )
        self.edge_importance = nn.ParameterList([nn.Parameter(torch.ones_like(a)) for _ in self.blocks])
        self.head = nn.Conv2d(c3, 6, kernel_size=1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        b, t, v, c = x.shape
        x = self.data_bn(x.permute(0, 2, 3, 1).reshape(b, v * c, t))
        x = x.reshape(b, v, c, t).permute(0, 2, 3, 1)  # (B, C, T, V)
        for block, importance in zip(self.blocks, self.edge_importance):
            x = block(x, self.A * importance)
        return self.head(x).permute(0, 2, 3, 1)  # (B, T, V, 6)
