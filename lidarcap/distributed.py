"""Training on several processes: ``torchrun`` launches ``lidarcap train`` once per device (and per
node), and these helpers turn that into one DistributedDataParallel training (docs/LIDARCAP.md,
"Training on several processes or machines").

Nothing here is home-made: torchrun's environment (``RANK``, ``WORLD_SIZE``, ``LOCAL_RANK``,
``MASTER_ADDR``/``MASTER_PORT``) feeds ``torch.distributed.init_process_group`` (gloo for CPU
devices, NCCL for CUDA devices, one device a process: ``cuda:LOCAL_RANK``), the model is wrapped in
``torch.nn.parallel.DistributedDataParallel`` (which broadcasts rank 0's parameters at
construction and averages the gradients every step) and the training windows are sharded by
``torch.utils.data.distributed.DistributedSampler``. Without torchrun's variables every helper is
the identity (one process, no process group), so a single-process run is the same as before.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import torch
import torch.distributed as dist
from torch.nn.parallel import DistributedDataParallel
from torch.utils.data import Dataset
from torch.utils.data.distributed import DistributedSampler

from simlidar.errors import fail


@dataclass(frozen=True)
class Context:
    """Where this process stands: ``launched`` when torchrun (or another ``env://`` launcher) started
    it, its global ``rank``, its ``local_rank`` on its node and the ``world_size`` (processes in all)."""

    launched: bool = False
    rank: int = 0
    local_rank: int = 0
    world_size: int = 1

    @property
    def main(self) -> bool:
        """Rank 0: the one process that writes checkpoints and logs and shows progress."""
        return self.rank == 0


def context() -> Context:
    """This process's place from the environment torchrun sets (``RANK`` and ``WORLD_SIZE``; also
    ``torch.distributed.is_torchelastic_launched``); a plain single process without them."""
    env = os.environ
    if not (dist.is_torchelastic_launched() or ("RANK" in env and "WORLD_SIZE" in env)):
        return Context()
    rank = int(env.get("RANK", 0))
    return Context(True, rank, int(env.get("LOCAL_RANK", rank)), int(env.get("WORLD_SIZE", 1)))


def setup(device: str) -> tuple[Context, torch.device]:
    """Join the process group when launched by torchrun and return (context, this process's device).

    ``device`` is what the user asked for: a CPU device trains with gloo; a CUDA device (``cuda``,
    ``cuda:1``, ...) trains with NCCL on ``cuda:LOCAL_RANK`` (one GPU a process, whatever index was
    asked). Not launched: no process group, ``torch.device(device)`` as given."""
    ctx = context()
    dev = torch.device(device)
    if not ctx.launched:
        return ctx, dev
    if dev.type not in ("cpu", "cuda"):
        raise fail("--device", None, f"cpu or cuda under torchrun (gloo or NCCL), got {device!r}")
    if dev.type == "cuda":
        if ctx.local_rank >= torch.cuda.device_count():
            raise fail("--device", None, f"a GPU for local rank {ctx.local_rank} ({torch.cuda.device_count()} visible): "
                       "one process a GPU (torchrun --nproc-per-node)")  # fmt: skip
        dev = torch.device("cuda", ctx.local_rank)
        torch.cuda.set_device(dev)
    if not dist.is_initialized():
        dist.init_process_group(backend="nccl" if dev.type == "cuda" else "gloo")
    return ctx, dev


def teardown() -> None:
    """Leave the process group (if this process joined one)."""
    if dist.is_initialized():
        dist.destroy_process_group()


def barrier() -> None:
    """Wait for every rank (nothing in a single process)."""
    if dist.is_initialized():
        dist.barrier()


def wrap(model: torch.nn.Module, device: torch.device) -> torch.nn.Module:
    """``model`` in DistributedDataParallel when a process group is up, else ``model`` itself.
    Keep the bare module for checkpoints and validation (its state_dict has no ``module.`` prefix,
    so checkpoints of one process and of several are interchangeable)."""
    if not dist.is_initialized():
        return model
    return DistributedDataParallel(model, device_ids=[device] if device.type == "cuda" else None)


def sampler(dataset: Dataset, seed: int) -> DistributedSampler | None:
    """This rank's shard of ``dataset`` (shuffled by ``seed`` and the epoch, the same permutation on
    every rank; the last shard padded with repeats so every rank takes the same number of steps),
    or None in a single process (the loader's own shuffle, as before)."""
    if not dist.is_initialized():
        return None
    return DistributedSampler(dataset, shuffle=True, seed=seed, drop_last=False)


def reduce_epoch(sums: dict[str, float], seen: int, seconds: float, device: torch.device) -> tuple[dict[str, float], int, float]:
    """An epoch's figures over all ranks: the loss sums (sample-weighted) and the samples seen
    added up, the seconds the slowest rank took; unchanged in a single process."""
    if not dist.is_initialized():
        return sums, seen, seconds
    keys = list(sums)  # every rank trains the same model: the same loss parts in the same order
    total = torch.tensor([float(seen), *(sums[k] for k in keys)], dtype=torch.float64, device=device)
    dist.all_reduce(total)
    slowest = torch.tensor([seconds], dtype=torch.float64, device=device)
    dist.all_reduce(slowest, op=dist.ReduceOp.MAX)
    values = total.tolist()
    return dict(zip(keys, values[1:])), int(round(values[0])), float(slowest.item())

