"""``lidarcap stress``: how well does a checkpoint work with this sensor at 12, 20, 28 m?

For every sensor and distance the simulator generates a *matched* test set: the same motions,
bodies, seeds, azimuths and facings in every setting (one generation config per setting, equal
but for the sensor and the distance, so shard ``i`` draws the same choices everywhere), only the
sensor and the distance change. People stay at the distance:

- motions on the spot (waving, boxing, ...) use a ``standing`` placement at d, azimuth drawn in the
  scene's band, facing drawn in [0, 360) deg;
- travelling motions (mean horizontal speed > 0.2 m/s: walking, running, side-stepping) walk back
  and forth on a radial ``line`` from d - 1 to d + 1 m (azimuth drawn), facing along it.

Each setting's sets are cached under ``OUT/sets/`` (one ``simlidar generate`` folder per group,
named by its config hash; an interrupted one is finished with the generator's resume, and the
temporary files a kill leaves under ``OUT`` are removed on the next run), merged into one LiDARCap
file per setting, and scored with ``lidarcap.evaluate.evaluate_file``. Generation workers never see
Ctrl-C (``simlidar.interrupts``): it gives one line and exit 130, and a re-run reuses what is done.
Outputs: ``OUT/stress.csv`` (one row per sensor and distance) and ``OUT/stress_<metric>.png``
(metric against distance per sensor, with the mean number of points on the person on a second
axis: the LiDARCap paper's Fig. 9a for any sensor).
"""

from __future__ import annotations

import csv
import functools
import hashlib
import io
import json
from pathlib import Path
from typing import Annotated

import h5py
import numpy as np
from pydantic import Field
from tqdm import tqdm

from simlidar.atomic import leftover_temporaries, write_figure_atomic, write_text_atomic
from simlidar.body import load_body
from simlidar.formats.hdf5_out import hdf5_atomic
from simlidar.errors import fail
from simlidar.formats.lidarcap import KEYS, export_lidarcap
from simlidar.formats.sequence import SequenceFile
from simlidar.generate.config import load_generation_config
from simlidar.generate.engine import read_manifest, run_generation
from simlidar.generate.schema import Clothing
from simlidar.motion import list_actions, make_action
from simlidar.motion.paths import LOCOMOTION_SPEED
from simlidar.schema import Schema
from simlidar.sensor import load_sensor
from lidarcap.checkpoint import load_checkpoint, model_from_checkpoint
from lidarcap.evaluate import evaluate_file
from lidarcap.metrics import METRIC_LABELS

DEFAULT_MOTIONS = ("walking", "waving", "boxing", "squatting", "jumping_jacks", "picking_up")
METRICS = ("mpjpe_mm", "pa_mpjpe_mm", "pve_mm", "pck_0.3", "pck_0.5", "accel_m_per_s2")
LINE_HALF_LENGTH_M = 1.0


class StressSpec(Schema):
    """One stress run: every sensor x distance, the same people in each (validated like every
    config: ``simlidar.schema``).

    sensors: preset names or sensor YAML paths; distances: metres from the sensor; motions: library
    actions; frames: frames per sequence (duration = frames / sensor rate); bodies: body count
    (body 0 = the mean shape, as ``simlidar generate``); clothing: ``none`` or the outfits drawn per
    person (``bodies.clothing`` of ``simlidar generate``); body_model: the checkpoint's SMPL layer.
    """

    sensors: list[Annotated[str, Field(min_length=1)]] = Field(min_length=1)
    distances: list[Annotated[float, Field(gt=LINE_HALF_LENGTH_M, le=1000.0)]] = Field(min_length=1)
    motions: list[Annotated[str, Field(min_length=1)]] = Field(list(DEFAULT_MOTIONS), min_length=1)
    scene: str = "open-field"
    frames: int = Field(32, ge=1, le=100_000)
    bodies: int = Field(2, ge=1, le=1000)
    clothing: Clothing = "none"
    seed: int = Field(0, ge=0)
    body_model: str = "open"


def parse_distances(text: str) -> list[float]:
    """``"12:28:4"`` -> [12, 16, 20, 24, 28] (start:stop:step, stop included) or ``"12,20,28"``, metres."""
    try:
        if ":" in text:
            start, stop, step = (float(x) for x in text.split(":"))
            if step <= 0 or stop < start:
                raise ValueError
            vals = list(np.round(np.arange(start, stop + step * 1e-6, step), 6))
        else:
            vals = [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise fail("--distances", None, f"start:stop:step (step > 0) or a comma list of metres, got {text!r}") from None
    if not vals or min(vals) <= LINE_HALF_LENGTH_M:
        raise fail("--distances", None, f"distances above {LINE_HALF_LENGTH_M} m, got {text!r}")
    return [float(v) for v in vals]


def travelling_motions(motions: list[str], duration_s: float) -> set[str]:
    """The motions whose mean horizontal speed exceeds ``simlidar.motion.paths.LOCOMOTION_SPEED``
    (the threshold at which ``place_motion`` bends a motion onto its path), m/s. Kept per
    (motions, duration): every setting of a stress run or a study asks the same."""
    return set(_travelling(tuple(motions), float(duration_s)))


@functools.lru_cache(maxsize=64)
def _travelling(motions: tuple[str, ...], duration_s: float) -> frozenset[str]:
    known = set(list_actions())
    out = set()
    for name in motions:
        if name not in known:
            raise fail("--motions", name, f"a library action ({', '.join(sorted(known))})")
        m = make_action(name, duration_s=duration_s + 1.0, fps=30.0, seed=0)
        path = np.linalg.norm(np.diff(m.trans[:, :2], axis=0), axis=1).sum()
        if path / m.duration_s > LOCOMOTION_SPEED:
            out.add(name)
    return frozenset(out)


def setting_configs(spec: StressSpec, sensor: str, distance: float) -> dict[str, dict]:
    """The generation configs (one per group, ``still`` / ``moving``) of one sensor and distance;
    a sequence is ``spec.frames`` sweeps at the sensor's own rate."""
    rate = load_sensor(sensor).rate_hz
    moving = travelling_motions(spec.motions, spec.frames / rate)
    bodies = {"model": spec.body_model, "population": "mean", "count": spec.bodies}  # body 0 the mean shape (not recorded)
    if spec.clothing != "none":  # absent at its default: the sets of unclothed runs keep their config hash
        bodies["clothing"] = list(spec.clothing)
    placements = {
        "still": {"type": "standing", "distance": distance},
        "moving": {"type": "line", "from": distance - LINE_HALF_LENGTH_M, "to": distance + LINE_HALF_LENGTH_M},
    }
    out = {}
    for group, placement in placements.items():
        motions = [m for m in spec.motions if (m in moving) == (group == "moving")]
        if motions:
            out[group] = {
                "name": f"stress-{group}", "seed": spec.seed, "duration_s": spec.frames / rate, "sensors": [sensor],
                "scenes": [spec.scene], "motions": motions, "bodies": bodies,
                "placements": [placement], "simulation": {"store": "people"},
                "export": {"test_fraction": 0.0, "min_points": 1},
            }  # fmt: skip
    return out


def _slug(text: str) -> str:
    return "".join(c if c.isalnum() or c in "-." else "-" for c in Path(text).stem)[:32]


def build_group(config: dict, sets_dir: Path, workers: int = 1) -> tuple[Path, dict]:
    """Generate (or reuse, or finish) one group's set; returns (its folder, its manifest)."""
    cfg = load_generation_config(config, source="lidarcap stress")
    place = config["placements"][0]
    d = place.get("distance", (place.get("from", 0) + place.get("to", 0)) / 2)
    folder = sets_dir / f"{_slug(config['sensors'][0])}_{config['scenes'][0]}_{d:g}m_{config['name']}_{cfg.config_hash[:10]}"
    manifest = read_manifest(folder)
    if manifest is not None and manifest.get("complete") and (folder / "lidarcap_train.hdf5").is_file():
        return folder, manifest
    manifest = run_generation(cfg, folder, workers=workers, resume=manifest is not None, quiet=True)
    export_lidarcap(folder, manifest, body_model=config["bodies"]["model"], test_fraction=0.0, seed=int(config["seed"]))
    return folder, manifest


def merge_lidarcap(paths: list[Path], out: Path) -> Path:
    """Concatenate LiDARCap files (official keys and ``is_padding``) into ``out``, keeping every
    sequence boundary (each input is padded to multiples of 16, so the result is too)."""
    keys = (*KEYS, "is_padding")
    arrays: dict[str, list[np.ndarray]] = {k: [] for k in keys}
    starts, n, attrs = [], 0, {}
    for p in paths:
        with h5py.File(p, "r") as f:
            for k in keys:
                arrays[k].append(f[k][()])
            starts.append(np.asarray(f.attrs["sequence_starts"], dtype=np.int64) + n)
            n += f["pose"].shape[0]
            attrs = {k: v for k, v in f.attrs.items() if k != "sequence_starts"}
    with hdf5_atomic(out, suffix=".hdf5") as f:
        for k in keys:
            f[k] = np.concatenate(arrays[k])
        f.attrs.update(attrs)
        f.attrs["sequence_starts"] = np.concatenate(starts) if starts else np.zeros(0, np.int64)
    return out


def person_points(folder: Path, manifest: dict) -> np.ndarray:
    """Returns on the person (primary person, every frame of every shard), counts."""
    counts = []
    for e in manifest["shards"]:
        with SequenceFile(folder / e["file"]) as seq:
            counts.append(seq.people("num_points")[:, 0])
    return np.concatenate(counts) if counts else np.zeros(0)


def matched_set(spec: StressSpec, sensor: str, distance: float, sets_dir: Path, workers: int = 1) -> tuple[Path, np.ndarray]:
    """The matched test set of one sensor and distance, generated under ``sets_dir`` (or reused):
    the merged LiDARCap file and the points on the person per frame."""
    folders = [build_group(c, sets_dir, workers) for c in setting_configs(spec, sensor, distance).values()]
    key = hashlib.sha256(json.dumps([f.name for f, _ in folders]).encode()).hexdigest()[:10]
    merged = sets_dir / f"{_slug(sensor)}_{spec.scene}_{distance:g}m_{key}.hdf5"
    if not merged.is_file():
        merge_lidarcap([f / "lidarcap_train.hdf5" for f, _ in folders], merged)
    return merged, np.concatenate([person_points(f, m) for f, m in folders])


def run_stress(ckpt: str | Path, spec: StressSpec, out_dir: str | Path, workers: int = 1, device: str = "cpu",
               batch_size: int = 8) -> list[dict]:
    """Generate (or reuse) every setting, score the checkpoint on each, write stress.csv and the plots."""
    state = load_checkpoint(ckpt)
    model = model_from_checkpoint(state, device)
    body = load_body(state["config"]["body"], device=device)
    out = Path(out_dir)
    sets_dir = out / "sets"
    sets_dir.mkdir(parents=True, exist_ok=True)
    # temporary files of a killed run: stress.csv and the plots next to OUT's other files, every
    # file under sets/ (which is all this command's; a group's own folder is also swept by resume)
    leftover_temporaries(out, remove=True, recursive=False)
    leftover_temporaries(sets_dir, remove=True)
    rows = []
    settings = [(s, d) for s in spec.sensors for d in spec.distances]
    bar = tqdm(settings, desc="stress", unit="setting", dynamic_ncols=True)
    for sensor, distance in bar:
        bar.set_postfix(sensor=sensor, d=f"{distance:g} m", step="generate")
        path, npts = matched_set(spec, sensor, distance, sets_dir, workers)
        bar.set_postfix(sensor=sensor, d=f"{distance:g} m", step="evaluate")
        res = evaluate_file(model, body, path, state.get("mean_rotmats"), batch_size, device)
        with h5py.File(path, "r") as f:
            frames = int(f["pose"].shape[0])
        row = {"sensor": sensor, "distance_m": distance, "points_mean": float(npts.mean()) if npts.size else 0.0,
               "frames": frames, **{k: res["model"][k] for k in (*METRICS, "accel_mm_per_frame2")}}  # fmt: skip
        if "mean_pose" in res:
            row["mean_pose_mpjpe_mm"] = res["mean_pose"]["mpjpe_mm"]
        rows.append(row)
    write_csv(out / "stress.csv", rows)
    plot_stress(rows, out)
    return rows


def write_csv(path: Path, rows: list[dict]) -> None:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(dict.fromkeys(k for r in rows for k in r)))
    w.writeheader()
    w.writerows(rows)
    write_text_atomic(path, buf.getvalue())


def format_rows(rows: list[dict]) -> str:
    """A plain-text table: one line per sensor and distance."""
    head = f"{'sensor':<16}{'d (m)':>7}{'points':>8}{'MPJPE':>8}{'PA-MPJPE':>10}{'PVE':>8}{'PCK.3':>7}{'PCK.5':>7}{'Accel m/s2':>12}"
    lines = [head]
    for r in rows:
        lines.append(f"{r['sensor']:<16}{r['distance_m']:>7g}{r['points_mean']:>8.0f}{r['mpjpe_mm']:>8.1f}{r['pa_mpjpe_mm']:>10.1f}"
                     f"{r['pve_mm']:>8.1f}{r['pck_0.3']:>7.3f}{r['pck_0.5']:>7.3f}{r['accel_m_per_s2']:>12.2f}")  # fmt: skip
    return "\n".join(lines)


def plot_stress(rows: list[dict], out: Path) -> list[Path]:
    """One PNG per metric: the metric (solid) and the mean points on the person (dashed, right
    axis) against distance, one colour per sensor."""
    # lazy: matplotlib draws figures only
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sensors = list(dict.fromkeys(r["sensor"] for r in rows))
    written = []
    for metric in METRICS:
        fig, ax = plt.subplots(figsize=(6.4, 4.2))
        ax2 = ax.twinx()
        for i, s in enumerate(sensors):
            rs = sorted((r for r in rows if r["sensor"] == s), key=lambda r: r["distance_m"])
            d = [r["distance_m"] for r in rs]
            colour = f"C{i % 10}"
            ax.plot(d, [r[metric] for r in rs], "o-", color=colour, label=s)
            ax2.plot(d, [r["points_mean"] for r in rs], "s--", color=colour, alpha=0.5)
        ax.set_xlabel("distance from the sensor (m)")
        ax.set_ylabel(METRIC_LABELS[metric] + " (solid)")
        ax2.set_ylabel("mean points on the person (dashed)")
        ax.grid(alpha=0.3)
        ax.legend(title="sensor", fontsize=8)
        ax.set_title(f"{METRIC_LABELS[metric]} against distance")
        fig.tight_layout()
        path = out / f"stress_{metric.replace('.', '')}.png"
        written.append(write_figure_atomic(fig, path, dpi=110))
    return written
