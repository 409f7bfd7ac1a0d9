"""End-to-end geometry of one sweep (sensor + scene + caster + returns), noise off, against
closed-form answers."""

from __future__ import annotations

import numpy as np
import pytest

from simlidar.scene import load_scene
from simlidar.sensor import load_sensor
from simlidar.simulate.scene_scan import cast_static
from simlidar.simulate.sweep import simulate_sweep


def _scene(tmp_path, objects: str, z: float = 1.5):
    p = tmp_path / "s.yaml"
    p.write_text(f"name: t\nsensor: {{mount: {{z: {z}}}}}\nobjects:\n{objects}")
    return load_scene(p)


@pytest.mark.parametrize("preset", ["vlp-16", "hdl-64e", "os1-64"])
def test_wall_at_known_distance_gives_the_exact_range_ray_by_ray(tmp_path, preset):
    d = 9.0
    scene = _scene(tmp_path, f"  - {{type: box, center: [{d + 0.5}, 0, 0], size: [1.0, 60.0, 60.0]}}\n")
    sensor = load_sensor(preset).noiseless()
    static = cast_static(sensor, scene)
    pts = simulate_sweep(static, [], 0.0, np.random.default_rng(0))
    xyz = pts.xyz.astype(np.float64)
    assert len(pts) > 0.3 * sensor.num_beams * sensor.columns
    # every point lies on the wall plane x = d (level mount: the sensor frame is the world shifted up)
    np.testing.assert_allclose(xyz[:, 0], d, atol=2e-5)
    # and its range is the analytic one for its own beam: origin o, direction u, o_x + r u_x = d
    from simlidar.sensor import sweep_rays

    rays = sweep_rays(sensor)
    i = pts["column"].astype(np.int64) * sensor.num_beams + pts["laser"]
    r_expected = (d - rays.origins[i, 0]) / rays.directions[i, 0]
    np.testing.assert_allclose(pts["range"], r_expected, rtol=1e-6, atol=2e-5)


@pytest.mark.parametrize("preset", ["vlp-16", "hdl-32e", "os1-128", "lidarhuman26m"])
def test_beams_on_a_pole_match_the_beam_table(tmp_path, preset):
    """A 1.8 m pole 20 m ahead: the beams that hit it are exactly those whose elevation falls
    between the angles to its foot and top."""
    h, d, top = 1.5, 20.0, 1.8
    scene = _scene(tmp_path, f"  - {{type: box, center: [{d + 0.15}, 0, {top / 2}], size: [0.3, 0.3, {top}]}}\n", z=h)
    sensor = load_sensor(preset).noiseless()
    static = cast_static(sensor, scene)
    pts = simulate_sweep(static, [], 0.0, np.random.default_rng(0))
    hit_lasers = set(np.unique(pts["laser"]).tolist())
    el = sensor.elevation_rad
    lo, hi = np.arctan2(0.0 - h, d), np.arctan2(top - h, d)
    margin = np.radians(0.05)  # beams grazing the pole's top or foot edge either way
    sure = set(np.flatnonzero((el > lo + margin) & (el < hi - margin)).tolist())
    maybe = set(np.flatnonzero((el > lo - margin) & (el < hi + margin)).tolist())
    assert sure <= hit_lasers <= maybe
    assert len(sure) >= 2


def test_people_scope_returns_the_same_person_points():
    """scope="people" skips the sweep outside the people's columns, nothing on the people."""
    from simlidar.generate.config import load_generation_config
    from simlidar.generate.shard import build_shard

    cfg = load_generation_config({"duration_s": 0.2, "sensors": [{"preset": "os1-64", "columns": 1024}],
                                  "motions": ["waving"], "people_per_scene": 2, "simulation": {"noise": False},
                                  "placements": [{"type": "standing", "distance": [12.0, 20.0]}]})
    _, _, people, sim = build_shard(cfg.shards[0])
    static = sim.static
    bodies = [p.instance() for p in people]
    full = simulate_sweep(static, bodies, 0.1, np.random.default_rng(0))
    part = simulate_sweep(static, bodies, 0.1, np.random.default_rng(0), scope="people")
    assert len(part) < 0.3 * len(full)
    for k in (1, 2):
        a, b = full["instance"] == k, part["instance"] == k
        assert a.sum() > 10
        for name in ("x", "y", "z", "ring", "time", "body_part", "body_vertex"):
            np.testing.assert_array_equal(full[name][a], part[name][b])
