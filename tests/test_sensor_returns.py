"""Returns as statistics and properties, not their formulas: range noise against the configured
sigma(r) within sampling bounds, drop rates within binomial bounds, the weak drop monotone in
reflectivity and range and blind to the reported channel, the channels consistent with each
other, limits, determinism."""

from __future__ import annotations

import numpy as np
import pytest

from simlidar.sensor import apply_returns, load_sensor, with_overrides

N = 40_000
Z = 5.0  # bounds at 5 standard errors: a false failure about once in 1.7 million runs per check


def _quiet(**kw):
    base = dict(noise_sigma_a_m=0.0, noise_sigma_b=0.0, drop_prob=0.0, weak_drop_intensity=0.0)
    base.update(kw)
    return with_overrides(load_sensor("os1-128"), return_model=base)


def _binomial_ok(rate: float, p: float, n: int) -> bool:
    """An observed rate of n Bernoulli(p) draws within Z standard errors of p (plus one count)."""
    return abs(rate - p) <= Z * np.sqrt(p * (1.0 - p) / n) + 1.0 / n


def test_noise_off_returns_exact_ranges():
    s = _quiet()
    r = np.linspace(1.0, 100.0, N)
    out = apply_returns(s, r, np.ones(N), np.full(N, 0.5), np.random.default_rng(0))
    assert out.valid.all()
    np.testing.assert_allclose(out.range_m, r.astype(np.float32), rtol=0, atol=0)


@pytest.mark.parametrize("a,b", [(0.02, 0.0), (0.01, 0.002)])
def test_range_noise_has_the_configured_sigma_at_every_range(a, b):
    """Per range bin, the sample std of (reported - true) against the configured sigma(r) = a + b r
    (its RMS over the bin), within the sample std's standard error sigma / sqrt(2 n); unbiased."""
    s = _quiet(noise_sigma_a_m=a, noise_sigma_b=b)
    rng = np.random.default_rng(1)
    r = rng.uniform(5.0, 60.0, 4 * N)
    out = apply_returns(s, r, np.ones(r.size), np.ones(r.size), rng)
    assert out.valid.all()
    err = out.range_m.astype(np.float64) - r
    edges = np.linspace(5.0, 60.0, 6)
    sigmas = []
    for lo, hi in zip(edges[:-1], edges[1:]):
        inside = (r >= lo) & (r < hi)
        n, sigma = inside.sum(), np.sqrt(np.mean((a + b * r[inside]) ** 2))
        resolution = 4e-6 * hi  # float32 rounding of the reported range, a few ulp
        assert abs(err[inside].std() - sigma) <= Z * sigma / np.sqrt(2 * n) + resolution, (lo, hi)
        assert abs(err[inside].mean()) <= Z * sigma / np.sqrt(n) + resolution, (lo, hi)
        sigmas.append(err[inside].std())
    assert np.all(np.diff(sigmas) > 0) if b else np.ptp(sigmas) < 0.05 * a  # grows with range only with b


@pytest.mark.parametrize("p", [0.0, 0.05, 0.3])
def test_random_drop_rate_is_within_the_binomial_bound(p):
    s = _quiet(drop_prob=p)
    out = apply_returns(s, np.full(N, 20.0), np.ones(N), np.ones(N), np.random.default_rng(2))
    assert _binomial_ok(1.0 - out.valid.mean(), p, N)


def _drop_rates(s, r: np.ndarray, refl: np.ndarray, seed: int, n: int = 8000) -> np.ndarray:
    """The drop rate of each (range, reflectivity) pair, over n rays each."""
    out = apply_returns(s, np.repeat(r, n), np.ones(r.size * n), np.repeat(refl, n), np.random.default_rng(seed))
    return 1.0 - out.valid.reshape(r.size, n).mean(axis=1)


def test_weak_drop_falls_with_reflectivity():
    """Zero energy is always dropped, energy at the threshold half the time (what the threshold
    means), far above it almost never; in between the rate falls as the reflectivity rises."""
    lim = 0.01
    s = _quiet(weak_drop_intensity=lim, intensity_ref_range_m=10.0)
    levels = np.array([0.0, 0.25, 0.5, 1.0, 2.0, 4.0, 50.0]) * lim
    drop = _drop_rates(s, np.full(levels.size, 5.0), levels, seed=3)  # within r_ref, normal incidence: E = reflectivity
    assert drop[0] == 1.0 and _binomial_ok(drop[3], 0.5, 8000) and drop[-1] < 0.01
    assert np.all(np.diff(drop) < 0)


def test_weak_drop_rises_with_range():
    s = _quiet(weak_drop_intensity=0.01, intensity_ref_range_m=10.0, intensity_falloff_exp=2.0)
    ranges = np.array([5.0, 10.0, 20.0, 30.0, 40.0, 60.0])
    drop = _drop_rates(s, ranges, np.full(ranges.size, 0.2), seed=4)
    assert drop[1] - drop[0] <= Z * np.sqrt(0.25 / 8000) * 2  # no fall-off within the reference range
    assert np.all(np.diff(drop[1:]) > 0)


def test_weak_drop_sees_the_energy_whatever_the_channel_reports():
    """The same rays and draws keep the same returns on every channel (the drop thresholds the
    raw energy), and the reflectivity channel's gamma changes only the reported value."""
    rng = np.random.default_rng(5)
    r, cos_i, refl = rng.uniform(1, 90, N), rng.uniform(-1, 1, N), rng.uniform(0, 1, N)
    kw = dict(noise_sigma_a_m=0.02, drop_prob=0.05, weak_drop_intensity=0.01)
    runs = [apply_returns(_quiet(intensity_channel=c, **extra, **kw), r, cos_i, refl, np.random.default_rng(6))
            for c, extra in (("energy", {}), ("signal", {"intensity_scale": 300.0}), ("reflectivity", {}),
                             ("reflectivity", {"intensity_gamma": 0.5}))]
    for other in runs[1:]:
        np.testing.assert_array_equal(other.valid, runs[0].valid)
        np.testing.assert_array_equal(other.range_m, runs[0].range_m)
    assert 0.2 < runs[0].valid.mean() < 0.95  # the weak drop and the limits both take their share


def _intensity(channel: str, r, cos_i, refl, **kw) -> np.ndarray:
    s = _quiet(intensity_ref_range_m=10.0, intensity_falloff_exp=2.0, intensity_channel=channel, **kw)
    return apply_returns(s, r, cos_i, refl, np.random.default_rng(7)).intensity.astype(np.float64)


def test_intensity_channels_agree_with_each_other():
    """Energy: linear in reflectivity, in |cos incidence| (its sign does not matter), constant
    within the reference range and falling beyond it. Signal: the energy times its scale.
    Reflectivity: the energy with the range fall-off undone, so it does not depend on range and
    equals the energy within the reference range."""
    r = np.repeat([2.0, 5.0, 10.0, 15.0, 20.0, 40.0, 80.0], 4)
    cos_i = np.tile([1.0, -0.5, 0.5, 0.8], 7)
    refl = np.tile([0.4, 0.4, 0.4, 0.2], 7)
    energy = _intensity("energy", r, cos_i, refl)
    np.testing.assert_allclose(_intensity("energy", r, cos_i, 2 * refl), 2 * energy, rtol=1e-6)
    np.testing.assert_allclose(_intensity("energy", r, -cos_i, refl), energy, rtol=1e-6)
    by_range = energy.reshape(7, 4)
    np.testing.assert_allclose(by_range[1, 1], by_range[1, 2], rtol=1e-6)  # |cos| 0.5 either side
    np.testing.assert_allclose(by_range[:3], np.broadcast_to(by_range[0], (3, 4)), rtol=1e-6)
    assert np.all(np.diff(by_range[2:], axis=0) < 0)
    np.testing.assert_allclose(_intensity("signal", r, cos_i, refl, intensity_scale=300.0), 300.0 * energy, rtol=1e-6)
    reflectivity = _intensity("reflectivity", r, cos_i, refl).reshape(7, 4)
    np.testing.assert_allclose(reflectivity, np.broadcast_to(reflectivity[0], (7, 4)), rtol=1e-6)
    np.testing.assert_allclose(reflectivity[0], by_range[0], rtol=1e-6)
    # the fall-off is one factor per range, the same for every surface
    ratio = by_range / reflectivity
    np.testing.assert_allclose(ratio, np.broadcast_to(ratio[:, :1], (7, 4)), rtol=1e-6)


def test_a_response_curve_keeps_the_order_and_lifts_weak_returns():
    r, cos_i = np.full(5, 20.0), np.ones(5)
    refl = np.array([0.05, 0.1, 0.3, 0.6, 1.0])
    linear, curved = _intensity("reflectivity", r, cos_i, refl), _intensity("reflectivity", r, cos_i, refl, intensity_gamma=0.5)
    assert np.all(np.diff(curved) > 0) and np.all(curved >= linear - 1e-7)
    assert curved[0] / curved[-1] > linear[0] / linear[-1]


def test_misses_and_range_limits_are_never_valid():
    s = _quiet()
    r = np.array([np.inf, np.nan, 0.5 * s.return_model.min_range_m, s.return_model.max_range_m * 1.01, 30.0])
    out = apply_returns(s, r, np.ones(5), np.ones(5), np.random.default_rng(5))
    np.testing.assert_array_equal(out.valid, [False, False, False, False, True])
    assert np.isnan(out.range_m[:4]).all() and np.all(out.intensity[:4] == 0)
    assert out.range_m.dtype == np.float32 and out.intensity.dtype == np.float32


def test_deterministic_for_a_given_generator():
    s = load_sensor("vlp-16")
    rng = np.random.default_rng(7)
    r = np.where(rng.random(5000) < 0.2, np.inf, rng.uniform(1, 120, 5000))
    cos_i, refl = rng.random(5000), rng.random(5000)
    a = apply_returns(s, r, cos_i, refl, np.random.default_rng(42))
    b = apply_returns(s, r, cos_i, refl, np.random.default_rng(42))
    np.testing.assert_array_equal(a.range_m, b.range_m)
    np.testing.assert_array_equal(a.valid, b.valid)
    assert 0 < a.valid.sum() < (r < np.inf).sum()
