"""``fidelity.json``, ``fidelity.md`` and ``fidelity.png``: the comparison written atomically."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from simlidar.atomic import write_figure_atomic, write_text_atomic


def _clean(v):
    """JSON-safe: NaN and inf become null."""
    if isinstance(v, dict):
        return {k: _clean(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_clean(x) for x in v]
    if isinstance(v, (float, np.floating)):
        return None if not math.isfinite(float(v)) else float(v)
    if isinstance(v, np.integer):
        return int(v)
    return v


def _fmt(x, digits: int = 2) -> str:
    return "—" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{x:.{digits}f}"


def figure_text(entry: dict, digits: int = 2) -> str:
    """A bootstrapped figure ``{"value", "interval": {"68": [lo, hi]}}`` as "value [lo, hi]"."""
    iv = entry["interval"]["68"]
    return f"{_fmt(entry['value'], digits)} [{_fmt(iv[0], digits)}, {_fmt(iv[1], digits)}]" if iv else _fmt(entry["value"], digits)


def markdown(report: dict) -> str:
    a, setup = report["aggregate"], report["setup"]
    lines = [
        f"# Fidelity: {report['real']} against `{report['sensor']}`", "",
        f"{a['people']} real people in {a['frames']} frames, {_fmt(a['distance_m'][0], 1)}–{_fmt(a['distance_m'][1], 1)} m; "
        f"{setup['draws']} matched draws each (population `{setup['population']}`, motions {', '.join(setup['motions'])}). "
        "Intervals: bootstrap over people, 68 %.", "",
        "| figure | value [68 % interval] |", "|---|---|",
        f"| geometric mean real / simulated points | {figure_text(a['geomean_real_over_sim'])} |",
        f"| fall-off exponent, real | {figure_text(a['falloff_real'])} |",
        f"| fall-off exponent, simulated | {figure_text(a['falloff_sim'])} |",
        f"| fall-off difference (real − simulated) | {figure_text(a['falloff_difference'])} |",
        f"| points per ring, real / simulated | {figure_text(a['points_per_ring_real_over_sim'])} |",
        f"| rings hit, real / simulated | {figure_text(a['rings_hit_real_over_sim'])} |",
        f"| intensity median, real / simulated | {_fmt(a['intensity_median_real'], 3)} / {_fmt(a['intensity_median_sim'], 3)} |",
        f"| intensity KS distance | {_fmt(a['intensity_ks'], 3)} |", "",
        "| distance band (m) | people | real intensity median | simulated | real / simulated |", "|---|---|---|---|---|",
    ]
    for b in a["intensity_by_distance"]:
        hi = "∞" if b["band_m"][1] is None else f"{b['band_m'][1]:g}"
        lines.append(f"| {b['band_m'][0]:g}–{hi} | {b['people']} | {_fmt(b['real_median'], 3)} | {_fmt(b['sim_median'], 3)} | {_fmt(b['real_over_sim'])} |")
    lines += ["", "| frame | box | distance (m) | real points | simulated median [16–84 %] | real / sim | percentile | rings real / sim | points per ring real / sim |",
              "|---|---|---|---|---|---|---|---|---|"]
    for r in report["people"]:
        iv = r["sim_points_interval"]
        lines.append(f"| {r['frame']} | {r['index']} | {r['distance_m']:.1f} | {r['real_points']} | {r['sim_points_median']:.0f} "
                     f"[{iv[0]:.0f}, {iv[1]:.0f}] | {_fmt(r['real_over_sim'])} | {r['real_percentile']:.0f} | "
                     f"{r['real_rings_hit']} / {r['sim_rings_hit_median']:.0f} | {_fmt(r['real_points_per_ring'], 1)} / {_fmt(r['sim_points_per_ring_median'], 1)} |")
    return "\n".join(lines) + "\n"


def figure(report: dict):
    """Two panels: points against distance (real dots, simulated median and 16-84 % bars, log-log,
    with both fall-off fits), and the person intensities' histograms."""
    # lazy: matplotlib draws figures only
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    people, a = report["people"], report["aggregate"]
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.2))
    d = np.array([r["distance_m"] for r in people])
    real = np.array([r["real_points"] for r in people], dtype=float)
    med = np.array([r["sim_points_median"] for r in people])
    lo = np.array([r["sim_points_interval"][0] for r in people])
    hi = np.array([r["sim_points_interval"][1] for r in people])
    ax.errorbar(d * 1.01, med, yerr=[med - lo, hi - med], fmt="s", ms=4, color="tab:orange", label="simulated (median, 16–84 %)")
    ax.plot(d, real, "o", color="tab:blue", label="real")
    grid = np.linspace(d.min(), d.max(), 50) if len(d) else np.zeros(0)
    for key, vals, colour in (("falloff_real", real, "tab:blue"), ("falloff_sim", med, "tab:orange")):
        b = a[key]["value"]
        if b is not None and np.isfinite(b) and (vals > 0).any():
            ok = vals > 0
            c = np.mean(np.log(vals[ok]) - b * np.log(d[ok]))
            ax.plot(grid, np.exp(c) * grid ** b, "--", color=colour, lw=1, label=f"d^{b:.2f}")
    ax.set(xscale="log", yscale="log", xlabel="distance (m)", ylabel="points on the person",
           title=f"geomean real/sim {_fmt(a['geomean_real_over_sim']['value'])}")
    ax.legend(fontsize=8)
    ri, si = report["_intensities"]
    if len(ri) and len(si):
        top = float(np.percentile(np.concatenate([ri, si]), 99.5)) or 1.0
        bins = np.linspace(0.0, top, 40)
        bx.hist(ri, bins, density=True, alpha=0.6, label="real")
        bx.hist(si, bins, density=True, alpha=0.6, label="simulated")
        bx.legend(fontsize=8)
    bx.set(xlabel="intensity (as stored)", ylabel="density", title=f"person intensities, KS {_fmt(a['intensity_ks'], 3)}")
    fig.suptitle(f"{report['real']} vs {report['sensor']}", fontsize=10)
    fig.tight_layout()
    return fig


def write_report(report: dict, out: Path) -> list[Path]:
    """``fidelity.json`` (records and aggregate), ``fidelity.md`` and ``fidelity.png`` under ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    data = _clean({k: v for k, v in report.items() if not k.startswith("_")})
    paths = [out / "fidelity.json", out / "fidelity.md", out / "fidelity.png"]
    write_text_atomic(paths[0], json.dumps(data, indent=1) + "\n")
    write_text_atomic(paths[1], markdown(data))
    # lazy: matplotlib draws figures only
    import matplotlib.pyplot as plt

    fig = figure({**data, "_intensities": report["_intensities"]})
    write_figure_atomic(fig, paths[2], dpi=110)
    plt.close(fig)
    return paths
