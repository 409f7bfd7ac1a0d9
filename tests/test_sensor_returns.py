"""Returns: range noise statistics, random and weak-return drop, intensity formula, limits, determinism."""

from __future__ import annotations

import numpy as np
import pytest

from simlidar.sensor import apply_returns, load_sensor, with_overrides

N = 40_000


def _quiet(**kw):
    base = dict(noise_sigma_a_m=0.0, noise_sigma_b=0.0, drop_prob=0.0, weak_drop_intensity=0.0)
    base.update(kw)
    return with_overrides(load_sensor("os1-128"), return_model=base)


def test_noise_off_returns_exact_ranges():
    s = _quiet()
    r = np.linspace(1.0, 100.0, N)
    out = apply_returns(s, r, np.ones(N), np.full(N, 0.5), np.random.default_rng(0))
    assert out.valid.all()
    np.testing.assert_allclose(out.range_m, r.astype(np.float32), rtol=0, atol=0)


@pytest.mark.parametrize("a,b", [(0.02, 0.0), (0.01, 0.002)])
def test_empirical_sigma_matches_config(a, b):
    s = _quiet(noise_sigma_a_m=a, noise_sigma_b=b)
    rng = np.random.default_rng(1)
    r = rng.uniform(5.0, 60.0, N)
    out = apply_returns(s, r, np.ones(N), np.ones(N), rng)
    assert out.valid.all()
    resid = (out.range_m.astype(np.float64) - r) / (a + b * r)  # standardised by the configured sigma
    assert abs(resid.std() - 1.0) < 0.05
    assert abs(resid.mean()) < 0.05
    if b:  # sigma really grows with range: far half noisier than near half by the configured ratio
        near, far = r < 20, r > 45
        ratio = np.std(out.range_m[far] - r[far]) / np.std(out.range_m[near] - r[near])
        expect = np.sqrt(np.mean((a + b * r[far]) ** 2) / np.mean((a + b * r[near]) ** 2))
        assert ratio == pytest.approx(expect, rel=0.05)


@pytest.mark.parametrize("p", [0.0, 0.05, 0.3])
def test_random_drop_rate(p):
    s = _quiet(drop_prob=p)
    out = apply_returns(s, np.full(N, 20.0), np.ones(N), np.ones(N), np.random.default_rng(2))
    assert abs((1.0 - out.valid.mean()) - p) < 0.01


def test_weak_return_drop_rises_as_intensity_falls():
    lim, soft = 0.01, 0.25
    s = _quiet(weak_drop_intensity=lim, weak_drop_softness=soft, intensity_ref_range_m=10.0, intensity_falloff_exp=2.0)
    levels = np.array([0.0, 0.25, 0.5, 1.0, 2.0, 4.0]) * lim
    refl = np.repeat(levels, N // 4)  # at r <= r_ref and normal incidence, intensity = reflectivity
    out = apply_returns(s, np.full(refl.size, 5.0), np.ones(refl.size), refl, np.random.default_rng(3))
    drop = 1.0 - out.valid.reshape(levels.size, -1).mean(axis=1)
    assert np.all(np.diff(drop) < 0)
    with np.errstate(divide="ignore"):
        expect = 1.0 / (1.0 + (levels / lim) ** (1.0 / soft))
    np.testing.assert_allclose(drop, expect, atol=0.01)
    assert drop[0] == 1.0 and drop[3] == pytest.approx(0.5, abs=0.01)


@pytest.mark.parametrize("channel", ["energy", "reflectivity"])
def test_intensity_formula_and_range_falloff(channel):
    """The raw energy reflectivity x |cos| x min(1, (r_ref / r)^2); the calibrated reflectivity
    channel (the os1-128 preset's) reports it with the range fall-off undone."""
    s = _quiet(intensity_ref_range_m=10.0, intensity_falloff_exp=2.0, intensity_channel=channel)
    r = np.array([2.0, 10.0, 20.0, 40.0])
    cos_i = np.array([1.0, -0.5, 0.8, 1.0])  # the sign of the cosine does not matter
    refl = np.array([0.9, 0.4, 0.5, 0.8])
    out = apply_returns(s, r, cos_i, refl, np.random.default_rng(4))
    falloff = np.minimum(1.0, (10.0 / r) ** 2) if channel == "energy" else 1.0
    np.testing.assert_allclose(out.intensity, refl * np.abs(cos_i) * falloff, rtol=1e-6)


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
