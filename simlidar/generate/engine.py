"""Run all shards of a generation config: in-process, on a local process pool, or as Ray tasks.

The manifest (``manifest.json``) lists every finished shard with its SHA-256, in shard order,
plus the config hash; it is rewritten atomically after each shard, so an interrupted run keeps
every finished shard and ``--resume`` redoes only the rest. Shards are deterministic, so the
bytes do not depend on the engine or the worker count.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
from pathlib import Path

from tqdm import tqdm

from simlidar import __version__
from simlidar.atomic import leftover_temporaries, write_text_atomic
from simlidar.errors import SimlidarError, fail
from simlidar.generate.config import GenerationConfig, ShardSpec
from simlidar.generate.estimate import generation_bytes
from simlidar.generate.cameras import camera_times
from simlidar.generate.digest import camera_digest, sha256_file
from simlidar.generate.shard import run_shard, shard_path
from simlidar.interrupts import sigint_deferred, worker_context
from simlidar.kernels import compile_missing
from simlidar.limits import check_free_space, read_json

MANIFEST = "manifest.json"


def read_manifest(out_dir: str | Path) -> dict | None:
    p = Path(out_dir) / MANIFEST
    if not p.is_file():
        return None
    try:
        return read_json(p, "manifest")
    except SimlidarError as e:
        raise fail(str(p), None, f"a readable manifest; remove the directory or the file ({e})") from None


def write_manifest(out_dir: Path, cfg: GenerationConfig, done: dict[str, dict], extra: dict | None = None) -> None:
    entries = [done[s.name] for s in cfg.shards if s.name in done]
    m = {"simlidar": __version__, "config_hash": cfg.config_hash, "config": cfg.raw, "num_shards": len(cfg.shards),
         "complete": len(entries) == len(cfg.shards), "shards": entries}
    if extra:
        m.update(extra)
    write_text_atomic(out_dir / MANIFEST, json.dumps(m, indent=1, sort_keys=True) + "\n")


def _frame_counts(specs: list[ShardSpec]) -> dict[str, int]:
    """What the progress bar counts per shard: its LiDAR frames (duration x its resolved sensor's
    rate) and its cameras' images (``cameras.camera_times``), each a step."""
    return {spec.name: spec.n_frames + sum(len(camera_times(c.camera.fps, c.camera.exposure_s, spec.n_frames / spec.sensor.rate_hz))
                                           for c in spec.cameras) for spec in specs}


def _pool_shard(args: tuple) -> dict:
    spec, out_dir, config_json = args
    return run_shard(spec, out_dir, config_json, threads=1)  # the workers are the parallelism


def run_generation(cfg: GenerationConfig, out_dir: str | Path, workers: int = 1, engine: str = "local",
                   ray_address: str | None = None, resume: bool = False, quiet: bool = False,
                   space_check: bool = True, export: bool = False) -> dict:
    """Generate every shard of ``cfg`` into ``out_dir``; returns the final manifest. With
    ``space_check``, a run whose estimated bytes (the shards still to do, plus the LiDARCap export
    when ``export``: ``simlidar.generate.estimate``) exceed the free space is refused first."""
    out = Path(out_dir)
    if engine not in ("local", "ray"):
        raise fail("--engine", engine, "expected 'local' or 'ray'")
    if workers < 1:
        raise fail("--workers", str(workers), "expected a positive number of workers")
    done = _done_shards(cfg, out, resume)
    todo = [s for s in cfg.shards if s.name not in done]
    for s in todo:  # a file without a manifest entry (or with a wrong checksum) is redone, its images too
        p = shard_path(out, s)
        if p.exists():
            p.unlink()
        images = out / "cameras" / p.stem
        if images.is_dir():
            shutil.rmtree(images)
    if space_check:  # after the stale files above are gone, before anything is written
        what = f"{len(todo)} shard(s){' and the LiDARCap export' if export else ''}"
        check_free_space(out, generation_bytes(cfg, todo, export), what, "--no-space-check")
    config_json = json.dumps(cfg.raw, sort_keys=True)
    write_manifest(out, cfg, done)
    frames_of = _frame_counts(todo)
    images = any(s.cameras for s in todo)  # then the bar counts the cameras' images too
    with contextlib.ExitStack() as stack:
        pool = _pool(stack, workers) if engine == "local" and workers > 1 and todo else None
        if todo and (engine == "local" or not ray_address):  # a first run on this CPU: the kernels once,
            # on every core (the workers' pool when it has them all), before any worker needs them
            whole = pool is not None and workers >= (os.cpu_count() or 1)
            compile_missing(quiet=quiet, pool=pool if whole else None, workers=workers if whole else None)
        bar = stack.enter_context(tqdm(total=sum(frames_of.values()), unit="step" if images else "frame",
                                       disable=quiet, smoothing=0.1,
                                       desc=f"generate {len(todo)} shard(s)"
                                            f"{' (LiDAR frames + camera images)' if images else ''}"))

        def finished(entry: dict, counted: bool) -> None:
            done[entry["name"]] = entry
            write_manifest(out, cfg, done)
            if not counted:
                bar.update(frames_of[entry["name"]])

        if engine == "ray":
            _run_ray(todo, out, config_json, workers, ray_address, finished)
        elif pool is None:
            for s in todo:
                finished(run_shard(s, out, config_json, progress=bar.update), counted=True)
        else:
            for entry in pool.imap_unordered(_pool_shard, [(s, str(out), config_json) for s in todo]):
                finished(entry, counted=False)
    return read_manifest(out)


def _done_shards(cfg: GenerationConfig, out: Path, resume: bool) -> dict[str, dict]:
    """The shards already in ``out`` whose files match their manifest checksums (a resume); the
    folder checked (a dataset needs ``resume``, and the same config) and cleared of the temporary
    files a killed run left: anywhere under it on a resume (sequences, manifest, LiDARCap export,
    preview), next to the manifest and the shards otherwise."""
    old = read_manifest(out)
    if old is not None and not resume:
        raise fail(str(out), None, "already holds a dataset; use --resume to finish it or choose another --out")
    if old is not None and old.get("config_hash") != cfg.config_hash:
        raise fail(str(out / MANIFEST), "config_hash", "differs from this config; --resume needs the same config")
    (out / "sequences").mkdir(parents=True, exist_ok=True)
    if resume:
        leftover_temporaries(out, remove=True)
    else:
        for folder in (out, out / "sequences"):
            leftover_temporaries(folder, remove=True, recursive=False)
    done: dict[str, dict] = {}
    for e in (old or {}).get("shards", []):
        f = out / e["file"]
        if f.is_file() and sha256_file(f) == e["sha256"] and all(_images_intact(out, c) for c in e.get("cameras", [])):
            done[e["name"]] = e
    return done


def _images_intact(out: Path, entry: dict) -> bool:
    """Whether a camera's images (a shard's manifest entry ``cameras[i]``) are all there, unchanged."""
    try:
        return camera_digest(out / entry["folder"], int(entry["frames"])) == entry["sha256"]
    except (OSError, KeyError, ValueError):
        return False


def _pool(stack: contextlib.ExitStack, workers: int):
    """``workers`` local processes, closed (terminated: a Ctrl-C or an error stops them) with
    ``stack``. The workers (replacements of maxtasksperchild included) start with SIGINT blocked and
    then ignore it, and a Ctrl-C while the pool is created is held back until it exists: Ctrl-C
    reaches this process alone (simlidar/interrupts.py)."""
    with sigint_deferred():
        return stack.enter_context(worker_context("spawn").Pool(workers, maxtasksperchild=8))


def _run_ray(todo: list[ShardSpec], out: Path, config_json: str, workers: int, address: str | None, finished) -> None:
    # lazy: Ray starts only for the Ray engine
    import ray

    started_here = not ray.is_initialized()
    if started_here:
        if address:
            ray.init(address=address, log_to_driver=False)
        else:
            ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False,
                     runtime_env={"env_vars": {"OMP_NUM_THREADS": "1"}})
    try:
        remote = ray.remote(num_cpus=1, max_retries=2)(run_shard)
        pending = [remote.remote(s, str(out.resolve()), config_json, None, 1) for s in todo]  # one kernel thread per task
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            finished(ray.get(ready[0]), counted=False)
    finally:
        if started_here:
            ray.shutdown()

