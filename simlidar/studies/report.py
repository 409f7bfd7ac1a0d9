"""Sweep outputs: ``sweep.csv`` (one row per setting) and ``sweep.png`` (points on the person
against distance, log-log, per sensor setting, with the fitted exponent and the analytic curve)."""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np

from simlidar.atomic import write_figure_atomic, write_text_atomic
from simlidar.studies.analytic import fit_power_law

FIRST_COLUMNS = ["sensor", "columns", "noise_m", "distance_m", "samples", "points_mean", "points_min", "points_max",
                 "points_std", "points_analytic", "sim_over_analytic", "beams_on_body", "parts_visible_mean",
                 "parts_visible_min"]


def write_csv(rows: list[dict], path: str | Path) -> Path:
    """Write the rows (dicts with the same keys) as CSV, atomically; floats to 6 significant digits."""
    keys = FIRST_COLUMNS + sorted({k for r in rows for k in r} - set(FIRST_COLUMNS))
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=keys, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})
    write_text_atomic(path, buf.getvalue())
    return Path(path)


def series_key(row: dict) -> tuple:
    return (row["sensor"], int(row["columns"]), float(row["noise_m"]))


def group_series(rows: list[dict]) -> dict[tuple, list[dict]]:
    """Rows grouped by (sensor, columns, noise), each sorted by distance."""
    out: dict[tuple, list[dict]] = {}
    for r in rows:
        out.setdefault(series_key(r), []).append(r)
    return {k: sorted(v, key=lambda r: float(r["distance_m"])) for k, v in out.items()}


def exponents(rows: list[dict]) -> dict[tuple, tuple[float, float]]:
    """Fitted exponent k of points_mean ~ d^-k per series, simulated and analytic: {key: (k_sim, k_analytic)}."""
    out = {}
    for key, rs in group_series(rows).items():
        d = np.array([float(r["distance_m"]) for r in rs])
        out[key] = (fit_power_law(d, np.array([float(r["points_mean"]) for r in rs]))[0],
                    fit_power_law(d, np.array([float(r["points_analytic"]) for r in rs]))[0])
    return out


def plot_sweep(rows: list[dict], path: str | Path, title: str = "") -> Path:
    """Write the sweep figure (PNG, atomically). Several distances: log-log points against distance
    (markers = simulated mean with min-max bars, dashed = analytic); one distance: one bar per setting."""
    # lazy: matplotlib draws figures only
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    series = group_series(rows)
    fig, ax = plt.subplots(figsize=(7.5, 5.0), dpi=110)
    many = any(len(rs) > 1 for rs in series.values())
    fits = exponents(rows)
    for i, (key, rs) in enumerate(series.items()):
        color = f"C{i % 10}"
        label = f"{key[0]} {key[1]} col" + (f" noise {key[2]:g} m" if key[2] else "")
        mean = np.array([float(r["points_mean"]) for r in rs])
        lo = mean - np.array([float(r["points_min"]) for r in rs])
        hi = np.array([float(r["points_max"]) for r in rs]) - mean
        ana = np.array([float(r["points_analytic"]) for r in rs])
        if many:
            d = np.array([float(r["distance_m"]) for r in rs])
            k_sim, k_ana = fits[key]
            ax.errorbar(d, mean, yerr=[lo, hi], fmt="o-", color=color, ms=4, capsize=2,
                        label=f"{label}: d^-{k_sim:.2f} (analytic d^-{k_ana:.2f})")
            ax.plot(d, ana, "--", color=color, lw=1)
        else:
            ax.bar(i, mean[0], yerr=[lo, hi], color=color, alpha=0.7, capsize=3, label=label)
            ax.plot([i - 0.4, i + 0.4], [ana[0], ana[0]], "--", color="k", lw=1)
    if many:
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("horizontal distance to the person (m)")
        ticks = sorted({float(r["distance_m"]) for r in rows})
        ax.set_xticks(ticks)
        ax.set_xticklabels([f"{t:g}" for t in ticks])
        ax.minorticks_off()
    else:
        ax.set_xticks(range(len(series)))
        ax.set_xticklabels([f"{k[0]}\n{k[1]}" for k in series], fontsize=8)
        ax.set_xlabel(f"sensor setting at {float(rows[0]['distance_m']):g} m (dashed: analytic)")
    ax.set_ylabel("points on the person per sweep")
    ax.set_title(title or "points on the person (markers: simulated mean, min-max; dashed: analytic)", fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    return write_figure_atomic(fig, path)
