"""A second scan pattern, a Risley-prism rosette (``risley-mid40``: a sensor file with a
``pattern: {type: risley}`` section), plugged into the simulator through the pattern interface
only; its points per frame and angular coverage against their analytic values."""

import numpy as np
import pytest

from simlidar.sensor import load_sensor
from simlidar.sensor.patterns import make_pattern
from simlidar.sensor.patterns.risley import RisleyDesign, RisleyPattern

SENSOR = load_sensor("risley-mid40")
DESIGN = RisleyDesign.of(SENSOR)


def _off_axis(dirs: np.ndarray) -> np.ndarray:
    return np.arccos(np.clip(dirs[:, 0], -1.0, 1.0))


def test_rosette_angles_match_the_analytic_pattern():
    rays = make_pattern(SENSOR).frame_rays()
    assert len(rays) == DESIGN.shots_per_frame == 10_000
    np.testing.assert_allclose(np.linalg.norm(rays.directions, axis=1), 1.0, atol=1e-12)
    phi = _off_axis(rays.directions)
    # the field of view: off-axis angles reach d1 + d2 (19.2 deg) and pass through the centre |d1 - d2| = 0
    assert np.degrees(phi.max()) == pytest.approx(19.2, abs=0.01) and np.degrees(phi.min()) < 0.1
    # petals: one pass through the centre every 2 pi / |w1 - w2| s (199.3 per second, 19.93 per frame)
    minima = np.count_nonzero((phi[1:-1] < phi[:-2]) & (phi[1:-1] < phi[2:]))
    assert abs(minima - DESIGN.petal_rate_hz / DESIGN.frame_rate_hz) <= 1.0
    # radial coverage: d1 = d2 = d gives r = 2 d |cos u|, u uniform, so P(r <= rho) = 1 - (2/pi) arccos(rho / 2d)
    rho = np.radians([2.0, 6.0, 10.0, 14.0, 18.0])
    empirical = (phi[None, :] <= rho[:, None]).mean(axis=1)
    analytic = 1.0 - (2.0 / np.pi) * np.arccos(rho / DESIGN.half_fov_rad)
    np.testing.assert_allclose(empirical, analytic, atol=0.01)


def test_rosette_does_not_repeat_and_fills_its_field_of_view():
    def covered(frames: int, cell_deg: float = 0.5) -> float:
        dirs = np.concatenate([RisleyPattern(SENSOR, frame_index=f).frame_rays().directions for f in range(frames)])
        phi, psi = np.degrees(_off_axis(dirs)), np.arctan2(dirs[:, 2], dirs[:, 1])
        R = np.degrees(DESIGN.half_fov_rad)
        n = int(np.ceil(2 * R / cell_deg))
        cells = np.zeros((n, n), bool)
        cells[((phi * np.cos(psi) + R) / cell_deg).astype(int).clip(0, n - 1),
              ((phi * np.sin(psi) + R) / cell_deg).astype(int).clip(0, n - 1)] = True
        c = (np.arange(n) + 0.5) * cell_deg - R
        inside = c[:, None] ** 2 + c[None, :] ** 2 <= (R - cell_deg) ** 2
        return float(cells[inside].mean())

    one, ten = covered(1), covered(10)
    assert one < 0.5 < 0.99 < ten  # each frame draws new petals: 34 % of the disk in 0.1 s, > 99 % in 1 s
    first, second = RisleyPattern(SENSOR, frame_index=0).frame_rays(), RisleyPattern(SENSOR, frame_index=1).frame_rays()
    assert np.abs(first.directions - second.directions).max() > 0.1


def test_rosette_sweep_against_a_wall_gives_the_analytic_count_and_ranges(tmp_path):
    """Through the unchanged simulator (cast_static + simulate_sweep with the pattern): a wall 20 m
    ahead catches every shot, so points per frame = shots per frame, each at range 20 / cos(phi)."""
    from simlidar.scene import load_scene
    from simlidar.simulate.scene_scan import cast_static
    from simlidar.simulate.sweep import simulate_sweep

    p = tmp_path / "wall.yaml"
    p.write_text("name: wall\nsensor: {mount: {z: 2.0}}\nobjects:\n  - {type: box, center: [20.5, 0, 0], size: [1.0, 100.0, 100.0]}\n")
    pattern = make_pattern(SENSOR)
    static = cast_static(SENSOR.noiseless(), load_scene(p))
    pts = simulate_sweep(static, [], 0.0, np.random.default_rng(0))
    assert len(pts) == DESIGN.shots_per_frame
    np.testing.assert_allclose(pts["x"], 20.0, atol=2e-5)
    rays = pattern.frame_rays()
    np.testing.assert_allclose(pts["range"], 20.0 / rays.directions[pts["column"], 0], rtol=1e-6)
    np.testing.assert_allclose(pts["time"], pts["column"] / DESIGN.shot_rate_hz, rtol=1e-6)


def test_scan_cli_takes_the_rosette(tmp_path):
    import h5py

    from simlidar.cli import main

    out = tmp_path / "rosette.h5"
    assert main(["scan", "--sensor", "risley-mid40", "--scene", "street", "--no-noise", "--out", str(out)]) == 0
    with h5py.File(out) as f:
        assert f.attrs["sensor"] == "risley-mid40" and 0 < len(f["points/x"]) <= DESIGN.shots_per_frame
        assert np.all(f["points/laser"][()] == 0)
