"""Dataset report (``simlidar report DIR``): the picture a user checks before training.

``DIR/report.png``: (a) histogram of person distances, (b) points on a person against distance,
per sensor (every person-frame, with the per-2 m median), (c) person-frames per action, (d)
person-frames per body, (e) SMPL part visibility: the share of person-frames (with at least one
point) in which each of the 24 parts has a point. ``DIR/report.md`` holds the same numbers as
tables. Distance = horizontal distance from the sensor to the person's pelvis joint
(``people/joints_sensor``), metres; points = ``people/num_points``.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from simlidar.atomic import write_figure_atomic, write_text_atomic
from simlidar.body import SMPL_JOINT_NAMES
from simlidar.formats.locate import dataset_sequences
from simlidar.formats.sequence import SequenceFile
from simlidar.limits import parse_json


@dataclass
class DatasetStats:
    """Per person-frame arrays over every sequence of a dataset, plus part counts."""

    sequences: int = 0
    frames: int = 0
    points: int = 0
    distance_m: list[np.ndarray] = field(default_factory=list)  # (n,) per sequence-person
    num_points: list[np.ndarray] = field(default_factory=list)
    sensor: list[str] = field(default_factory=list)
    action: list[str] = field(default_factory=list)
    body: list[str] = field(default_factory=list)
    part_frames: np.ndarray = field(default_factory=lambda: np.zeros(24, np.int64))  # person-frames in which part j has a point
    seen_frames: int = 0  # person-frames with at least one point
    part_points: np.ndarray = field(default_factory=lambda: np.zeros(24, np.int64))

    def flat(self, key: str) -> np.ndarray:
        return np.concatenate(getattr(self, key)) if getattr(self, key) else np.zeros(0)

    def labels(self, key: str) -> np.ndarray:
        """A label per person-frame (``sensor``, ``action`` or ``body``)."""
        return np.concatenate([np.full(len(d), v, dtype=object) for d, v in zip(self.distance_m, getattr(self, key))]) \
            if self.distance_m else np.zeros(0, dtype=object)  # fmt: skip


def _action_name(motion: str) -> str:
    """``library:walking`` -> ``walking``; a file path -> its stem."""
    return motion.split(":", 1)[1] if motion.startswith("library:") else Path(motion.split(":", 1)[-1]).stem


def sequence_part_counts(seq: SequenceFile) -> np.ndarray:
    """(F, K, 24) points of each person on each SMPL part per frame (one bincount)."""
    n_frames, n_people = seq.f["people/num_points"].shape
    inst = seq.f["points/instance"][()].astype(np.int64)
    part = seq.f["points/body_part"][()].astype(np.int64)
    frame = np.repeat(np.arange(n_frames), np.diff(seq.offsets))
    on = (inst > 0) & (inst <= n_people) & (part >= 0) & (part < 24)
    key = (frame[on] * n_people + inst[on] - 1) * 24 + part[on]
    return np.bincount(key, minlength=n_frames * n_people * 24).reshape(n_frames, n_people, 24)


def collect_stats(folder: str | Path) -> DatasetStats:
    """Read every sequence of a dataset folder into :class:`DatasetStats`."""
    st = DatasetStats()
    for path in dataset_sequences(folder):
        with SequenceFile(path) as seq:
            attrs = seq.attrs
            joints = seq.people("joints_sensor")
            counts = seq.people("num_points")
            motions = parse_json(attrs.get("motions", "[]"), f"{path}: motions")
            people = parse_json(attrs.get("people", "[]"), f"{path}: people")
            parts = sequence_part_counts(seq)
            st.sequences += 1
            st.frames += len(seq)
            st.points += int(seq.offsets[-1])
            for k in range(joints.shape[1]):
                st.distance_m.append(np.hypot(joints[:, k, 0, 0], joints[:, k, 0, 1]).astype(np.float64))
                st.num_points.append(counts[:, k].astype(np.float64))
                st.sensor.append(str(attrs.get("sensor_name", "?")))
                st.action.append(_action_name(motions[k]) if k < len(motions) else "?")
                st.body.append(f"body {people[k]['body']}" if k < len(people) and "body" in people[k] else "?")
            seen = parts.sum(-1) > 0
            st.seen_frames += int(seen.sum())
            st.part_frames += (parts > 0).reshape(-1, 24).sum(0)
            st.part_points += parts.reshape(-1, 24).sum(0)
    return st


def _binned_median(x: np.ndarray, y: np.ndarray, step: float = 2.0) -> tuple[np.ndarray, np.ndarray]:
    if len(x) == 0:
        return np.zeros(0), np.zeros(0)
    edges = np.arange(np.floor(x.min() / step) * step, x.max() + step, step)
    idx = np.digitize(x, edges) - 1
    centres, med = [], []
    for b in np.unique(idx):
        centres.append(edges[b] + step / 2)
        med.append(np.median(y[idx == b]))
    return np.asarray(centres), np.asarray(med)


def write_report_png(st: DatasetStats, out: Path, title: str) -> Path:
    # lazy: matplotlib draws figures only
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    d, n = st.flat("distance_m"), st.flat("num_points")
    sensors = st.labels("sensor")
    fig = plt.figure(figsize=(16, 9))
    gs = fig.add_gridspec(2, 3)
    ax = fig.add_subplot(gs[0, 0])
    ax.hist(d, bins=max(5, min(40, int(np.ptp(d) / 0.5) + 1 if len(d) else 5)), color="tab:blue")
    ax.set(xlabel="distance to sensor (m)", ylabel="person-frames", title="distance")
    ax = fig.add_subplot(gs[0, 1:])
    for s in sorted(set(sensors)):
        sel = sensors == s
        line = ax.plot(d[sel], n[sel], ".", ms=3, alpha=0.4)[0]
        cx, cy = _binned_median(d[sel], n[sel])
        ax.plot(cx, cy, "-o", ms=4, color=line.get_color(), label=f"{s} (median per 2 m)")
    ax.set(xlabel="distance to sensor (m)", ylabel="points on person", title="points per person against distance, per sensor")
    ax.set_yscale("symlog", linthresh=10)  # 0 points (person not seen) stays on the plot
    ticks = [t for t in (0, 5, 10, 20, 50, 100, 200, 500, 1000, 2000, 5000) if t <= max(10, n.max() if len(n) else 10) * 1.5]
    ax.set_yticks(ticks, [str(t) for t in ticks])
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right")
    for col, key in ((0, "action"), (1, "body")):
        ax = fig.add_subplot(gs[1, col])
        c = Counter(st.labels(key))
        names = sorted(c, key=lambda k: (-c[k], k))
        ax.barh(names[::-1], [c[k] for k in names[::-1]], color="tab:green" if key == "action" else "tab:purple")
        ax.set(xlabel="person-frames", title=f"per {key}")
    ax = fig.add_subplot(gs[1, 2])
    vis = st.part_frames / max(st.seen_frames, 1)
    ax.barh(SMPL_JOINT_NAMES[::-1], vis[::-1], color="tab:orange")
    ax.set(xlim=(0, 1), xlabel="share of seen person-frames with a point on the part", title="SMPL part visibility")
    ax.tick_params(axis="y", labelsize=7)
    fig.suptitle(f"{title}: {st.sequences} sequences, {st.frames} frames, {len(d)} person-frames, {st.points} points")
    fig.tight_layout()
    return write_figure_atomic(fig, out, dpi=100)


def _table(head: list[str], rows: list[list]) -> str:
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(str(v) for v in r) + " |" for r in rows]
    return "\n".join(lines)


def report_markdown(st: DatasetStats, title: str) -> str:
    d, n = st.flat("distance_m"), st.flat("num_points")
    sensors = st.labels("sensor")
    out = [f"# Dataset report: {title}", "", "![report](report.png)", "",
           f"{st.sequences} sequences, {st.frames} frames, {len(d)} person-frames, {st.points} points "
           f"({st.seen_frames} person-frames with at least one point on the person).", ""]  # fmt: skip
    if len(d):
        out += [f"Distance {d.min():.1f}–{d.max():.1f} m (median {np.median(d):.1f}); points per person "
                f"{int(n.min())}–{int(n.max())} (median {np.median(n):.0f}, mean {n.mean():.1f}).", ""]  # fmt: skip
    out += ["## Points per person against distance (median per 2 m bin)", ""]
    rows = []
    for s in sorted(set(sensors)):
        sel = sensors == s
        for cx, cy in zip(*_binned_median(d[sel], n[sel])):
            rows.append([s, f"{cx - 1:.0f}–{cx + 1:.0f}", f"{cy:.0f}", int(((d[sel] >= cx - 1) & (d[sel] < cx + 1)).sum())])
    out += [_table(["sensor", "distance (m)", "median points", "person-frames"], rows), ""]
    for key in ("action", "body"):
        c = Counter(st.labels(key))
        out += [f"## Per {key}", "", _table([key, "person-frames"], [[k, c[k]] for k in sorted(c, key=lambda k: (-c[k], k))]), ""]
    vis = st.part_frames / max(st.seen_frames, 1)
    share = st.part_points / max(int(st.part_points.sum()), 1)
    out += ["## SMPL part visibility", "", "Share of seen person-frames with a point on the part, and the part's share of all person points.", "",
            _table(["joint", "part", "visible", "share of points"],
                   [[j, name, f"{vis[j]:.2f}", f"{share[j]:.3f}"] for j, name in enumerate(SMPL_JOINT_NAMES)]), ""]  # fmt: skip
    return "\n".join(out)


def write_report(folder: str | Path) -> tuple[Path, Path]:
    """Write ``folder``/report.png and ``folder``/report.md; returns their paths."""
    folder = Path(folder)
    st = collect_stats(folder)
    title = folder.resolve().name
    png = write_report_png(st, folder / "report.png", title)
    md = folder / "report.md"
    write_text_atomic(md, report_markdown(st, title) + "\n")
    return png, md
