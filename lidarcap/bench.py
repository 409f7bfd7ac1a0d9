"""``lidarcap bench``: training samples/s (one sample = one T = 16 window) and inference frames/s
of the full model at the official sizes, on random clouds (speed does not depend on the data)."""

from __future__ import annotations

import time

import torch

from simlidar.body import load_body
from lidarcap.data import SEQLEN
from lidarcap.model import LiDARCap, LiDARCapLoss, ModelConfig
from lidarcap.train import TrainOptions, make_optimiser


def _batch(b: int, device: torch.device) -> dict[str, torch.Tensor]:
    g = torch.Generator().manual_seed(0)
    return {
        "points": (0.3 * torch.randn(b, SEQLEN, 512, 3, generator=g)).to(device),
        "pose": (0.2 * torch.randn(b, SEQLEN, 72, generator=g)).to(device),
        "joints": (0.3 * torch.randn(b, SEQLEN, 24, 3, generator=g)).to(device),
    }


def _sync(device: torch.device) -> None:
    if device.type == "cuda":
        torch.cuda.synchronize()


def run_bench(body: str = "open", device: str = "cpu", batch_size: int = 8, steps: int = 3, variant: str = "full",
              width: float = 1.0) -> dict[str, float]:
    """Time ``steps`` training steps and ``steps`` inference batches after one warm-up each."""
    dev = torch.device(device)
    config = ModelConfig(variant=variant, body=body, width=width)
    model = LiDARCap(config).to(dev)
    loss_fn = LiDARCapLoss(load_body(body, device=dev), config)
    opt, _ = make_optimiser(model, TrainOptions())
    batch = _batch(batch_size, dev)
    model.train()
    for i in range(steps + 1):
        if i == 1:
            _sync(dev)
            t0 = time.perf_counter()
        loss, _ = loss_fn(model(batch["points"]), batch)
        opt.zero_grad()
        loss.backward()
        opt.step()
    _sync(dev)
    train_rate = steps * batch_size / (time.perf_counter() - t0)
    model.eval()
    with torch.no_grad():
        for i in range(steps + 1):
            if i == 1:
                _sync(dev)
                t0 = time.perf_counter()
            model(batch["points"])
        _sync(dev)
    infer_rate = steps * batch_size * SEQLEN / (time.perf_counter() - t0)
    return {"train_samples_per_s": train_rate, "train_frames_per_s": train_rate * SEQLEN, "infer_frames_per_s": infer_rate}
