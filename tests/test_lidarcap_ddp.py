"""`lidarcap train` under torchrun: one DistributedDataParallel training on two CPU processes (gloo).

What is checked: rank 0 alone writes one run folder; the checkpoint records world_size 2 and has
the bare module's keys; the log has one row per epoch; each rank takes ceil(windows / 2 / batch)
steps, as many as one process with twice the batch; --resume under torchrun continues last.pt,
and a single process continues a DDP checkpoint. And the property DDP rests on, through the real
model and loss: the gradient averaged over two ranks' half-batches is the full batch's gradient
(in eval mode: training-mode BatchNorm normalises each process's batch by its own statistics,
which DDP does not synchronise, so there the halves differ from the whole by construction).
"""

from __future__ import annotations

import csv
import math
import os
import socket
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from simlidar.body import load_body
from lidarcap.checkpoint import load_checkpoint
from lidarcap.model import ModelConfig
from lidarcap.synthetic import write_stick_body, write_synthetic_lidarcap
from lidarcap.train import TrainOptions, train

pytestmark = pytest.mark.slow  # two torchrun launches of two processes each, and a spawned pair: ~40 s on 2 cores

WINDOWS = 7  # odd: the sampler pads rank 1's shard with a repeat, so both ranks take the same steps
BATCH = 2  # per process


def _tiny_data(tmp_path: Path, windows: int = WINDOWS) -> tuple[Path, Path]:
    """A stick body and a LiDARCap folder: ``windows`` training windows, one 16-frame test sequence."""
    body_path = write_stick_body(tmp_path / "stick.npz")
    body = load_body(body_path)
    data = tmp_path / "data"
    write_synthetic_lidarcap(data / "lidarcap_train.hdf5", body, frames_per_seq=(16 * windows,), seed=1)
    write_synthetic_lidarcap(data / "lidarcap_test.hdf5", body, frames_per_seq=(16,), seed=2)
    return body_path, data


def _torchrun(args: list[str], cwd: Path) -> subprocess.CompletedProcess:
    """``torchrun --standalone --nproc-per-node 2 lidarcap train ARGS`` (gloo on the CPU)."""
    env = {k: v for k, v in os.environ.items() if k not in ("RANK", "WORLD_SIZE", "LOCAL_RANK", "MASTER_ADDR", "MASTER_PORT")}
    cmd = [sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc-per-node", "2",
           "-m", "lidarcap.cli", "train", *args]  # fmt: skip
    p = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    return p


def _log_rows(run: Path) -> list[dict]:
    with open(run / "log.csv", newline="") as f:
        return list(csv.DictReader(f))


def _steps(ckpt: dict) -> int:
    """Optimiser steps taken (Adam's step count of the first parameter)."""
    return int(ckpt["optimizer"]["state"][0]["step"])


def test_torchrun_trains_one_model_on_two_processes_and_resumes(tmp_path):
    body_path, data = _tiny_data(tmp_path)
    run = tmp_path / "run"
    flags = ["--data", str(data), "--out", str(run), "--variant", "pgru", "--width", "0.1", "--dropout", "0",
             "--batch-size", str(BATCH), "--body", str(body_path), "--no-space-check"]  # fmt: skip
    p = _torchrun([*flags, "--epochs", "1"], tmp_path)
    assert p.stdout.count("checkpoint:") == 1 and p.stdout.count("recipe official:") == 1  # rank 0 alone speaks

    assert sorted(x.name for x in tmp_path.iterdir() if x.is_dir()) == ["data", "run"]
    assert sorted(x.relative_to(tmp_path) for x in tmp_path.rglob("*.pt")) == [Path("run/best.pt"), Path("run/last.pt")]
    assert not list(run.glob(".*.tmp*"))  # no temporaries of a second writer
    ckpt = load_checkpoint(run / "last.pt")
    assert ckpt["train_options"]["world_size"] == 2 and ckpt["epoch"] == 0
    assert not any(k.startswith("module.") for k in ckpt["model"])  # the bare module: interchangeable checkpoints
    assert len(ckpt["log"]) == 1 and [r["epoch"] for r in _log_rows(run)] == ["1"]
    assert (run / "curves.png").is_file() and (run / "data_manifest.json").is_file()
    # each rank's shard: ceil(7 / 2) = 4 windows, 2 steps of batch 2 (two independent trainings: 4 steps each)
    per_rank = math.ceil(WINDOWS / 2 / BATCH)
    assert _steps(ckpt) == per_rank == 2

    # differential: one process with the union batch (2 x 2) takes as many steps
    single = tmp_path / "single"
    config = ModelConfig(variant="pgru", width=0.1, dropout=0.0, body=str(body_path))
    train(data, single, config, TrainOptions(epochs=1, batch_size=2 * BATCH), space_check=False)
    one = load_checkpoint(single / "last.pt")
    assert _steps(one) == _steps(ckpt) and one["train_options"]["world_size"] == 1
    assert set(one["model"]) == set(ckpt["model"])

    # --resume under torchrun: every rank loads last.pt and the run goes on from epoch 2
    _torchrun([*flags, "--epochs", "2", "--resume"], tmp_path)
    ckpt = load_checkpoint(run / "last.pt")
    assert ckpt["epoch"] == 1 and len(ckpt["log"]) == 2 and [r["epoch"] for r in _log_rows(run)] == ["1", "2"]
    assert _steps(ckpt) == 2 * per_rank and ckpt["train_options"]["world_size"] == 2

    # and a single process continues the DDP run's checkpoint (world_size is where it runs, not the run's)
    train(data, run, config, TrainOptions(epochs=3, resume=True), space_check=False)
    ckpt = load_checkpoint(run / "last.pt")
    assert ckpt["epoch"] == 2 and ckpt["train_options"]["world_size"] == 1 and ckpt["train_options"]["batch_size"] == BATCH
    assert _steps(ckpt) == 2 * per_rank + math.ceil(WINDOWS / BATCH)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _rank_step(rank: int, world: int, port: int, data: str, body_path: str, out: str) -> None:
    """One rank: join the group (lidarcap.distributed, as train does), one DDP step on its half of
    4 windows through LiDARCap and LiDARCapLoss in eval mode; save its gradients and new weights."""
    os.environ.update(RANK=str(rank), WORLD_SIZE=str(world), LOCAL_RANK=str(rank),
                      MASTER_ADDR="127.0.0.1", MASTER_PORT=str(port))  # what torchrun sets
    from lidarcap import distributed

    ctx, device = distributed.setup("cpu")
    try:
        model, loss_fn, batch, opt = _toy_step_parts(data, body_path)
        half = 4 // world
        part = {k: v[rank * half : (rank + 1) * half] for k, v in batch.items()}
        _step(distributed.wrap(model, device), loss_fn, part, opt)
        grads = {n: p.grad.clone() for n, p in model.named_parameters()}
        shard = list(distributed.sampler(range(5), seed=0))
        reduced = distributed.reduce_epoch({"loss": rank + 1.0, "loss_joints": 10.0 * rank}, rank + 1, float(rank), device)
        torch.save({"grads": grads, "params": dict(model.state_dict()), "shard": shard, "ctx": ctx, "reduced": reduced},
                   Path(out) / f"rank{rank}.pt")  # fmt: skip
    finally:
        distributed.teardown()


def _toy_step_parts(data: str, body_path: str):
    """The real model (seeded as train seeds it), loss, optimiser and a batch of 4 windows."""
    from torch.utils.data import default_collate

    from lidarcap.data import LiDARCapWindows
    from lidarcap.model import LiDARCap, LiDARCapLoss
    from lidarcap.train import make_optimiser

    torch.manual_seed(0)
    config = ModelConfig(variant="pgru", width=0.1, dropout=0.0, body=body_path)
    body = load_body(body_path)
    windows = LiDARCapWindows(Path(data) / "lidarcap_train.hdf5", body, groups=True)
    batch = default_collate([windows[i] for i in range(4)])
    model = LiDARCap(config)
    opt, _ = make_optimiser(model, TrainOptions(lr=1e-3))
    return model, LiDARCapLoss(body, config), batch, opt


def _step(net, loss_fn, batch, opt) -> None:
    from lidarcap.grouping import GROUP_KEYS

    net.eval()  # BatchNorm on its running statistics: every window's loss is its own
    loss, _ = loss_fn(net(batch["points"], {k: batch[k] for k in GROUP_KEYS}), batch)
    opt.zero_grad(set_to_none=True)
    loss.backward()
    opt.step()


def test_ddp_gradient_on_two_half_batches_is_the_full_batch_gradient(tmp_path):
    import torch.multiprocessing as mp

    body_path, data = _tiny_data(tmp_path, windows=5)
    mp.spawn(_rank_step, args=(2, _free_port(), str(data), str(body_path), str(tmp_path)), nprocs=2, join=True)
    ranks = [torch.load(tmp_path / f"rank{r}.pt", weights_only=False) for r in range(2)]

    model, loss_fn, batch, opt = _toy_step_parts(str(data), str(body_path))  # one process, the union batch
    _step(model, loss_fn, batch, opt)
    for r in ranks:
        for name, p in model.named_parameters():
            torch.testing.assert_close(r["grads"][name], p.grad, rtol=1e-4, atol=1e-7, msg=name)
        for name, v in model.state_dict().items():
            torch.testing.assert_close(r["params"][name], v, rtol=1e-5, atol=1e-7, msg=name)

    assert [r["ctx"].rank for r in ranks] == [0, 1] and all(r["ctx"].world_size == 2 for r in ranks)
    # the sampler: one shuffle shared by the ranks, 5 windows in shards of 3 (one repeat), all covered
    shards = [r["shard"] for r in ranks]
    assert len(shards[0]) == len(shards[1]) == 3 and set(shards[0]) | set(shards[1]) == set(range(5))
    # an epoch's figures: sums added, seconds of the slowest rank, the same on every rank
    for r in ranks:
        assert r["reduced"] == ({"loss": 3.0, "loss_joints": 10.0}, 3, 1.0)
