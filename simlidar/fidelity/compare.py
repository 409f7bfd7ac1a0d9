"""Real people against their matched simulations: per person and in aggregate.

Per person (``person_record``): the real count against the simulated draws (the ratio to their
median, the real count's percentile among them, the draws' 16-84 % interval), rings hit
(vertical extent), points per ring hit (horizontal width), intensity medians, and the spread of
range along the beam (surface thickness: 1.4826 x the median absolute deviation of the crop's
ranges, m).

In aggregate (``aggregate``), with bootstrap intervals over people (``BOOTSTRAP`` resamples,
16-84 %, a 68 % interval, and 2.5-97.5 %): the geometric mean of real / simulated-median counts;
the fall-off exponent b of count ~ d^b (least squares in log-log over people), real and
simulated; the same ratio for points per ring and rings hit; the intensity medians' ratio per
distance band; and the two-sample Kolmogorov-Smirnov distance between all real and all
simulated person intensities.
"""

from __future__ import annotations

import numpy as np
from scipy.stats import ks_2samp

from simlidar.fidelity.match import MatchedPerson
from simlidar.realscan.crop import PersonCrop

BOOTSTRAP = 2000
DISTANCE_BANDS_M = ((0.0, 15.0), (15.0, 25.0), (25.0, np.inf))
INTERVALS = {"68": (16.0, 84.0), "95": (2.5, 97.5)}


def points_per_ring(crop: PersonCrop) -> float:
    """Points per ring hit (the person's horizontal width in points); NaN without rings."""
    return crop.num_points / crop.rings_hit if crop.rings_hit else float("nan")


def range_spread_m(crop: PersonCrop) -> float:
    """The spread of range along the beam (surface thickness): 1.4826 x the median absolute
    deviation of the crop's ranges, m; NaN without points."""
    r = np.asarray(crop.range_m, dtype=np.float64)
    return float(1.4826 * np.median(np.abs(r - np.median(r)))) if len(r) else float("nan")


def _median_intensity(crops: list[PersonCrop]) -> float:
    vals = [c.intensity for c in crops if c.intensity is not None and len(c.intensity)]
    return float(np.median(np.concatenate(vals))) if vals else float("nan")


def person_record(m: MatchedPerson) -> dict:
    """The JSON record of one real person and its draws (module docstring)."""
    real, sims = m.real, m.sims
    counts = np.array([s.num_points for s in sims], dtype=np.float64)
    med = float(np.median(counts))
    n = real.num_points
    return {
        "frame": m.frame, "index": real.box_index, "distance_m": round(real.distance_xy_m, 3),
        "azimuth_deg": round(float(np.degrees(real.azimuth_rad)), 2), "heading_deg": round(float(np.degrees(real.heading_rad)), 2),
        "height_m": round(real.height_m, 3), "mount_height_m": round(m.mount_height_m, 3), "mount_height_from": m.height_from,
        "occluded": real.occluded, "ground_fit": real.ground_fit, "ring_source": real.ring_source,
        "real_points": n, "sim_points_median": med,
        "sim_points_interval": [float(np.percentile(counts, 16)), float(np.percentile(counts, 84))],
        "sim_points": counts.astype(int).tolist(),
        "real_over_sim": n / med if med > 0 else None,
        "real_percentile": float(100.0 * (np.mean(counts < n) + 0.5 * np.mean(counts == n))),
        "real_rings_hit": real.rings_hit, "sim_rings_hit_median": float(np.median([s.rings_hit for s in sims])),
        "real_points_per_ring": points_per_ring(real), "sim_points_per_ring_median": float(np.nanmedian([points_per_ring(s) for s in sims])),
        "real_intensity_median": _median_intensity([real]), "sim_intensity_median": _median_intensity(sims),
        "real_range_spread_m": range_spread_m(real), "sim_range_spread_m_median": float(np.nanmedian([range_spread_m(s) for s in sims])),
        "sim_on_person": int(m.on_person[:, 0].sum()), "sim_on_person_inside_box": int(m.on_person[:, 1].sum()),
        "sim_mixed_on_person": int(m.on_person[:, 2].sum()),
    }  # fmt: skip


def bootstrap(stats: dict, n: int, seed: int) -> dict:
    """``{name: {"value", "interval"}}`` of each statistic ``stats[name](indices)`` over ``n``
    people: its value on everyone and its 68 % / 95 % percentile intervals over ``BOOTSTRAP``
    resamples of the people (seeded)."""
    idx = np.random.default_rng([seed, 0xB007]).integers(0, n, (BOOTSTRAP, n))
    everyone = np.arange(n)
    return {name: {"value": f(everyone), "interval": percentile_interval(np.array([f(i) for i in idx]))}
            for name, f in stats.items()}  # fmt: skip


def percentile_interval(samples: np.ndarray) -> dict:
    """``{"68": [lo, hi], "95": [lo, hi]}`` percentiles of the finite ``samples`` (None without any)."""
    s = samples[np.isfinite(samples)]
    if not len(s):
        return {k: None for k in INTERVALS}
    return {k: [float(np.percentile(s, lo)), float(np.percentile(s, hi))] for k, (lo, hi) in INTERVALS.items()}


def _geomean(ratios: np.ndarray) -> float:
    r = ratios[np.isfinite(ratios) & (ratios > 0)]
    return float(np.exp(np.mean(np.log(r)))) if len(r) else float("nan")


def _falloff(d: np.ndarray, n: np.ndarray) -> float:
    ok = (n > 0) & (d > 0)
    if ok.sum() < 2 or np.ptp(np.log(d[ok])) == 0:
        return float("nan")
    return float(np.polyfit(np.log(d[ok]), np.log(n[ok]), 1)[0])


def _ks(a: np.ndarray, b: np.ndarray) -> float | None:
    if not len(a) or not len(b):
        return None
    return float(ks_2samp(a, b).statistic)


def aggregate(records: list[dict], matched: list[MatchedPerson], seed: int = 0) -> dict:
    """The aggregate figures over people (module docstring), bootstrap intervals from ``seed``."""
    d = np.array([r["distance_m"] for r in records], dtype=np.float64)
    real = np.array([r["real_points"] for r in records], dtype=np.float64)
    sim = np.array([r["sim_points_median"] for r in records], dtype=np.float64)
    ppr = np.array([(r["real_points_per_ring"] or np.nan) / r["sim_points_per_ring_median"] for r in records])
    rings = np.array([r["real_rings_hit"] / r["sim_rings_hit_median"] if r["sim_rings_hit_median"] > 0 else np.nan
                      for r in records])
    stats = {
        "geomean_real_over_sim": lambda i: _geomean(real[i] / sim[i]),
        "falloff_real": lambda i: _falloff(d[i], real[i]),
        "falloff_sim": lambda i: _falloff(d[i], sim[i]),
        "points_per_ring_real_over_sim": lambda i: _geomean(ppr[i]),
        "rings_hit_real_over_sim": lambda i: _geomean(rings[i]),
    }
    out: dict = {"people": len(records), "frames": len({r["frame"] for r in records}),
                 "distance_m": [float(d.min()), float(d.max())] if len(d) else None, "bootstrap": BOOTSTRAP}
    stats["falloff_difference"] = lambda i: stats["falloff_real"](i) - stats["falloff_sim"](i)
    out.update(bootstrap(stats, len(records), seed))
    real_i = [m.real.intensity for m in matched if m.real.intensity is not None]
    sim_i = [s.intensity for m in matched for s in m.sims if s.intensity is not None]
    ri = np.concatenate(real_i) if real_i else np.zeros(0)
    si = np.concatenate(sim_i) if sim_i else np.zeros(0)
    out["intensity_ks"] = _ks(ri, si)
    out["intensity_median_real"] = float(np.median(ri)) if len(ri) else None
    out["intensity_median_sim"] = float(np.median(si)) if len(si) else None
    bands = []
    for lo, hi in DISTANCE_BANDS_M:
        sel = [m for m in matched if lo <= m.real.distance_xy_m < hi]
        r = _median_intensity([m.real for m in sel])
        s = _median_intensity([c for m in sel for c in m.sims])
        bands.append({"band_m": [lo, None if np.isinf(hi) else hi], "people": len(sel), "real_median": r, "sim_median": s,
                      "real_over_sim": r / s if sel and s > 0 else None})
    out["intensity_by_distance"] = bands
    on = sum(r["sim_on_person"] for r in records)
    out["sim_person_points_inside_box"] = sum(r["sim_on_person_inside_box"] for r in records) / on if on else None
    return out
