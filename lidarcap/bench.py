"""``lidarcap bench``: training windows/s (one sample = one T = 16 window) and inference frames/s,
with PointNet++'s sampling and grouping done three ways in the same run:

- ``reference``: the torch functions of ``lidarcap.pointnet2`` inside every step and the dense
  grouped rows (what the CUDA path runs);
- ``compiled``: the numba kernels (``lidarcap.grouping``) inside every step and the distinct rows
  only (training with augmentation computes the indices per window in the data pipeline: the
  same cost, moved there);
- ``pipeline``: indices given by the data pipeline, as training without augmentation gets them
  after its first epoch (each window's indices computed once and kept), distinct rows only.

Clouds are the 512-point fill of a person's returns (``n`` points drawn per frame, repeated in
place as the official fill), so the kernels see the ties real data has. Page faults per step
(``ru_minflt``) show the allocator's churn; CPU seconds per training step (all of the process's
threads) compare runs on a shared machine, where windows/s follow the other processes' load.
"""

from __future__ import annotations

import resource
import time

import numpy as np
import torch

from simlidar.body import load_body
from lidarcap.data import SEQLEN
from lidarcap.grouping import group_frames
from lidarcap.model import LiDARCap, LiDARCapLoss, ModelConfig
from lidarcap.pointnet2 import reference_groups
from lidarcap.train import TrainOptions, make_optimiser

MODES = ("reference", "compiled", "pipeline")


def filled_clouds(frames: int, seed: int = 0, returns: tuple[int, int] = (40, 400)) -> np.ndarray:
    """(frames, 512, 3) float32 clouds: a person-sized Gaussian blob of U(returns) points per
    frame, filled to 512 by the official in-place repeat, centred on the centroid."""
    rng = np.random.default_rng(seed)
    out = np.empty((frames, 512, 3), np.float32)
    for f in range(frames):
        n = int(rng.integers(*returns))
        pts = rng.normal(size=(n, 3)) * (0.2, 0.15, 0.45)
        rep = np.repeat(pts, 512 // n, axis=0)
        rep = np.concatenate([rep, rep[: 512 - len(rep)]])
        out[f] = rep - rep.mean(0)
    return out


def _batch(b: int, device: torch.device) -> dict[str, torch.Tensor]:
    g = torch.Generator().manual_seed(0)
    return {
        "points": torch.from_numpy(filled_clouds(b * SEQLEN)).reshape(b, SEQLEN, 512, 3).to(device),
        "pose": (0.2 * torch.randn(b, SEQLEN, 72, generator=g)).to(device),
        "joints": (0.3 * torch.randn(b, SEQLEN, 24, 3, generator=g)).to(device),
    }


def _sync(device: torch.device) -> None:
    if device.type == "cuda":
        torch.cuda.synchronize()


def _groups(mode: str, points: torch.Tensor, cached: dict | None) -> dict[str, torch.Tensor] | None:
    b, t = points.shape[:2]
    if mode == "pipeline":
        return cached
    if mode == "reference":
        g = reference_groups(points.reshape(b * t, *points.shape[2:]))
        return {k: v.reshape(b, t, *v.shape[1:]) for k, v in g.items()}
    return None  # compiled: the model runs the kernels on its CPU tensors


def run_bench(body: str = "open", device: str = "cpu", batch_size: int = 8, steps: int = 3, variant: str = "full",
              width: float = 1.0, modes: tuple[str, ...] = MODES) -> dict[str, dict[str, float]]:
    """Per mode: training windows/s, frames/s, page faults and CPU seconds per step over ``steps`` steps, and
    inference frames/s, each after one warm-up step."""
    dev = torch.device(device)
    config = ModelConfig(variant=variant, body=body, width=width)
    torch.manual_seed(0)
    model = LiDARCap(config).to(dev)
    loss_fn = LiDARCapLoss(load_body(body, device=dev), config)
    opt, _ = make_optimiser(model, TrainOptions())
    batch = _batch(batch_size, dev)
    flat = batch["points"].reshape(-1, 512, 3).cpu().numpy()
    cached = {k: torch.from_numpy(v).reshape(batch_size, SEQLEN, *v.shape[1:]).to(dev)
              for k, v in group_frames(flat, parallel=True).items()}  # fmt: skip
    results = {}
    for mode in modes:
        if mode == "compiled" and dev.type != "cpu":
            continue
        model.encoder.dedupe = mode != "reference"  # the reference: the dense rows of the torch layers
        model.train()
        for i in range(steps + 1):
            if i == 1:
                _sync(dev)
                t0, faults0 = time.perf_counter(), resource.getrusage(resource.RUSAGE_SELF).ru_minflt
                cpu0 = time.process_time()
            loss, _ = loss_fn(model(batch["points"], _groups(mode, batch["points"], cached)), batch)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
        _sync(dev)
        train_s = time.perf_counter() - t0
        cpu_s = (time.process_time() - cpu0) / steps
        faults = (resource.getrusage(resource.RUSAGE_SELF).ru_minflt - faults0) / steps
        model.eval()
        with torch.no_grad():
            for i in range(steps + 1):
                if i == 1:
                    _sync(dev)
                    t0 = time.perf_counter()
                model(batch["points"], _groups(mode, batch["points"], cached))
            _sync(dev)
        infer_s = time.perf_counter() - t0
        rate = steps * batch_size / train_s
        results[mode] = {"train_samples_per_s": rate, "train_frames_per_s": rate * SEQLEN, "page_faults_per_step": faults,
                         "train_cpu_s_per_step": cpu_s, "infer_frames_per_s": steps * batch_size * SEQLEN / infer_s}  # fmt: skip
    return results
