"""Checkpoints: one ``torch.save`` dict written atomically (model, optimiser, scheduler, epoch, config,
mean training pose), and the model rebuilt from one. The official release's ``.pth`` files
(``{"state_dict": Regressor.state_dict()}``) load too (``lidarcap.official``)."""

from __future__ import annotations

from pathlib import Path

import torch

from simlidar.atomic import atomic_path
from simlidar.errors import fail
from lidarcap.model import LiDARCap, ModelConfig
from lidarcap.official import FORMAT as OFFICIAL_FORMAT
from lidarcap.official import is_official, official_checkpoint_state

FORMAT = "lidarcap-checkpoint/1"


def save_checkpoint(path: str | Path, state: dict) -> None:
    """Write ``state`` (plus the format tag) to ``path`` atomically."""
    with atomic_path(path, suffix=".pt") as tmp:
        torch.save({"format": FORMAT, **state}, tmp)


def load_checkpoint(path: str | Path, map_location: str | torch.device = "cpu") -> dict:
    """Read a checkpoint written by ``save_checkpoint`` or fail naming the file."""
    path = Path(path)
    if not path.is_file():
        raise fail(str(path), None, "a lidarcap checkpoint (.pt) file (not found)")
    try:
        state = torch.load(path, map_location=map_location, weights_only=False)
    except Exception as e:  # torch raises many types for a damaged file
        raise fail(str(path), None, f"a readable lidarcap checkpoint ({type(e).__name__}: {e})") from None
    if isinstance(state, dict) and "format" not in state and is_official(state):
        return official_checkpoint_state(path, state)  # the official release's {"state_dict": ...}
    if not isinstance(state, dict) or state.get("format") not in (FORMAT, OFFICIAL_FORMAT):
        raise fail(str(path), "format", f"{FORMAT!r} or the official LiDARCap release's state dict (not a lidarcap checkpoint)")
    return state


def model_from_checkpoint(state: dict, device: str | torch.device = "cpu") -> LiDARCap:
    """The model of a checkpoint, weights loaded, in eval mode on ``device``."""
    model = LiDARCap(ModelConfig(**state["config"]))
    model.load_state_dict(state["model"])
    return model.to(device).eval()
