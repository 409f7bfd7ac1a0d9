"""The return model: from true ranges to what the sensor reports (range noise, intensity, ray drop,
range limits). ``noisy_returns`` is the last step of every sweep: the simulator calls it, per
sweep, through ``simlidar.sensor.waveform.pulse_returns`` (the beam footprint's sub-ray hits
resolved into returns) after the scan pattern (``simlidar.sensor.patterns``) fired its rays and
the platform (``simlidar.platform``) posed them. ``apply_returns`` is the same for one thin ray
per pulse, from ranges, incidence and reflectivity.

Everything up to the reported intensity works on the raw return energy (``return_intensity``):
the beam footprint's sums, the return selection, the weak-return drop. The point's intensity is
the energy turned into the sensor's ``intensity_channel`` once, at the very end
(``valid_returns``, for every path), from the return's true (pre-noise) range:

- ``reflectivity``: what Velodyne's, Ouster's (REFLECTIVITY) and Livox's drivers report, the
  calibrated, range-compensated reflectivity: (E / min(1, (r_ref / r)^k))^gamma x ``intensity_scale``,
  clipped to [0, ``intensity_scale``] (a 100 % diffuse target; simlidar's surfaces are diffuse,
  reflectivity <= 1, so the drivers' retro-reflector codes never occur). What is left is the
  surface's reflectivity x |cos incidence| x the share of the beam it caught (at edges), which a
  driver cannot undo. From the true range: the fall-off the energy was computed with, undone
  exactly; a driver divides by its measured range's, which differs by the range noise (2 cm at
  10 m: 0.4 % for k = 2). ``intensity_gamma`` (default 1: linear) is the channel's response
  curve: a device whose reported value grows slower than the light it caught (the HDL-64E's
  per-laser intensity responses are non-linear, Levinson and Thrun, "Unsupervised Calibration for
  Multi-beam Lasers", ISER 2010) reports weak returns — grazing, or a beam only partly on the
  surface — nearer its strong ones;
- ``signal``: raw photon counts (Ouster SIGNAL), ``intensity_scale`` x E: falls as r^-k beyond r_ref;
- ``energy``: E itself (``intensity_scale`` 1), the model's raw quantity.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from simlidar.sensor.model import INTENSITY_CHANNELS, Sensor


@dataclass
class Returns:
    """Per-ray sensor output. Rays without a return have ``valid`` False, range NaN and intensity 0."""

    range_m: np.ndarray    # (N,) float32 noisy range along the ray from its beam origin, m
    intensity: np.ndarray  # (N,) float32 the reported intensity: the sensor's intensity_channel (module docstring)
    valid: np.ndarray      # (N,) bool


def return_intensity(sensor: Sensor, range_m: np.ndarray, cos_incidence: np.ndarray, reflectivity: np.ndarray) -> np.ndarray:
    """The raw return energy I = reflectivity * |cos(incidence)| * min(1, (r_ref / r)^k) (float64, 1 =
    a white Lambertian surface at normal incidence within r_ref; 0 where r is not finite): what the
    footprint sums, the selection compares and the weak drop thresholds, before the channel."""
    r = np.asarray(range_m, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        falloff = np.minimum(1.0, (sensor.return_model.intensity_ref_range_m / r) ** sensor.return_model.intensity_falloff_exp)
    i = np.clip(np.asarray(reflectivity, dtype=np.float64), 0.0, None) * np.abs(np.asarray(cos_incidence, dtype=np.float64)) * falloff
    return np.where(np.isfinite(r) & (r > 0), i, 0.0)


def weak_drop_probability(sensor: Sensor, intensity: np.ndarray) -> np.ndarray:
    """P(drop | I) = 1 / (1 + (I / I_lim)^(1 / s)); I_lim = weak_drop_intensity, s = weak_drop_softness.

    0.5 at I = I_lim, rising to 1 as I -> 0; s = 0 is a hard cut (drop when I < I_lim); I_lim = 0 disables it.
    """
    i = np.asarray(intensity, dtype=np.float64)
    lim, soft = sensor.return_model.weak_drop_intensity, sensor.return_model.weak_drop_softness
    if lim <= 0.0:
        return np.zeros_like(i)
    if soft <= 0.0:
        return (i < lim).astype(np.float64)
    with np.errstate(divide="ignore", over="ignore"):
        return 1.0 / (1.0 + np.exp(np.log(i / lim) / soft))


def apply_returns(
    sensor: Sensor,
    range_m: np.ndarray,
    cos_incidence: np.ndarray,
    reflectivity: np.ndarray,
    rng: np.random.Generator,
) -> Returns:
    """Turn true ray-cast distances (inf or NaN = miss) into sensor returns, vectorised: the
    intensity from the true range (``return_intensity``), then ``noisy_returns``."""
    r = np.asarray(range_m, dtype=np.float64).reshape(-1)
    cos_i = np.broadcast_to(np.asarray(cos_incidence, dtype=np.float64), r.shape)
    refl = np.broadcast_to(np.asarray(reflectivity, dtype=np.float64), r.shape)
    return noisy_returns(sensor, r, return_intensity(sensor, r, cos_i, refl), rng)


def noisy_returns(sensor: Sensor, range_m: np.ndarray, intensity: np.ndarray, rng: np.random.Generator) -> Returns:
    """True ranges (inf or NaN = no return) with their intensities into sensor returns, vectorised.

    ``intensity``: the raw energies (``return_intensity``). noisy r = r + N(0, 1) * (a + b r);
    valid = a return and not randomly dropped (probability drop_prob) and not weak-dropped
    (``weak_drop_probability`` of the energy) and min_range <= noisy r <= max_range; the reported
    intensity is the sensor's channel of the energy at the true range (module docstring).
    Exactly three draws of N float32 values are taken from
    ``rng`` (normal, uniform, uniform), whatever the inputs, so the result is deterministic for a
    given generator state.
    """
    r = np.asarray(range_m, dtype=np.float64).reshape(-1)
    keep, noisy, strength = valid_returns(sensor, r, intensity, rng)
    valid = np.zeros(r.shape[0], dtype=bool)
    valid[keep] = True
    range_out = np.full(r.shape[0], np.nan, dtype=np.float32)
    range_out[keep] = noisy
    intensity_out = np.zeros(r.shape[0], dtype=np.float32)
    intensity_out[keep] = strength
    return Returns(range_m=range_out, intensity=intensity_out, valid=valid)


def valid_returns(sensor: Sensor, range_m: np.ndarray, intensity: np.ndarray, rng: np.random.Generator,
                  p_weak: np.ndarray | None = None, rays: np.ndarray | None = None,
                  scale: float = 1.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``noisy_returns`` for the returns that survive only: (index (M,) int64 ascending, noisy
    range (M,) float32 m, reported intensity (M,) float32), the same draws and values. The
    model's one implementation: the draws and the weak-drop probability in numpy, the rest in one
    compiled pass (``_noisy_valid``) in numpy's float order (float32 uniforms against float32
    thresholds, as numpy compares a float32 array with a Python float), the reported intensity
    last (``_reported``: the one place the channel applies). ``p_weak``: the weak-drop
    probabilities of ``intensity`` when already known (``weak_drop_probability``). ``rays``: the
    model applies to ``range_m[rays]`` with intensities ``scale * intensity[rays]`` (and
    ``p_weak[rays]``, then required), read in place; the index counts within ``rays``."""
    if rays is None:  # every entry, its weak-drop probability computed here unless given
        range_m = np.asarray(range_m, dtype=np.float64).reshape(-1)
        intensity = np.ascontiguousarray(np.broadcast_to(np.asarray(intensity, dtype=np.float64), range_m.shape))
        if p_weak is None:
            p_weak = weak_drop_probability(sensor, intensity)
        p_weak = np.ascontiguousarray(np.broadcast_to(np.asarray(p_weak, dtype=np.float64), range_m.shape))
        rays = np.arange(range_m.shape[0], dtype=np.int64)
    elif p_weak is None:
        raise ValueError("valid_returns over rays needs their p_weak")
    rays = np.ascontiguousarray(rays, dtype=np.int64)
    n = rays.shape[0]
    z = rng.standard_normal(n, dtype=np.float32)
    u_drop = rng.random(n, dtype=np.float32)
    u_weak = rng.random(n, dtype=np.float32)
    rm = sensor.return_model
    return _noisy_valid(np.asarray(range_m), np.asarray(intensity), z, u_drop, u_weak, np.asarray(p_weak),
                        float(rm.noise_sigma_a_m), float(rm.noise_sigma_b), np.float32(rm.drop_prob),
                        float(rm.min_range_m), float(rm.max_range_m), rays, float(scale),
                        INTENSITY_CHANNELS.index(rm.intensity_channel), float(rm.intensity_ref_range_m),
                        float(rm.intensity_falloff_exp), float(rm.intensity_scale), float(rm.intensity_gamma))


@njit(cache=True, nogil=True)
def _reported(energy, r, channel, r_ref, k, out_scale, gamma):  # pragma: no cover (compiled)
    """The reported intensity of a return of raw ``energy`` at true range ``r`` (m) on ``channel``
    (the index in ``INTENSITY_CHANNELS``): reflectivity (E / min(1, (r_ref / r)^k))^gamma x
    out_scale, at most out_scale (energies are >= 0); signal and energy out_scale x E (module
    docstring)."""
    if channel == 0:
        q = r_ref / r
        v = energy if q >= 1.0 and k >= 0.0 else energy / min(1.0, q**k)  # within r_ref: no fall-off (q^k >= 1), no pow
        if gamma != 1.0:  # linear channels keep their bytes exactly
            v = v ** gamma
        return min(out_scale, out_scale * v)
    return out_scale * energy


@njit(cache=True, nogil=True)
def _noisy_valid(r, intensity, z, u_drop, u_weak, p_weak, a, b, drop, r_min, r_max, rays,
                 scale, channel, r_ref, k, out_scale, gamma):  # pragma: no cover (compiled)
    n = rays.shape[0]
    keep = np.empty(n, dtype=np.int64)
    noisy_out = np.empty(n, dtype=np.float32)
    strength = np.empty(n, dtype=np.float32)
    m = 0
    for i in range(n):
        ray = rays[i]
        x = np.float64(r[ray])
        if not (np.isfinite(x) and x > 0.0):
            continue
        noisy = x + np.float64(z[i]) * (a + b * x)
        if u_drop[i] >= drop and np.float64(u_weak[i]) >= p_weak[ray] and noisy >= r_min and noisy <= r_max:
            keep[m] = i
            noisy_out[m] = np.float32(noisy)
            strength[m] = np.float32(_reported(scale * np.float64(intensity[ray]), x, channel, r_ref, k, out_scale, gamma))
            m += 1
    return keep[:m], noisy_out[:m], strength[:m]
