"""Posed open-body meshes per second (CPU, no autograd) at batch 1 and 64, vs the 2,000/s target."""

from __future__ import annotations

import argparse
import time

TARGET_MESHES_PER_S = 2000.0  # at batch 64 on 2 cores


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--body", default="open", help="body name or SMPL .pkl/.npz path")
    parser.add_argument("--seconds", type=float, default=2.0, help="time spent per batch size")
    parser.add_argument("--threads", default="1,all", help="torch intra-op thread counts to time, e.g. 1,2 ('all' = torch's default; default 1,all)")


def _rate(body, batch: int, seconds: float) -> float:
    # lazy: loads when the command runs (--help imports only numpy)
    import torch

    g = torch.Generator().manual_seed(0)
    pose = 0.3 * torch.randn(batch, 72, generator=g)
    betas = torch.randn(batch, body.num_betas, generator=g)
    trans = torch.randn(batch, 3, generator=g)
    with torch.no_grad():
        body(pose, betas, trans)  # warm-up
        n, t0 = 0, time.perf_counter()
        while time.perf_counter() - t0 < seconds:
            body(pose, betas, trans)
            n += batch
    return n / (time.perf_counter() - t0)


def run(args: argparse.Namespace) -> int:
    # lazy: loads when the command runs (--help imports only numpy)
    import torch

    from simlidar.body import load_body

    body = load_body(args.body)
    default = torch.get_num_threads()
    counts = [default if c == "all" else int(c) for c in str(args.threads).split(",")]
    print(f"body {args.body}: {body.num_vertices} vertices, float32, no autograd")
    print(f"{'threads':>7} {'batch':>5}  {'meshes/s':>10}  {'vs target':>9}")
    best = 0.0
    for th in dict.fromkeys(counts):
        torch.set_num_threads(th)
        rates = {b: _rate(body, b, args.seconds) for b in (1, 64)}
        best = max(best, rates[64])
        for b, r in rates.items():
            print(f"{th:>7} {b:>5}  {r:>10.0f}  {r / TARGET_MESHES_PER_S:>8.2f}x")
    torch.set_num_threads(default)
    print(f"best at batch 64: {best:.0f} meshes/s = {best / TARGET_MESHES_PER_S:.2f}x the {TARGET_MESHES_PER_S:.0f}/s target"
          " (on a loaded machine, more threads can be slower: OpenMP waits on a busy core)")
    return 0
