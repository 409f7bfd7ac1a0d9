"""Weights of the official LiDARCap release (jingyi-zhang/LiDARCap) in our model.

The official ``train.py`` saves ``{"state_dict": Regressor().state_dict()}`` (``.pth``; keys may
carry DataParallel's ``module.`` prefix). Its module tree maps onto ours one to one:

    encoder.SA_modules.{i}.mlps.0.{k}.*   -> encoder.levels.{i}.mlp.{k}.*   (pointnet2_ops shared MLP)
    pose_s1.linear1.* / rnn.* / linear2.*  -> temporal.linear.* / temporal.gru.* / joints_head.*
    pose_s2.A, data_bn.*, edge_importance.{i}, st_gcn_networks.{i}.*, fcn.*
                                           -> ik.A, ik.data_bn.*, ik.edge_importance.{i}, ik.blocks.{i}.*, ik.head.*

The official graph ``A`` must equal ours (max_hop = 1 partition); a checkpoint whose ``A`` differs
is refused. The official weights expect the real SMPL as the SMPL layer (``--body SMPL.pkl``) and
points centred as its loader does; ours centre by the points' centroid (``docs/LIDARCAP.md``).
"""

from __future__ import annotations

import re
from pathlib import Path

import torch

from simlidar.errors import fail
from lidarcap.model import LiDARCap, ModelConfig

FORMAT = "official-lidarcap"
_RULES = (
    (r"^encoder\.SA_modules\.(\d+)\.mlps\.0\.", r"encoder.levels.\1.mlp."),
    (r"^pose_s1\.linear1\.", "temporal.linear."),
    (r"^pose_s1\.rnn\.", "temporal.gru."),
    (r"^pose_s1\.linear2\.", "joints_head."),
    (r"^pose_s2\.st_gcn_networks\.", "ik.blocks."),
    (r"^pose_s2\.fcn\.", "ik.head."),
    (r"^pose_s2\.", "ik."),  # A, data_bn, edge_importance keep their names
)


def is_official(state: object) -> bool:
    """True for a dict that looks like an official checkpoint (``{"state_dict": {...}}`` or a bare state dict)."""
    sd = state.get("state_dict", state) if isinstance(state, dict) else None
    return isinstance(sd, dict) and any(str(k).removeprefix("module.").startswith("pose_s1.") for k in sd)


def official_name(name: str) -> str:
    """Our parameter name for an official one (``module.`` stripped); unchanged when no rule applies."""
    name = name.removeprefix("module.")
    for pattern, repl in _RULES:
        new, n = re.subn(pattern, repl, name)
        if n:
            return new
    return name


def from_official(state_dict: dict[str, torch.Tensor], model: torch.nn.Module) -> dict[str, torch.Tensor]:
    """The official state dict renamed to ``model``'s names; every tensor must land on one of
    ours with the same shape, and every one of ours must be filled."""
    ours = model.state_dict()
    out: dict[str, torch.Tensor] = {}
    for key, value in state_dict.items():
        name = official_name(key)
        if name not in ours:
            raise fail("official checkpoint", key, f"a tensor of the official Regressor (no counterpart {name!r} here)")
        if tuple(ours[name].shape) != tuple(value.shape):
            raise fail("official checkpoint", key, f"shape {tuple(ours[name].shape)}, got {tuple(value.shape)} (official sizes need width 1.0)")
        out[name] = value
    missing = sorted(set(ours) - set(out))
    if missing:
        raise fail("official checkpoint", missing[0], "present (the checkpoint lacks this tensor of the official model)")
    if "ik.A" in out and not torch.allclose(out["ik.A"].float(), ours["ik.A"].float(), atol=1e-6):
        raise fail("official checkpoint", "pose_s2.A", "the official max_hop = 1 graph (this checkpoint's differs)")
    return out


def official_checkpoint_state(path: str | Path, raw: dict, body: str = "open") -> dict:
    """A checkpoint dict in our format (see ``lidarcap.checkpoint``) for an official ``.pth``'s contents."""
    config = ModelConfig(body=body)
    model = LiDARCap(config)
    sd = raw.get("state_dict", raw)
    weights = from_official({k: torch.as_tensor(v) for k, v in sd.items()}, model)
    return {"format": FORMAT, "config": config.to_dict(), "model": weights, "epoch": -1, "source": str(path)}
