"""LiDARCap (Li et al., CVPR 2022): PointNet++ -> bi-GRU joints -> ST-GCN 6D rotations -> SMPL joints.

Input: point-cloud windows (B, T, N, 3), metres, each frame centred on its observed points'
centroid (see ``lidarcap.data``). Outputs, in the same centred sensor frame: stage-1 joints
(B, T, 24, 3) and, for the full variant, local SMPL rotations (B, T, 24, 3, 3). The SMPL layer is
``simlidar.body`` (beta = 0, no translation); it is not part of the model's weights.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import torch
import torch.nn as nn
import torch.nn.functional as F

from simlidar.body.rotations import axis_angle_to_matrix, rotation_6d_to_matrix
from lidarcap.data import JOINT_CONVENTIONS, joints_of
from lidarcap.pointnet2 import PointNet2Encoder, scaled
from lidarcap.stgcn import STGCN

VARIANTS = ("full", "pgru")


@dataclass
class ModelConfig:
    """What defines a trained model (stored in every checkpoint).

    variant: "full" (P++/ST-GCN, the paper's method) or "pgru" (P++/GRU: joints only, no ST-GCN).
    smpl_joint_loss: include MSE(SMPL joints) (the paper's L_J_SMPL; off = its ablation).
    predict_trans: add a head regressing the pelvis position relative to the points' centroid.
    body: the SMPL layer, "open" or a path to an SMPL .pkl/.npz (see ``simlidar.body.load_body``).
    width: channel multiplier of PointNet++, the 1024-d frame feature, the GRU and ST-GCN (1.0 =
        the official sizes; e.g. 0.25 for quick CPU runs). Not in the paper.
    dropout: the dropout of the frame-feature layer and of ST-GCN blocks 2 and 3 (official 0.5;
        0 helps a small model fit a small set quickly).
    joints: the joints of the targets, the SMPL-joint loss and the metrics: "regressed" (SMPL's
        ``J_regressor`` x posed vertices, beta = 0: the official ``full_joints``) or "fk" (the
        forward-kinematics skeleton; up to ~70 mm apart on the open body, shoulders worst).
    """

    variant: str = "full"
    smpl_joint_loss: bool = True
    predict_trans: bool = False
    body: str = "open"
    width: float = 1.0
    dropout: float = 0.5
    joints: str = "regressed"

    def to_dict(self) -> dict:
        return asdict(self)


class TemporalJoints(nn.Module):
    """Per-frame features (official 1024-d) -> Linear n_hidden + Dropout 0.5 + ReLU -> 2-layer bi-GRU
    -> (B, T, 2 n_hidden) (official 2048)."""

    def __init__(self, n_in: int = 1024, n_hidden: int = 1024, dropout: float = 0.5):
        super().__init__()
        self.linear = nn.Linear(n_in, n_hidden)
        self.dropout = nn.Dropout(dropout)
        self.gru = nn.GRU(n_hidden, n_hidden, num_layers=2, batch_first=True, bidirectional=True)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.gru(F.relu(self.dropout(self.linear(x))))[0]


class LiDARCap(nn.Module):
    def __init__(self, config: ModelConfig | None = None):
        super().__init__()
        self.config = config or ModelConfig()
        if self.config.variant not in VARIANTS:
            raise ValueError(f"variant must be one of {VARIANTS}, got {self.config.variant!r}")
        if self.config.joints not in JOINT_CONVENTIONS:
            raise ValueError(f"joints must be one of {JOINT_CONVENTIONS}, got {self.config.joints!r}")
        w = float(self.config.width)
        if not w > 0:
            raise ValueError(f"width must be positive, got {w!r}")
        self.encoder = PointNet2Encoder(w)
        feat, hidden = self.encoder.out_features, scaled(1024, w)
        self.temporal = TemporalJoints(feat, hidden, self.config.dropout)
        self.joints_head = nn.Linear(2 * hidden, 24 * 3)
        gcn = (scaled(256, w), scaled(128, w), scaled(64, w))
        self.ik = STGCN(3 + feat, channels=gcn, dropout=self.config.dropout) if self.config.variant == "full" else None
        self.trans_head = nn.Linear(2 * hidden, 3) if self.config.predict_trans else None

    def forward(self, points: torch.Tensor, groups: dict[str, torch.Tensor] | None = None) -> dict[str, torch.Tensor]:
        """points (B, T, N, 3) centred metres -> {"joints", ["rotmats"], ["pelvis_offset"]}.

        ``groups``: PointNet++'s sampling and grouping indices precomputed per frame by the data
        pipeline (``lidarcap.grouping`` keys, (B, T, ...)); None computes them here.
        """
        b, t, n, _ = points.shape
        flat = {k: v.reshape(b * t, *v.shape[2:]) for k, v in groups.items()} if groups is not None else None
        feat = self.encoder(points.reshape(b * t, n, 3), flat).reshape(b, t, -1)  # (B, T, 1024 at width 1)
        hidden = self.temporal(feat)  # (B, T, 2048 at width 1)
        joints = self.joints_head(hidden).reshape(b, t, 24, 3)
        out = {"joints": joints}
        if self.ik is not None:
            nodes = torch.cat([joints, feat.unsqueeze(2).expand(-1, -1, 24, -1)], dim=-1)  # (B, T, 24, 3 + 1024)
            out["rotmats"] = rotation_6d_to_matrix(self.ik(nodes))  # (B, T, 24, 3, 3)
        if self.trans_head is not None:
            out["pelvis_offset"] = self.trans_head(hidden)  # (B, T, 3): pelvis minus points' centroid, m
        return out


def smpl_joints(body: nn.Module, rotmats: torch.Tensor, convention: str = "regressed") -> torch.Tensor:
    """Joints (..., 24, 3) of the SMPL layer with beta = 0, no translation, from rotmats (..., 24, 3, 3)
    (``lidarcap.data.joints_of``: regressed by default, as the official loss)."""
    lead = rotmats.shape[:-3]
    return joints_of(body, rotmats.reshape(-1, 24, 3, 3), convention).reshape(*lead, 24, 3)


class LiDARCapLoss(nn.Module):
    """Unweighted sum of MSE(rotmats) + MSE(SMPL joints) + MSE(stage-1 joints) (+ MSE(pelvis offset)).

    ``batch`` holds "pose" (B, T, 72) axis-angle, "joints" (B, T, 24, 3) targets (beta = 0, no
    translation, in ``config.joints``) and, with the trans head, "pelvis_offset" (B, T, 3).
    """

    def __init__(self, body: nn.Module, config: ModelConfig):
        super().__init__()
        self.body = body
        self.config = config

    def forward(self, pred: dict[str, torch.Tensor], batch: dict[str, torch.Tensor]) -> tuple[torch.Tensor, dict[str, float]]:
        gt_joints = batch["joints"]
        parts = {"loss_joints": F.mse_loss(pred["joints"], gt_joints)}
        if "rotmats" in pred:
            gt_rot = axis_angle_to_matrix(batch["pose"].reshape(*batch["pose"].shape[:2], 24, 3))
            parts["loss_rotmats"] = F.mse_loss(pred["rotmats"], gt_rot)
            if self.config.smpl_joint_loss:
                parts["loss_smpl_joints"] = F.mse_loss(smpl_joints(self.body, pred["rotmats"], self.config.joints), gt_joints)
        if "pelvis_offset" in pred:
            parts["loss_pelvis"] = F.mse_loss(pred["pelvis_offset"], batch["pelvis_offset"])
        total = sum(parts.values())
        return total, {k: float(v.detach()) for k, v in parts.items()}
