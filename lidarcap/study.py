"""``lidarcap study CONFIG --out DIR``: does multi-sensor synthetic pretraining make LiDARCap
robust across sensors and distances? One declared grid, run end to end, resumable.

For every training set (one sensor each, or a mix) and seed: simulate its data (``simlidar
generate``), train a model (``lidarcap.train``), then score it on matched test sets of every test
sensor at every distance (``lidarcap.stress``: the same people in every setting, built once per
seed and shared by every model). Every step is cached under ``DIR`` and skipped when done, so a
re-run after Ctrl-C or a kill finishes the study:

    DIR/data/<train>_s<seed>/      generation folder (manifest, sequences, lidarcap_train.hdf5)
    DIR/runs/<train>_s<seed>/      training run (last.pt, log.csv, data_manifest.json)
    DIR/sets/                      the matched test sets (lidarcap stress's cache)
    DIR/results/<train>_s<seed>.json  one model's rows (kept once complete)
    DIR/study.csv                  train, seed, test sensor, distance, points, the six metrics, mean pose
    DIR/study_<metric>.png         train setting x test sensor matrix (mean over seeds and distances)
                                   and the metric against distance per test sensor
    DIR/study.md                   the result in numbers: in-sensor vs out-of-sensor gap per
                                   distance, how much of it the mix recovers, spread over seeds
"""

from __future__ import annotations

import json
import platform
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
import torch
from pydantic import Field, model_validator
from tqdm import tqdm

from simlidar.atomic import leftover_temporaries, write_figure_atomic, write_text_atomic
from simlidar.body import load_body
from simlidar.formats.lidarcap import export_lidarcap
from simlidar.generate.config import load_generation_config
from simlidar.generate.engine import read_manifest, run_generation
from simlidar.generate.schema import Clothing
from simlidar.limits import read_json
from simlidar.schema import Schema, field_error, read_yaml, validate
from lidarcap.checkpoint import load_checkpoint, model_from_checkpoint
from lidarcap.evaluate import evaluate_file
from lidarcap.metrics import METRIC_LABELS
from lidarcap.model import ModelConfig
from lidarcap.recipes import RECIPES, Recipe, resolve
from lidarcap.stress import StressSpec, matched_set, write_csv
from lidarcap.train import TrainOptions, train

METRICS = ("mpjpe_mm", "pck_0.5")


class TrainSet(Schema):
    sensors: list[Annotated[str, Field(min_length=1)]] = Field(min_length=1, description="presets or sensor YAML paths")
    repeats: int = Field(1, ge=1, le=1000, description="seeds per combination (equalise a mix's data with single sets)")


class StudyData(Schema):
    """The training data of every set (a ``simlidar generate`` config but for the sensors); the
    test people wear outfits of the same ``clothing`` catalogue."""

    scenes: list[Annotated[str, Field(min_length=1)]] = Field(["open-field"], min_length=1)
    motions: list[Annotated[str, Field(min_length=1)]] = Field(["walking", "waving", "squatting", "jumping_jacks"], min_length=1)
    bodies: int = Field(2, ge=1, le=1000)
    clothing: Clothing = Field("none", description="none, or the outfits drawn per person (bodies.clothing of simlidar generate)")
    duration_s: float = Field(2.0, gt=0.0, le=600.0)
    placements: list[dict[str, Any]] = Field([{"type": "standing", "distance": [12.0, 28.0]}], min_length=1)
    store: str = "people"
    scope: str = "people"


class StudyTest(Schema):
    motions: list[Annotated[str, Field(min_length=1)]] = Field(["walking", "waving", "squatting", "jumping_jacks"], min_length=1)
    frames: int = Field(32, ge=16, le=100_000)
    bodies: int = Field(2, ge=1, le=1000)
    scene: str = "open-field"


class StudyModel(Schema):
    """A training recipe of ``lidarcap.recipes`` and overrides of its fields (unset: the recipe's)."""

    recipe: Literal[tuple(RECIPES)] = "cpu"  # type: ignore[valid-type]
    variant: Literal["full", "pgru"] | None = None
    width: float | None = Field(None, gt=0.0, le=4.0)
    dropout: float | None = Field(None, ge=0.0, lt=1.0)
    epochs: int | None = Field(None, ge=1, le=10_000)
    lr: float | None = Field(None, gt=0.0, le=1.0)
    weight_decay: float | None = Field(None, ge=0.0, le=1.0)
    batch_size: int | None = Field(None, ge=1, le=4096)
    schedule: Literal["plateau", "cosine"] | None = None
    warmup_steps: int | None = Field(None, ge=0, le=10_000_000)
    augment: bool | None = None

    def resolved(self) -> Recipe:
        return resolve(self.recipe, self.model_dump(exclude={"recipe"}))


class StudyFile(Schema):
    """A study grid: training sets x seeds, scored on test sensors x distances."""

    name: str = Field("study", min_length=1)
    seeds: list[Annotated[int, Field(ge=0, le=2**31 - 1)]] = Field([0, 1], min_length=1)
    train: dict[str, TrainSet] = Field(min_length=1, description="training set name -> its sensors")
    test_sensors: list[Annotated[str, Field(min_length=1)]] = Field(min_length=1)
    distances: list[Annotated[float, Field(gt=1.0, le=1000.0)]] = Field([12.0, 20.0, 28.0], min_length=1)
    data: StudyData = StudyData()
    test: StudyTest = StudyTest()
    model: StudyModel = StudyModel()
    device: str = "cpu"
    workers: int = Field(1, ge=1, le=256)

    @model_validator(mode="after")
    def _names(self) -> StudyFile:
        for name in self.train:
            if not name.replace("-", "").replace("_", "").isalnum():
                raise field_error("train", f"set names of letters, digits, '-' and '_', found {name!r}")
        return self


def load_study(path: str | Path) -> StudyFile:
    return validate(StudyFile, read_yaml(path, "study"), str(path))


def data_config(study: StudyFile, name: str, seed: int) -> dict:
    """The generation config of one training set and seed (people depend on the seed, not the set)."""
    d, ts = study.data, study.train[name]
    return {
        "name": f"{study.name}-{name}-s{seed}", "seed": seed, "duration_s": d.duration_s, "sensors": list(ts.sensors),
        "scenes": list(d.scenes), "motions": list(d.motions), "placements": list(d.placements),
        # population mean: the study's own bodies (body 0 the mean shape, clothing as the study says)
        "bodies": {"population": "mean", "count": d.bodies, **({"clothing": list(d.clothing)} if d.clothing != "none" else {})},
        "repeats": ts.repeats, "simulation": {"store": d.store, "scope": d.scope},
        "export": {"test_fraction": 0.0},
    }  # fmt: skip


def _generate(config: dict, folder: Path, workers: int) -> Path:
    if (folder / "lidarcap_train.hdf5").is_file() and (read_manifest(folder) or {}).get("complete"):
        return folder
    cfg = load_generation_config(config, source=f"study data {folder.name}")
    manifest = run_generation(cfg, folder, workers=workers, resume=read_manifest(folder) is not None, quiet=True)
    export_lidarcap(folder, manifest, test_fraction=0.0, seed=int(config["seed"]))
    return folder


def _train(study: StudyFile, data: Path, run: Path, seed: int) -> Path:
    r = study.model.resolved()
    last = run / "last.pt"
    if last.is_file() and load_checkpoint(last)["epoch"] + 1 >= r.epochs:
        return last
    config = ModelConfig(variant=r.variant, width=r.width, dropout=r.dropout)
    opts = TrainOptions.from_recipe(study.model.recipe, r, device=study.device, resume=last.is_file(), seed=seed)
    return train(data, run, config, opts)


def run_study(study: StudyFile, out_dir: str | Path) -> list[dict]:
    """Run (or finish) every cell of the grid; returns the rows of ``study.csv``."""
    out = Path(out_dir)
    for sub in ("data", "runs", "sets", "results"):
        (out / sub).mkdir(parents=True, exist_ok=True)
    leftover_temporaries(out, remove=True)
    rows: list[dict] = []
    jobs = [(name, seed) for seed in study.seeds for name in study.train]
    bar = tqdm(jobs, desc="study", unit="model", dynamic_ncols=True)
    for name, seed in bar:
        key = f"{name}_s{seed}"
        done = out / "results" / f"{key}.json"
        if done.is_file():
            rows += read_json(done, "study result")
            continue
        bar.set_postfix(model=key, step="generate")
        data = _generate(data_config(study, name, seed), out / "data" / key, study.workers)
        bar.set_postfix(model=key, step="train")
        ckpt = _train(study, data, out / "runs" / key, seed)
        state = load_checkpoint(ckpt)
        model = model_from_checkpoint(state, study.device)
        batch = study.model.resolved().batch_size
        body = load_body(state["config"]["body"], device=study.device)
        t = study.test
        spec = StressSpec(sensors=list(study.test_sensors), distances=list(study.distances), motions=list(t.motions),
                          scene=t.scene, frames=t.frames, bodies=t.bodies, clothing=study.data.clothing, seed=10_000 + seed,
                          body_model=state["config"]["body"])  # fmt: skip
        mine = []
        for sensor in study.test_sensors:
            for distance in study.distances:
                bar.set_postfix(model=key, step=f"test {sensor} {distance:g} m")
                path, npts = matched_set(spec, sensor, distance, out / "sets", study.workers)
                res = evaluate_file(model, body, path, state.get("mean_rotmats"), batch, study.device)
                mine.append({"train": name, "train_sensors": "+".join(study.train[name].sensors), "seed": seed,
                             "test_sensor": sensor, "in_sensor": sensor in study.train[name].sensors, "distance_m": distance,
                             "points_mean": float(npts.mean()) if npts.size else 0.0,
                             **{k: float(v) for k, v in res["model"].items()},
                             **{f"mean_pose_{k}": float(v) for k, v in res.get("mean_pose", {}).items()}})  # fmt: skip
        write_text_atomic(done, json.dumps(mine, indent=1) + "\n")
        rows += mine
    write_csv(out / "study.csv", rows)
    plot_study(rows, study, out)
    write_text_atomic(out / "study.md", summary(rows, study, training_record(out, study)))
    return rows


def training_record(out: Path, study: StudyFile) -> dict:
    """Where and how fast the models trained: the device (a GPU's name), torch, and per model
    its training samples/s (mean over epochs) and seconds, from each run's checkpoint log."""
    device = study.device
    if device.startswith("cuda") and torch.cuda.is_available():
        device = f"{device} ({torch.cuda.get_device_name(torch.device(device))})"
    else:
        device = f"{device} ({platform.processor() or platform.machine()}, {torch.get_num_threads()} threads)"
    models = {}
    for seed in study.seeds:
        for name in study.train:
            last = out / "runs" / f"{name}_s{seed}" / "last.pt"
            if last.is_file():
                log = load_checkpoint(last)["log"]
                models[f"{name}_s{seed}"] = (float(np.mean([r["train_samples_per_s"] for r in log])),
                                             float(sum(r.get("epoch_s", 0.0) for r in log)))
    return {"device": device, "torch": torch.__version__, "models": models}


def _mean_std(values: list[float]) -> tuple[float, float]:
    """Mean and sample standard deviation (ddof 1; 0 for one value)."""
    a = np.asarray(values, dtype=float)
    return float(a.mean()), float(a.std(ddof=1)) if len(a) > 1 else 0.0


def gap_by_seed(rows: list[dict], study: StudyFile, distance: float) -> list[dict]:
    """Per seed at ``distance``: in-sensor and out-of-sensor MPJPE of the single-sensor models, the
    gap (out - in), the mixes' MPJPE on the same out-of-sensor test sensors and the share of the
    gap it recovers ((out - mix) / gap; None without a mix or a gap under 1 mm). Paired within a
    seed: every model of a seed is tested on the same people."""
    singles = {n for n, t in study.train.items() if len(t.sensors) == 1}
    mixes = {n for n, t in study.train.items() if len(t.sensors) > 1}
    out = []
    for seed in study.seeds:
        at = [r for r in rows if r["seed"] == seed and r["distance_m"] == distance]
        ins = [r["mpjpe_mm"] for r in at if r["train"] in singles and r["in_sensor"]]
        outs = [r["mpjpe_mm"] for r in at if r["train"] in singles and not r["in_sensor"]]
        if not ins or not outs:
            continue
        sensors = {r["test_sensor"] for r in at if r["train"] in singles and not r["in_sensor"]}
        mix = [r["mpjpe_mm"] for r in at if r["train"] in mixes and r["test_sensor"] in sensors]
        gap = float(np.mean(outs) - np.mean(ins))
        mix_mm = float(np.mean(mix)) if mix else None
        out.append({"seed": seed, "in": float(np.mean(ins)), "out": float(np.mean(outs)), "gap": gap, "mix": mix_mm,
                    "recovered": (float(np.mean(outs)) - mix_mm) / gap if mix_mm is not None and gap > 1.0 else None})  # fmt: skip
    return out


def matrix(rows: list[dict], study: StudyFile, metric: str, distance: float | None = None) -> np.ndarray:
    """(train sets, test sensors) mean of ``metric`` over seeds (and distances unless given)."""
    out = np.full((len(study.train), len(study.test_sensors)), np.nan)
    for i, name in enumerate(study.train):
        for j, sensor in enumerate(study.test_sensors):
            vals = [r[metric] for r in rows if r["train"] == name and r["test_sensor"] == sensor
                    and (distance is None or r["distance_m"] == distance)]  # fmt: skip
            if vals:
                out[i, j] = np.mean(vals)
    return out


def plot_study(rows: list[dict], study: StudyFile, out: Path) -> list[Path]:
    """Per metric: the train x test matrix (mean over seeds and distances) and the metric against
    distance, one panel per test sensor, one line per training set."""
    # lazy: matplotlib draws figures only
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written = []
    names, sensors = list(study.train), list(study.test_sensors)
    for metric in METRICS:
        m = matrix(rows, study, metric)
        fig = plt.figure(figsize=(4.0 + 3.2 * len(sensors), 4.4))
        grid = fig.add_gridspec(1, 1 + len(sensors), width_ratios=[1.6] + [1.0] * len(sensors))
        ax = fig.add_subplot(grid[0, 0])
        im = ax.imshow(m, cmap="viridis_r" if metric == "mpjpe_mm" else "viridis")
        ax.set_xticks(range(len(sensors)), sensors, rotation=30, ha="right", fontsize=8)
        ax.set_yticks(range(len(names)), names, fontsize=8)
        ax.set_xlabel("test sensor")
        ax.set_ylabel("training set")
        for i in range(len(names)):
            for j in range(len(sensors)):
                ax.text(j, i, f"{m[i, j]:.{0 if metric == 'mpjpe_mm' else 2}f}", ha="center", va="center", fontsize=8,
                        bbox={"facecolor": "white", "alpha": 0.7, "linewidth": 0})
        fig.colorbar(im, ax=ax, shrink=0.8)
        ax.set_title(METRIC_LABELS[metric], fontsize=9)
        for j, sensor in enumerate(sensors):
            axd = fig.add_subplot(grid[0, 1 + j])
            for i, name in enumerate(names):
                pts = sorted({r["distance_m"] for r in rows})
                ys = [np.mean([r[metric] for r in rows if r["train"] == name and r["test_sensor"] == sensor and r["distance_m"] == d])
                      for d in pts]  # fmt: skip
                axd.plot(pts, ys, "o-", color=f"C{i % 10}", label=name)
            base = [np.mean([r[f"mean_pose_{metric}"] for r in rows if r["test_sensor"] == sensor and r["distance_m"] == d
                             and f"mean_pose_{metric}" in r]) for d in pts]  # fmt: skip
            axd.plot(pts, base, "kx:", label="mean pose")
            axd.set_title(f"test: {sensor}", fontsize=9)
            axd.set_xlabel("distance (m)")
            axd.grid(alpha=0.3)
            if j == 0:
                axd.legend(fontsize=7)
        fig.tight_layout()
        path = out / f"study_{metric.replace('.', '')}.png"
        written.append(write_figure_atomic(fig, path, dpi=110))
    return written


def summary(rows: list[dict], study: StudyFile, record: dict | None = None) -> str:
    """``study.md``: the matrices and the cross-sensor gap, in numbers (and, given
    ``training_record``, where and how fast the models trained)."""
    names, sensors = list(study.train), list(study.test_sensors)
    lines = [f"# Study `{study.name}`", "", f"{len(rows)} cells: {len(names)} training sets x {len(study.seeds)} seeds x "
             f"{len(sensors)} test sensors x {len(study.distances)} distances. Mean over seeds (± std over seeds).", ""]  # fmt: skip
    for metric in METRICS:
        lines += [f"## {metric} (train x test, mean over distances)", "",
                  "| train \\ test | " + " | ".join(sensors) + " |", "|---" * (len(sensors) + 1) + "|"]  # fmt: skip
        for name in names:
            cells = []
            for sensor in sensors:
                per_seed = [np.mean([r[metric] for r in rows if r["train"] == name and r["test_sensor"] == sensor and r["seed"] == s])
                            for s in study.seeds]  # fmt: skip
                mu, sd = _mean_std(per_seed)
                cells.append(f"{mu:.3g} ± {sd:.2g}")
            lines.append(f"| {name} | " + " | ".join(cells) + " |")
        base = [np.mean([r[f"mean_pose_{metric}"] for r in rows if r["test_sensor"] == s]) for s in sensors]
        lines += ["| mean pose | " + " | ".join(f"{b:.3g}" for b in base) + " |", ""]
    def interval(vals: list[float], fmt: str = ".1f") -> str:
        mu, sd = _mean_std(vals)
        return f"{mu:{fmt}} ± {sd:{fmt}}" if len(vals) > 1 else f"{mu:{fmt}}"

    lines += ["## The cross-sensor gap (MPJPE, mm)", "",
              "In-sensor: a single-sensor model tested on its own sensor; out-of-sensor: on the other test sensors. "
              "Each cell: mean over seeds ± sample std over seeds; the gap and the recovery are computed per seed "
              "(paired: one seed's models meet the same test people) and then summarised.", "",
              "| distance (m) | in-sensor | out-of-sensor | gap | gap / std | per seed | mix on the same cells | recovered | per seed |",
              "|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for d in study.distances:
        per = gap_by_seed(rows, study, d)
        if not per:
            continue
        gaps = [p["gap"] for p in per]
        _, sd = _mean_std(gaps)
        ratio = f"{abs(np.mean(gaps)) / sd:.1f}" if sd > 0 else "-"
        mixes = [p["mix"] for p in per if p["mix"] is not None]
        recs = [p["recovered"] for p in per if p["recovered"] is not None]
        lines.append(f"| {d:g} | {interval([p['in'] for p in per])} | {interval([p['out'] for p in per])} | "
                     f"{interval(gaps)} | {ratio} | {' / '.join(f'{g:+.1f}' for g in gaps)} | "
                     f"{interval(mixes) if mixes else '-'} | {interval(recs, '.0%') if recs else '-'} | "
                     f"{' / '.join(f'{x:.0%}' for x in recs) if recs else '-'} |")  # fmt: skip
    lines += ["", "Recovered = (out-of-sensor MPJPE of the single-sensor models - the mix's MPJPE on the same test "
              "sensors) / the gap. Seeds: " + ", ".join(map(str, study.seeds)) + "; data manifests under `data/*/manifest.json`, "
              "runs under `runs/*/data_manifest.json`.", ""]  # fmt: skip
    if record and record["models"]:
        rates = [r for r, _ in record["models"].values()]
        total = sum(t for _, t in record["models"].values())
        lines += ["## Training", "", f"Device: {record['device']}, torch {record['torch']}; recipe "
                  f"`{study.model.recipe}` ({', '.join(f'{k} {v}' for k, v in study.model.resolved().to_dict().items())}). "
                  f"{len(rates)} models: {np.mean(rates):.1f} training samples/s on average "
                  f"({min(rates):.1f}-{max(rates):.1f}), {total / 60.0:.1f} min of training in all.", ""]  # fmt: skip
    return "\n".join(lines)
