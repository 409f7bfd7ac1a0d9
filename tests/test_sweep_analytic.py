"""The analytic point count, the silhouette and the power-law fit against independent computations."""

import numpy as np
import pytest
import trimesh

from simlidar.sensor import list_presets, load_sensor, with_overrides
from simlidar.studies import beams_on_body, expected_points, fit_power_law, silhouette


@pytest.mark.parametrize("name", list_presets())
def test_beams_on_body_match_ray_heights(name):
    """A beam is on the body iff its ray's height at the body's distance lies in [0, H]:
    z = h + d tan(e - pitch) in the world (independent of the elevation-interval formula)."""
    sensor = load_sensor(name)
    h, pitch, H = 5.0, np.radians(12.0), 1.7
    d = np.arange(8.0, 40.0, 0.37)
    z = h + d[:, None] * np.tan(sensor.elevation_rad[None] - pitch)
    brute = ((z >= 0.0) & (z <= H)).sum(axis=1)
    assert np.array_equal(beams_on_body(sensor, d, h, pitch, H), brute)


def test_expected_points_uniform_table_is_the_classic_formula():
    """Evenly spaced fine beams, level sensor at mid-body height: (angle subtended / beam step) x
    (width / (d x column step)), within one beam's quantisation."""
    step = np.radians(0.05)
    sensor = load_sensor("os1-128", elevation_rad=np.arange(-10.0, 10.0, 0.05) * np.pi / 180 + step / 2,
                         azimuth_offset_rad=np.zeros(400), firing_offset_s=np.zeros(400), columns=4096, beam={"model": "thin"})
    H, w = 1.7, 0.4
    for d in (10.0, 20.0, 30.0):
        rows = (np.arctan2(H / 2, d) - np.arctan2(-H / 2, d)) / step
        cols = w / (d * 2 * np.pi / sensor.columns)
        got = expected_points(sensor, d, H / 2, 0.0, H, w)
        assert abs(got - rows * cols) <= cols * 1.01 + 1e-9
    k, _ = fit_power_law(np.array([10.0, 20.0, 30.0]), expected_points(sensor, np.array([10.0, 20.0, 30.0]), H / 2, 0.0, H, w))
    assert abs(k - 2.0) < 0.02


def test_expected_points_scale_with_columns_and_width():
    s1, s2 = (load_sensor("lidarhuman26m", columns=c, beam={"model": "thin"}) for c in (1024, 2048))
    args = (np.radians(12.0), 1.7)
    a = expected_points(s1, 17.0, 5.0, *args, 0.3)
    assert expected_points(s2, 17.0, 5.0, *args, 0.3) == pytest.approx(2 * a)
    assert expected_points(s1, 17.0, 5.0, *args, 0.6) == pytest.approx(2 * a)
    assert expected_points(s1, 500.0, 5.0, *args, 0.3) < 2  # far beyond: a beam or none


def test_silhouette_of_a_box():
    """A 0.5 x 0.3 x 1.8 m box: seen along x its area is 0.3 x 1.8; along the diagonal
    (0.5 + 0.3) / sqrt(2) x 1.8."""
    box = trimesh.creation.box(extents=(0.5, 0.3, 1.8))
    v = np.asarray(box.vertices) + [10.0, 0.0, 0.9]
    f = np.asarray(box.faces)
    s = silhouette(v, f, np.array([1.0, 0.0]), pixel_m=0.005)
    assert s.area_m2 == pytest.approx(0.3 * 1.8, rel=0.02)
    assert s.height_m == pytest.approx(1.8) and s.width_m == pytest.approx(0.3, rel=0.02)
    diag = silhouette(v, f, np.array([1.0, 1.0]), pixel_m=0.005)
    assert diag.area_m2 == pytest.approx(0.8 / np.sqrt(2) * 1.8, rel=0.02)


def test_fit_power_law_recovers_exponent():
    d = np.array([12.0, 15.0, 20.0, 28.0])
    k, a = fit_power_law(d, 3000.0 * d**-1.7)
    assert k == pytest.approx(1.7) and a == pytest.approx(3000.0)
    assert np.isnan(fit_power_law(d[:1], d[:1])[0])


def test_a_diverging_beam_widens_the_outline_by_the_detectable_share():
    """The edge model's analytic count: every outline moves out by x half widths, where the
    Gaussian's share beyond an edge at x, Q(x sqrt(2 ln 2)), equals threshold / (reflectivity x
    cos x fall-off) (solved here by bisection on the error function, independently of ndtri); a
    threshold above half of what a full beam reflects widens nothing."""
    from math import erfc, log, sqrt

    from simlidar.studies.analytic import EDGE_COS, EDGE_REFLECTIVITY, edge_reach

    thin = load_sensor("lidarhuman26m", beam={"model": "thin"})
    edge = load_sensor("lidarhuman26m")
    assert edge.beam.model == "edge"
    for d in (12.0, 20.0, 28.0):
        tau = edge.return_model.weak_drop_intensity / (EDGE_REFLECTIVITY * EDGE_COS * min(1.0, (10.0 / d) ** 2))
        lo, hi = -5.0, 5.0
        for _ in range(80):  # Q(x sqrt(2 ln 2)) = 0.5 erfc(x sqrt(ln 2)) is decreasing in x
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if 0.5 * erfc(mid * sqrt(log(2.0))) > tau else (lo, mid)
        x = min(max(lo, 0.0), 2.5)
        assert float(edge_reach(edge, d)) == pytest.approx(x, abs=1e-6)
        width = 0.4 + 2 * x * 0.5 * edge.beam.divergence_rad[0] * d  # level sensor: rho = d
        ratio = expected_points(edge, d, 0.85, 0.0, 1.7, 0.4) / expected_points(thin, d, 0.85, 0.0, 1.7, 0.4)
        assert ratio >= width / 0.4 * 0.97  # wider, and the elevation interval longer too
    dim = with_overrides(edge, return_model={"weak_drop_intensity": 0.06})  # above half of what a full beam on the outline reflects at 20 m
    assert float(edge_reach(dim, 20.0)) == 0.0  # no widening (the count is before drops: no shrinking either)
    assert expected_points(dim, 20.0, 0.85, 0.0, 1.7, 0.4) == expected_points(thin, 20.0, 0.85, 0.0, 1.7, 0.4)
