"""``simlidar calibrate``: fit the sensor parameters a datasheet does not pin down to real people.

The free parameters, each as a factor on the preset's own value (``PARAMETERS``): the beam's
horizontal and vertical divergence (what widens a person by partly covered beams: points per
ring, rings hit), the weak-return threshold (what loses far and grazing returns: the fall-off)
and the range noise (the spread of range along the beam). The loss over a set of real people is
the mean squared log ratio, real over the matched simulation's median (``simlidar.fidelity.match``),
of four statistics: points, points per ring, rings hit, range spread; each parameter's step
minimises it over the statistics that tell that parameter (``GOVERNS``: the range spread, noisy
on a few points, tells only the noise). The threshold is told by the counts (``threshold_from``
"counts", the default), or also by a statistic of its own that sees its cut ("energy"):
``energy_low``, the 10th percentile of the people's returns' raw energy (the reported intensity
taken back through the channel: the response ``intensity_gamma`` and, on a range-compensated
reflectivity channel, the fall-off at the point's range), relative to the pooled median reported
value, pooled over the people (and the draws, on the simulated side); its squared log ratio is
added to the points' term. The counts tell the threshold weakly (a factor 2.8 moves the far counts
by ~12 % in log: a known threshold x2.4 is recovered as x2.66 from simulated people, as x2.52
with "energy"); the weakest surviving returns' energy moves with it by about half as much in log.
Relative to the median it is free of the channel's scale, but it reads the response through the
preset's own, so a response off the real one biases it: on KITTI's people it asks for a threshold
x3 and the counts then for a beam 2.5 times wider, and the held-out loss doubles
(docs/VALIDATION.md), so it is not the default. Every evaluation uses the same draws (common random
numbers), so the loss is smooth in the parameters.

The search: coordinate descent over each parameter's grid of factors (``FACTORS``, steps of
sqrt 2), two passes; then each parameter is refined on half steps (``HALF_STEP``) about its best
factor and a parabola (in log factor) through the best three. The intensity channel's response
(``intensity_response``) is fitted on the simulation at the fitted parameters without new
sweeps: the response exponent ``intensity_gamma`` (a reflectivity channel, ``GAMMAS``) minimising
the Kolmogorov-Smirnov distance of the pooled intensities, each with the scale that matches the
real people's median (reported values are the scale times the response of what the beam caught,
so both apply to simulated values after the fact). Not fitted, and said so in the output: the
random drop probability (a uniform loss of points that the threshold and the divergence also
explain on a few people) and the intensity fall-off (a calibrated-reflectivity channel is
range-compensated).

Validation: leave one frame out. For each real frame, the fit on the other frames' people is
scored on its own people, beside the preset's defaults; the reported held-out loss is their mean.
The held-out intensity KS is given per frame, as the frames' mean, and pooled (``_pooled_``: every
frame's people read through the fit that did not see them, as one set; a frame of one or two
people alone is a KS of a few dozen points).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from scipy.stats import ks_2samp
from tqdm import tqdm

from simlidar.fidelity.compare import points_per_ring, range_spread_m
from simlidar.fidelity.match import MatchSetup, MatchedPerson, match_people
from simlidar.sensor.config import with_overrides

FACTORS = tuple(float(2.0 ** (k / 2)) for k in range(-2, 4))  # 0.5 ... 2.83
PARAMETERS = ("divergence_h", "divergence_v", "weak_drop_intensity", "noise_sigma_a_m")
STATISTICS = ("points", "points_per_ring", "rings_hit", "range_spread_m")
LOW_QUANTILE = 0.1
PASSES = 2
GAMMAS = tuple(round(0.30 + 0.05 * k, 2) for k in range(15))  # 0.30 ... 1.00: the reflectivity response exponents tried
HALF_STEP = 2.0 ** 0.25  # the refinement's step between grid factors
# the statistics that tell each parameter (the loss a coordinate step minimises; energy_low: pooled, module docstring)
GOVERNS = {"divergence_h": ("points", "points_per_ring"), "divergence_v": ("points", "rings_hit"),
           "weak_drop_intensity": ("points",), "noise_sigma_a_m": ("range_spread_m",)}
THRESHOLD_FROM = {"counts": (), "energy": ("energy_low",)}  # what else tells the threshold, beside GOVERNS


def apply_factors(sensor, factors: dict[str, float]):
    """``sensor`` with each parameter multiplied by its factor (``with_overrides``, validated)."""
    h, v = sensor.beam.divergence_rad
    rm = sensor.return_model
    return with_overrides(
        sensor, beam={"divergence_rad": (h * factors.get("divergence_h", 1.0), v * factors.get("divergence_v", 1.0))},
        return_model={"weak_drop_intensity": rm.weak_drop_intensity * factors.get("weak_drop_intensity", 1.0),
                      "noise_sigma_a_m": rm.noise_sigma_a_m * factors.get("noise_sigma_a_m", 1.0)})  # fmt: skip


def energy_low(sensor, crops) -> float:
    """The ``LOW_QUANTILE`` of the raw return energy of ``crops``' points (``PersonCrop``s with
    intensity and range), relative to the energy of their pooled median reported value: the
    reported intensity v of ``sensor``'s channel undone, (v / median)^(1 / gamma) x min(1, (r_ref /
    r)^k) on a reflectivity channel, v / median on the others (module docstring). NaN without
    5 positive values."""
    kept = [c for c in crops if c is not None and c.intensity is not None and len(c.intensity)]
    if not kept:
        return float("nan")
    v = np.concatenate([c.intensity for c in kept]).astype(np.float64)
    r = np.concatenate([c.range_m for c in kept]).astype(np.float64)
    ok = np.isfinite(v) & (v > 0) & np.isfinite(r) & (r > 0)
    if ok.sum() < 5:
        return float("nan")
    v, r = v[ok] / np.median(v[ok]), r[ok]
    rm = sensor.return_model
    if rm.intensity_channel == "reflectivity":
        v = v ** (1.0 / float(rm.intensity_gamma)) * np.minimum(1.0, (rm.intensity_ref_range_m / r) ** rm.intensity_falloff_exp)
    return float(np.quantile(v, LOW_QUANTILE))


def _crop_stats(crop) -> dict[str, float]:
    return {"points": float(crop.num_points), "points_per_ring": points_per_ring(crop), "rings_hit": float(crop.rings_hit),
            "range_spread_m": range_spread_m(crop)}


@dataclass
class Evaluation:
    """The matched simulation at one set of factors: per real person, the draws' median of each
    statistic (``sim``, (people, statistics)), the draws' pooled intensities, and the draws' crops."""

    sim: np.ndarray
    intensities: list[np.ndarray] = field(default_factory=list)
    crops: list[list] = field(default_factory=list)


def _median(values: list[float]) -> float:
    v = np.asarray(values, dtype=np.float64)
    v = v[np.isfinite(v)]
    return float(np.median(v)) if len(v) else float("nan")


def evaluate(matched: list[MatchedPerson]) -> Evaluation:
    sim = np.array([[_median([_crop_stats(s)[k] for s in m.sims]) for k in STATISTICS] for m in matched])
    pooled = [np.concatenate([s.intensity for s in m.sims if s.intensity is not None] or [np.zeros(0)]) for m in matched]
    return Evaluation(sim, pooled, [list(m.sims) for m in matched])


def real_statistics(people) -> np.ndarray:
    """(people, statistics) of the real crops."""
    return np.array([[_crop_stats(crop)[k] for k in STATISTICS] for _, crop in people])


def loss(real: np.ndarray, sim: np.ndarray, rows: np.ndarray, statistics: tuple[str, ...] = STATISTICS) -> float:
    """Mean over ``rows`` (people) and ``statistics`` of the squared log ratio real / simulated
    (pairs with a zero or missing side left out)."""
    cols = [STATISTICS.index(k) for k in statistics]
    a, b = real[np.ix_(rows, cols)], sim[np.ix_(rows, cols)]
    ok = (a > 0) & (b > 0) & np.isfinite(a) & np.isfinite(b)
    return float(np.mean((np.log(a[ok]) - np.log(b[ok])) ** 2)) if ok.any() else float("inf")


class Calibration:
    """The search over factors for one set of real people, each evaluation simulated once and kept."""

    def __init__(self, people, sensor, setup: MatchSetup, progress=None, free: tuple[str, ...] = PARAMETERS,
                 threshold_from: str = "counts"):
        self.people, self.sensor, self.setup, self.progress = people, sensor, setup, progress
        self.governs = {**GOVERNS, "weak_drop_intensity": GOVERNS["weak_drop_intensity"] + THRESHOLD_FROM[threshold_from]}
        self.real = real_statistics(people)
        self.free = [p for p in free if self._default(p) > 0]  # a parameter the preset sets to 0 stays 0
        self._cache: dict[tuple, Evaluation] = {}

    def _default(self, name: str) -> float:
        if name.startswith("divergence"):
            return float(self.sensor.beam.divergence_rad[0 if name.endswith("h") else 1])
        return float(getattr(self.sensor.return_model, name))

    def at(self, factors: dict[str, float]) -> Evaluation:
        key = tuple(round(float(factors.get(p, 1.0)), 6) for p in PARAMETERS)
        if key not in self._cache:
            sensor = apply_factors(self.sensor, dict(zip(PARAMETERS, key)))
            self._cache[key] = evaluate(match_people(self.people, sensor, self.setup))
            if self.progress is not None:
                self.progress.update(1)
        return self._cache[key]

    def step_loss(self, parameter: str, factors: dict[str, float], rows: np.ndarray) -> float:
        """The loss a step on ``parameter`` minimises: its ``GOVERNS`` statistics (and the threshold's
        ``THRESHOLD_FROM``) over people ``rows``."""
        statistics = self.governs[parameter]
        ev = self.at(factors)
        total = loss(self.real, ev.sim, rows, tuple(k for k in statistics if k in STATISTICS))
        if "energy_low" in statistics:
            real = energy_low(self.sensor, [self.people[k][1] for k in rows])
            sim = energy_low(self.sensor, [c for k in rows for c in ev.crops[k]])
            if np.isfinite(real) and np.isfinite(sim) and real > 0 and sim > 0:
                total += float(np.log(real / sim) ** 2)
        return total

    def fit(self, rows: np.ndarray) -> dict[str, float]:
        """The factors minimising the loss over people ``rows`` (module docstring)."""
        best = {p: 1.0 for p in PARAMETERS}
        for _ in range(PASSES):
            for p in self.free:
                scores = [self.step_loss(p, {**best, p: f}, rows) for f in FACTORS]
                best[p] = FACTORS[int(np.argmin(scores))]
        for p in self.free:  # refined: half steps beside the best factor, then a parabola through the best three
            grid = sorted({best[p] * HALF_STEP ** k for k in (-2, -1, 0, 1, 2)})
            scores = [self.step_loss(p, {**best, p: f}, rows) for f in grid]
            i = int(np.clip(np.argmin(scores), 1, len(grid) - 2))
            x, y = np.log(grid[i - 1:i + 2]), scores[i - 1:i + 2]
            if np.all(np.isfinite(y)):
                a, b, _ = np.polyfit(x, y, 2)
                best[p] = float(np.exp(np.clip(-b / (2 * a), x[0], x[2]))) if a > 0 else float(grid[int(np.argmin(scores))])
        return best

    def intensity_response(self, factors: dict[str, float], rows: np.ndarray) -> tuple[float, float] | None:
        """(gamma, scale factor) of the intensity channel that match people ``rows`` (module
        docstring): a reflectivity channel tries every exponent of ``GAMMAS``, any other keeps its
        own (linear); the factor multiplies the sensor's ``intensity_scale``."""
        chosen = set(rows.tolist())
        real = [c.intensity for k, (_, c) in enumerate(self.people) if k in chosen and c.intensity is not None]
        sim = [self.at(factors).intensities[k] for k in rows]
        ri, si = (np.concatenate(v) if v else np.zeros(0) for v in (real, sim))
        if not len(ri) or not len(si) or np.median(si) <= 0:
            return None
        rm = self.sensor.return_model
        best = None
        for gamma in GAMMAS if rm.intensity_channel == "reflectivity" else (float(rm.intensity_gamma),):
            factor = float(np.median(ri) / np.median(respond(self.sensor, si, (gamma, 1.0))))
            ks = float(ks_2samp(ri, respond(self.sensor, si, (gamma, factor))).statistic)
            if best is None or ks < best[0]:
                best = (ks, gamma, factor)
        return best[1], best[2]


def respond(sensor, intensities: np.ndarray, response: tuple[float, float]) -> np.ndarray:
    """Simulated intensities of ``sensor`` as they read under ``response`` (gamma, scale factor)."""
    rm = sensor.return_model
    s0, gamma = float(rm.intensity_scale), response[0]
    v = s0 * (np.asarray(intensities, np.float64) / s0) ** (gamma / float(rm.intensity_gamma))
    return np.minimum(v * response[1], s0 * response[1])


def intensity_samples(people, evaluation: Evaluation, rows: np.ndarray, sensor,
                      response: tuple[float, float] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """People ``rows``' real intensities and their simulated ones (read under ``response``, when given)."""
    real = [people[k][1].intensity for k in rows if people[k][1].intensity is not None]
    sim = [evaluation.intensities[k] if response is None else respond(sensor, evaluation.intensities[k], response) for k in rows]
    return tuple(np.concatenate(v) if v else np.zeros(0) for v in (real, sim))


def _ks(samples: tuple[np.ndarray, np.ndarray]) -> float | None:
    ri, si = samples
    return float(ks_2samp(ri, si).statistic) if len(ri) and len(si) else None


def intensity_ks(people, evaluation: Evaluation, rows: np.ndarray, sensor, response: tuple[float, float] | None = None
                 ) -> float | None:
    """The KS distance of people ``rows``' real intensities from their simulated ones (read under
    ``response``, when given)."""
    return _ks(intensity_samples(people, evaluation, rows, sensor, response))


def calibrate(people, sensor, setup: MatchSetup, progress: bool = False, free: tuple[str, ...] = PARAMETERS,
              threshold_from: str = "counts") -> dict:
    """Fit on every real person and validate leaving one frame out: the fitted factors of the
    ``free`` parameters (the others stay 1) and values, the intensity response, and the held-out
    losses (default and fitted) per frame."""
    frames = sorted({frame.frame_id for frame, _ in people})
    with tqdm(desc="calibration simulations", unit="setting", disable=not progress) as bar:
        cal = Calibration(people, sensor, setup, bar, free=free, threshold_from=threshold_from)
        everyone = np.arange(len(people))
        folds, pooled = [], {"default": [], "fitted": []}  # each held-out frame's (real, simulated) intensities
        for held in frames if len(frames) > 1 else []:
            test = np.array([k for k, (f, _) in enumerate(people) if f.frame_id == held])
            train = np.setdiff1d(everyone, test)
            fitted = cal.fit(train)
            response = cal.intensity_response(fitted, train)
            defaults = cal.at({})
            pooled["default"].append(intensity_samples(people, defaults, test, sensor))
            if response is not None:
                pooled["fitted"].append(intensity_samples(people, cal.at(fitted), test, sensor, response))
            folds.append({
                "held_out_frame": held, "people": len(test), "factors": fitted,
                "loss_default": loss(cal.real, defaults.sim, test), "loss_fitted": loss(cal.real, cal.at(fitted).sim, test),
                "intensity_gamma": None if response is None else response[0],
                "intensity_scale_factor": None if response is None else response[1],
                "intensity_ks_default": intensity_ks(people, defaults, test, sensor),
                "intensity_ks_fitted": None if response is None else intensity_ks(people, cal.at(fitted), test, sensor, response),
            })  # fmt: skip
        fitted = cal.fit(everyone)
        response = cal.intensity_response(fitted, everyone)
        fitted_sensor = apply_factors(sensor, fitted)
    held = {k: float(np.mean([f[k] for f in folds if f[k] is not None])) if any(f[k] is not None for f in folds) else None
            for k in ("loss_default", "loss_fitted", "intensity_ks_default", "intensity_ks_fitted")}
    for k, samples in pooled.items():  # every frame's people scored by the fit that did not see them, as one set
        held[f"intensity_ks_pooled_{k}"] = _ks(tuple(np.concatenate(v) for v in zip(*samples))) if samples else None
    return {
        "sensor": sensor.name, "people": len(people), "frames": frames, "free": cal.free, "threshold_from": threshold_from,
        "factors": fitted,
        "values": {
            "divergence_mrad": [round(1e3 * v, 4) for v in fitted_sensor.beam.divergence_rad],
            "weak_drop_intensity": fitted_sensor.return_model.weak_drop_intensity,
            "noise_sigma_a_m": fitted_sensor.return_model.noise_sigma_a_m,
            "intensity_scale": None if response is None else sensor.return_model.intensity_scale * response[1],
            "intensity_gamma": None if response is None else response[0],
        },
        "intensity_ks": {"default": intensity_ks(people, cal.at({}), everyone, sensor),
                         "fitted": None if response is None else intensity_ks(people, cal.at(fitted), everyone, sensor, response)},
        "fit_loss_default": loss(cal.real, cal.at({}).sim, everyone), "fit_loss": loss(cal.real, cal.at(fitted).sim, everyone),
        "held_out": held, "folds": folds, "simulations": len(cal._cache), "setup": setup.model_dump(mode="json"),
        "not_fitted": {"drop_prob": "a uniform loss of points: not identifiable beside the threshold on a few people",
                       "intensity_falloff_exp": "range-compensated by a calibrated-reflectivity channel"},
    }  # fmt: skip


def sensor_yaml(result: dict, base: str, real: str) -> str:
    """The fitted sensor file: ``base`` plus the fitted values, with where they came from."""
    v = result["values"]
    held = result["held_out"]
    lines = [
        f"# Calibrated by simlidar calibrate on {real}: {result['people']} real people in {len(result['frames'])} frames.",
        f"# Loss (mean squared log ratio of points, points per ring, rings hit, range spread): defaults "
        f"{result['fit_loss_default']:.4f}, fitted {result['fit_loss']:.4f};",
        f"# held out, leaving one frame out: defaults {held['loss_default']}, fitted {held['loss_fitted']}.",
        f"base: {base}",
        f"source: calibrated on {real} (simlidar calibrate; factors {', '.join(f'{k} x{f:.3g}' for k, f in result['factors'].items())})",
        f"beam: {{divergence_mrad: [{v['divergence_mrad'][0]}, {v['divergence_mrad'][1]}]}}",
        f"weak_drop_intensity: {v['weak_drop_intensity']:.6g}",
        f"noise_sigma_a_m: {v['noise_sigma_a_m']:.6g}",
    ]
    if v["intensity_scale"] is not None:
        lines.append(f"intensity_scale: {v['intensity_scale']:.6g}")
    if v["intensity_gamma"] is not None:
        lines.append(f"intensity_gamma: {v['intensity_gamma']:.6g}")
    return "\n".join(lines) + "\n"
