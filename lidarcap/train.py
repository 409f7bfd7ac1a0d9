"""Training loop: the paper's optimiser (Adam lr 1e-4, weight decay 1e-4, ReduceLROnPlateau factor
0.9 / patience 1 / threshold 0.01 / min lr 3e-8 stepped on the mean total training loss, as the
official train.py), batch 8, checkpoints every epoch (atomic), resume, CSV (+ TensorBoard when installed).

Run folder: ``last.pt`` (every epoch), ``best.pt`` (lowest validation MPJPE, or training loss
without a (non-empty) test file), ``log.csv`` (one row per epoch: losses, lr, windows/s, the
epoch's training seconds, validation metrics and the mean pose's validation MPJPE),
``curves.png`` (``lidarcap.curves``), ``tb/`` (TensorBoard events, if available),
``data_manifest.json`` (what data the run saw: the dataset's ``manifest.json`` path, name and
config hash, a copy of that manifest, and the size and sha256 of each LiDARCap file; the same
record without the copy is stored in every checkpoint under ``"data"``).

Under ``torchrun`` (``lidarcap.distributed``) one process per device trains one model with
DistributedDataParallel: each rank takes its shard of the training windows (the batch size is per
process), the epoch's losses and windows/s in the log are those of all ranks together, and rank 0
alone validates (the others wait at a barrier) and writes the run folder.

Before anything is written, :func:`run_bytes` estimates the run's bytes (an upper bound) and a run
the free space cannot hold is refused in one line (``simlidar.limits.check_free_space``; the CLI's
``--no-space-check`` skips it).
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import time
import math
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import h5py
import numpy as np
import torch
from torch.utils.data import DataLoader
from tqdm import tqdm

from simlidar.atomic import leftover_temporaries, write_text_atomic
from simlidar.body import load_body
from simlidar.errors import fail
from simlidar.interrupts import sigint_deferred, worker_context
from simlidar.limits import check_free_space, read_json
from lidarcap import distributed
from lidarcap.checkpoint import load_checkpoint, save_checkpoint
from lidarcap.curves import plot_runs
from lidarcap.data import LiDARCapWindows, find_split, read_labels
from lidarcap.evaluate import evaluate_file
from lidarcap.grouping import GROUP_KEYS
from lidarcap.inference import mean_rotations
from lidarcap.model import LiDARCap, LiDARCapLoss, ModelConfig
from lidarcap.recipes import Recipe


@dataclass
class TrainOptions:
    epochs: int = 200
    batch_size: int = 8
    lr: float = 1e-4
    weight_decay: float = 1e-4
    device: str = "cpu"
    workers: int = 0
    augment: bool = False
    resume: bool = False
    init: str | None = None  # checkpoint whose weights start the run (fine-tuning)
    seed: int = 0
    schedule: str = "plateau"  # "plateau" (the official train.py) or "cosine" (per batch, lidarcap.recipes)
    warmup_steps: int = 0  # cosine: linear warm-up over this many batches
    recipe: str | None = None  # the lidarcap.recipes name these options came from (recorded)
    max_windows: int | None = None  # train on a random subset of this many windows (seeded; data-size studies)
    world_size: int = 1  # processes that trained (torchrun's WORLD_SIZE; set by train, recorded)

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_recipe(cls, name: str, recipe: Recipe, **run) -> TrainOptions:
        """The training fields of ``recipe`` (named ``name``) and the run's own fields (device,
        seed, resume, ...)."""
        r = recipe
        return cls(epochs=r.epochs, batch_size=r.batch_size, lr=r.lr, weight_decay=r.weight_decay, augment=r.augment,
                   schedule=r.schedule, warmup_steps=r.warmup_steps, recipe=name, **run)  # fmt: skip


SCHEDULES = ("plateau", "cosine")
OPTIMISER_STATES = 2  # Adam(W) keeps two moments a parameter, saved with the weights
CHECKPOINT_FILES = 3  # best.pt, last.pt, and a new last.pt beside the old one while it is replaced (simlidar.atomic)
CHECKPOINT_EXTRA_BYTES = 1 << 20  # the mean pose, the data record, the options, the container's framing
EPOCH_LOG_BYTES = 4096  # an epoch's log row: in log.csv, in every checkpoint's log, as TensorBoard scalars
CURVES_BYTES = 1 << 20  # curves.png


def run_bytes(model: torch.nn.Module, epochs: int, data_dir: str | Path) -> int:
    """An upper bound of the bytes a run of ``epochs`` epochs of ``model`` on ``data_dir`` writes:
    ``CHECKPOINT_FILES`` checkpoints of the weights and buffers with the optimiser's moments, the
    logs, the curves and data_manifest.json (twice the dataset's manifest.json)."""
    weights = sum(t.numel() * t.element_size() for t in model.state_dict().values())
    checkpoint = weights * (1 + OPTIMISER_STATES) + CHECKPOINT_EXTRA_BYTES + epochs * EPOCH_LOG_BYTES
    manifest = Path(data_dir) / "manifest.json"
    data_manifest = 2 * manifest.stat().st_size + 4096 if manifest.is_file() else 4096
    return CHECKPOINT_FILES * checkpoint + epochs * EPOCH_LOG_BYTES + CURVES_BYTES + data_manifest


def tensorboard_writer(folder: Path):
    """A SummaryWriter, or None when tensorboard is not installed (then only the CSV log)."""
    try:
        # lazy: tensorboard is optional (only the CSV log without it)
        from torch.utils.tensorboard import SummaryWriter
    except ImportError:
        return None
    return SummaryWriter(str(folder))


def make_optimiser(model: torch.nn.Module, opts: TrainOptions, steps: int = 1):
    """Adam and the learning-rate schedule: ``plateau`` is stepped once per epoch on the training
    loss, ``cosine`` once per batch over ``steps`` batches in all."""
    if opts.schedule not in SCHEDULES:
        raise fail("--schedule", None, f"one of {SCHEDULES}, got {opts.schedule!r}")
    opt = torch.optim.Adam(model.parameters(), lr=opts.lr, weight_decay=opts.weight_decay)
    if opts.schedule == "plateau":
        return opt, torch.optim.lr_scheduler.ReduceLROnPlateau(opt, factor=0.9, patience=1, threshold=0.01, min_lr=3e-8)
    warm, total = max(1, opts.warmup_steps), max(1, steps)

    def factor(step: int) -> float:  # linear warm-up, then cosine from 1 to 0.01
        t = min(1.0, step / total)
        return min(1.0, (step + 1) / warm) * (0.01 + 0.99 * 0.5 * (1.0 + math.cos(math.pi * t)))

    return opt, torch.optim.lr_scheduler.LambdaLR(opt, factor)


def write_log(path: Path, rows: list[dict]) -> None:
    keys = list(dict.fromkeys(k for r in rows for k in r))
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=keys)
    w.writeheader()
    w.writerows(rows)
    write_text_atomic(path, buf.getvalue())


def sha256_file(path: Path, chunk: int = 1 << 22) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while block := f.read(chunk):
            h.update(block)
    return h.hexdigest()


def data_record(data_dir: str | Path) -> dict:
    """What a run trains and validates on: the LiDARCap files (bytes, sha256, frames) and, when the
    folder was written by ``simlidar generate``, its manifest's path, dataset name and config hash
    (``manifest`` holds a copy of the manifest itself, or None for other data)."""
    data = Path(data_dir).resolve()
    files = {}
    for split in ("train", "test"):
        path = data / f"lidarcap_{split}.hdf5"
        if path.is_file():
            with h5py.File(path, "r") as f:
                frames = int(f["pose"].shape[0])
            files[path.name] = {"bytes": path.stat().st_size, "sha256": sha256_file(path), "frames": frames}
    man_path = data / "manifest.json"
    manifest = read_json(man_path, "manifest") if man_path.is_file() else None
    return {
        "data": str(data), "files": files, "manifest_path": str(man_path) if manifest else None,
        "dataset": (manifest or {}).get("config", {}).get("name"), "config_hash": (manifest or {}).get("config_hash"),
        "num_shards": len((manifest or {}).get("shards", [])) if manifest else None, "manifest": manifest,
    }  # fmt: skip


def record_data(out: Path, data_dir: str | Path, previous: dict | None) -> dict:
    """Write ``out``/data_manifest.json and return the record (without the manifest copy) for the
    checkpoints; on resume (``previous`` = the checkpoint's record) the data must be unchanged."""
    rec = data_record(data_dir)
    small = {k: v for k, v in rec.items() if k != "manifest"}
    if previous is not None and previous.get("files") != small["files"]:
        raise fail(str(data_dir), "lidarcap_*.hdf5", f"the data this run was trained on (sha256 in {out / 'data_manifest.json'}); "
                   "to continue on other data start a new run with --init")  # fmt: skip
    write_text_atomic(out / "data_manifest.json", json.dumps(rec, indent=1, sort_keys=True) + "\n")
    return small


def train_epoch(model, loss_fn, loader, opt, device, bar_desc: str, batch_sched=None,
                show_bar: bool = True) -> tuple[dict[str, float], float]:
    """One pass over ``loader`` (``batch_sched`` stepped after every batch); returns (mean loss
    parts, samples/s) where a sample is one window, over all ranks under torchrun
    (``distributed.reduce_epoch``). ``show_bar``: the progress bar (rank 0's only)."""
    model.train()
    sums: dict[str, float] = {}
    seen, t0 = 0, time.perf_counter()
    with sigint_deferred():  # a Ctrl-C while the loader starts its workers is raised once they run
        batches = iter(loader)
    bar = tqdm(batches, total=len(loader), desc=bar_desc, leave=False, dynamic_ncols=True, disable=not show_bar)
    for batch in bar:
        batch = {k: v.to(device) for k, v in batch.items()}
        pred = model(batch["points"], {k: batch[k] for k in GROUP_KEYS} if GROUP_KEYS[0] in batch else None)
        loss, parts = loss_fn(pred, batch)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        if batch_sched is not None:
            batch_sched.step()
        b = batch["points"].shape[0]
        seen += b
        for k, v in {"loss": float(loss.detach()), **parts}.items():
            sums[k] = sums.get(k, 0.0) + v * b
        rate = seen / (time.perf_counter() - t0)
        bar.set_postfix(loss=f"{loss.item():.4f}", samples_s=f"{rate:.1f}")
    sums, seen, seconds = distributed.reduce_epoch(sums, seen, time.perf_counter() - t0, device)
    if seen == 0:
        raise fail("training data", None, "at least one full window of 16 frames inside one sequence")
    return {k: v / seen for k, v in sums.items()}, seen / seconds


def train(data_dir: str | Path, out_dir: str | Path, config: ModelConfig, opts: TrainOptions, space_check: bool = True) -> Path:
    """Train (or resume) a run in ``out_dir`` on ``data_dir``/lidarcap_{train,test}.hdf5; returns last.pt.
    With ``space_check``, a run whose estimated bytes (:func:`run_bytes`) exceed the free space is
    refused before anything is written. Launched by torchrun, this process is one rank of a
    DistributedDataParallel training (the process group is joined here and left at the end)."""
    ctx, device = distributed.setup(opts.device)
    try:
        return _train(data_dir, out_dir, config, opts, space_check, ctx, device)
    finally:
        distributed.teardown()


def _train(data_dir: str | Path, out_dir: str | Path, config: ModelConfig, opts: TrainOptions, space_check: bool,
           ctx: distributed.Context, device: torch.device) -> Path:
    out = Path(out_dir)
    last, best = out / "last.pt", out / "best.pt"
    torch.manual_seed(opts.seed)  # the same on every rank: the same initial model (DDP also broadcasts rank 0's)
    state = None
    if opts.resume:
        if not last.is_file():
            raise fail(str(last), None, "a checkpoint to resume (none yet: drop --resume)")
        state = load_checkpoint(last)
        config = ModelConfig(**state["config"])
        if "train_options" in state:  # the run's own settings; only where it runs and how long may change
            keep = ("device", "workers", "resume", "epochs", "world_size")
            saved = {k: v for k, v in state["train_options"].items() if k not in keep}
            opts = TrainOptions(**{**opts.to_dict(), **saved})
    body = load_body(config.body, device="cpu")
    train_set = LiDARCapWindows(find_split(data_dir, "train"), body, augment=opts.augment, convention=config.joints,
                                groups=True)
    if opts.max_windows is not None and opts.max_windows < len(train_set):
        pick = np.random.default_rng(opts.seed).choice(len(train_set), opts.max_windows, replace=False)
        train_set.starts = np.sort(train_set.starts[pick])
    test_path = Path(data_dir) / "lidarcap_test.hdf5"
    validate = test_path.is_file() and len(read_labels(test_path)) > 0
    opts = replace(opts, world_size=ctx.world_size)
    model = LiDARCap(config).to(device)
    sampler = distributed.sampler(train_set, opts.seed)  # this rank's windows (None: one process)
    per_epoch = -(-len(train_set if sampler is None else sampler) // opts.batch_size)
    opt, sched = make_optimiser(model, opts, steps=opts.epochs * per_epoch)
    mean_rot = mean_rotations(train_set.labels.pose)
    rows: list[dict] = []
    start_epoch, best_score = 0, float("inf")
    if state is not None:
        model.load_state_dict(state["model"])
        opt.load_state_dict(state["optimizer"])
        sched.load_state_dict(state["scheduler"])
        start_epoch, best_score, rows = state["epoch"] + 1, state["best_score"], state["log"]
    elif opts.init:
        init = load_checkpoint(opts.init)
        missing = model.load_state_dict(init["model"], strict=False)
        if missing.unexpected_keys or [k for k in missing.missing_keys if not k.startswith("trans_head")]:
            raise fail(opts.init, "model", f"weights of a {config.variant!r} model ({missing})")
    net = distributed.wrap(model, device)  # what trains; ``model`` (the bare module) is saved and validated
    if ctx.launched:
        torch.manual_seed(opts.seed + ctx.rank)  # per rank from here on: dropout, augmentation, loader workers
    if space_check and ctx.main:
        check_free_space(out, run_bytes(model, opts.epochs, data_dir), f"a run of {opts.epochs} epoch(s) (checkpoints and logs)",
                         "--no-space-check")  # fmt: skip
    body_dev = body.to(device)
    loss_fn = LiDARCapLoss(body_dev, config)
    loader = DataLoader(
        train_set, batch_size=opts.batch_size, shuffle=sampler is None, sampler=sampler, num_workers=opts.workers, drop_last=False,
        persistent_workers=opts.workers > 0,
        multiprocessing_context=worker_context() if opts.workers > 0 else None,  # workers never see Ctrl-C
    )  # fmt: skip
    writer, data_info = None, None
    if ctx.main:  # rank 0 alone writes the run folder
        writer = tensorboard_writer(out / "tb")
        out.mkdir(parents=True, exist_ok=True)
        leftover_temporaries(out, remove=True)  # temporary files of a killed run (simlidar.atomic)
        data_info = record_data(out, data_dir, state.get("data") if state is not None else None)
    baseline = None  # the mean pose's validation metrics (they do not change with the model)
    for epoch in range(start_epoch, opts.epochs):
        per_batch = sched if opts.schedule == "cosine" else None
        if sampler is not None:
            sampler.set_epoch(epoch)  # a new shuffle each epoch, the same on every rank
        t_epoch = time.perf_counter()
        parts, rate = train_epoch(net, loss_fn, loader, opt, device, f"epoch {epoch + 1}/{opts.epochs}", per_batch, ctx.main)
        t_epoch = time.perf_counter() - t_epoch
        if per_batch is None:
            sched.step(parts["loss"])  # the official train.py steps on the total training loss
        row = {"epoch": epoch + 1, "lr": opt.param_groups[0]["lr"], **parts, "train_samples_per_s": rate, "epoch_s": t_epoch}
        if not ctx.main:
            distributed.barrier()  # while rank 0 validates and writes
            continue
        if validate:
            res = evaluate_file(model, body_dev, test_path, mean_rot if baseline is None else None, opts.batch_size, str(device))
            baseline = baseline or res["mean_pose"]
            row.update({f"val_{k}": v for k, v in res["model"].items()})
            row["val_mean_pose_mpjpe_mm"] = baseline["mpjpe_mm"]
            score = res["model"]["mpjpe_mm"]
        else:
            score = parts["loss"]
        rows.append(row)
        if writer is not None:
            for k, v in row.items():
                if k != "epoch" and np.isfinite(v):
                    writer.add_scalar(k, v, epoch + 1)
            writer.flush()
        ckpt = {
            "config": config.to_dict(), "model": model.state_dict(), "optimizer": opt.state_dict(),
            "scheduler": sched.state_dict(), "epoch": epoch, "best_score": min(best_score, score), "log": rows,
            "mean_rotmats": mean_rot, "train_data": str(Path(data_dir).resolve()), "data": data_info,
            "train_options": opts.to_dict(), "recipe": opts.recipe,
        }  # fmt: skip
        if score < best_score:
            best_score = score
            save_checkpoint(best, ckpt)
        save_checkpoint(last, ckpt)
        write_log(out / "log.csv", rows)
        plot_runs({out.name: rows}, out / "curves.png")
        tqdm.write(" ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in row.items()))
        distributed.barrier()
    if writer is not None:
        writer.close()
    return last
