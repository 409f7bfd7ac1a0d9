"""Non-rotating scan patterns from a config: a generation whose sensor is ``risley-mid40`` (a
rosette that continues from frame to frame) or ``mems-raster`` (a raster, the same every frame).
The pattern is recorded in the file's sensor; consecutive rosette frames differ as the prisms
turn, raster frames repeat; ``points_in_world`` puts every static point on the triangle it hit
and every person point on the body posed at its firing time, within 1 mm; the raster's angles
against its closed form."""

from __future__ import annotations

import json

import h5py
import numpy as np
import pytest
import yaml

from simlidar.formats import points_in_world
from simlidar.sensor import load_sensor
from simlidar.sensor.patterns import make_pattern
from test_moving_sensor import _triangle_distance  # tests/ is on the path (pytest rootdir conftest)


def _generate(tmp_path, sensor: str):
    from simlidar.generate.config import load_generation_config
    from simlidar.generate.shard import run_shard, shard_path

    cfg = load_generation_config({
        "duration_s": 0.2, "seed": 2, "scenes": ["street"], "motions": ["waving"], "sensors": [sensor],
        "bodies": {"population": "mean"},
        "placements": [{"type": "standing", "distance": 9.0, "azimuth_deg": 3.0}],
        "simulation": {"noise": False, "store": "all", "block_columns": 100}, "export": {"lidarcap": False}})
    spec = cfg.shards[0]
    run_shard(spec, tmp_path, json.dumps(cfg.raw))
    return spec, shard_path(tmp_path, spec)


def _frame(f: h5py.File, i: int) -> dict[str, np.ndarray]:
    a, b = f["frames/offsets"][i], f["frames/offsets"][i + 1]
    return {k: f["points"][k][a:b] for k in ("x", "y", "z", "column", "geom_id", "prim_id", "instance", "time")}


@pytest.mark.parametrize("sensor", ["risley-mid40", "mems-raster"])
def test_pattern_generation_puts_points_on_the_scene_and_the_person(tmp_path, sensor):
    from simlidar.generate.shard import build_shard

    spec, path = _generate(tmp_path, sensor)
    scene = spec.scene
    _, _, people, _ = build_shard(spec)
    with h5py.File(path) as f:
        assert yaml.safe_load(f.attrs["sensor"])["pattern"]["type"] == make_pattern(load_sensor(sensor)).type
        frames = [_frame(f, i) for i in range(2)]
        t0 = f["frames/time_s"][()]
    same = np.array_equal(frames[0]["column"], frames[1]["column"]) and np.array_equal(frames[0]["x"], frames[1]["x"])
    if sensor == "risley-mid40":  # the rosette advances: frame 1 fires other directions than frame 0
        assert not same
    else:  # the raster repeats: a static scene gives the same points (no noise, the person aside)
        both = np.intersect1d(*(fr["column"][fr["instance"] == 0] for fr in frames))
        assert len(both) > 1000
        x = [fr["x"][np.isin(fr["column"], both) & (fr["instance"] == 0)] for fr in frames]
        assert np.array_equal(x[0], x[1])
    for i, fr in enumerate(frames):
        pw = points_in_world(path, i)
        on_scene = fr["geom_id"] < len(scene.meshes)
        assert on_scene.sum() > 1000
        for gi in np.unique(fr["geom_id"][on_scene]):
            sel = on_scene & (fr["geom_id"] == gi)
            m = scene.meshes[gi]
            tri = np.asarray(m.vertices, dtype=np.float64)[np.asarray(m.faces)[fr["prim_id"][sel]]]
            assert _triangle_distance(pw[sel], tri[:, 0], tri[:, 1], tri[:, 2]).max() < 1e-3
        on = fr["instance"] == 1
        assert on.sum() >= 20, on.sum()
        verts, _ = people[0].posed(t0[i] + fr["time"][on].astype(np.float64))
        tri = verts[np.arange(on.sum())[:, None], people[0].body.faces_np[fr["prim_id"][on]]]
        assert _triangle_distance(pw[on], tri[:, 0], tri[:, 1], tri[:, 2]).max() < 1e-3


def test_raster_angles_follow_the_mirrors():
    sensor = load_sensor("mems-raster")
    p = make_pattern(sensor)
    rays = p.frame_rays()
    assert len(rays) == sensor.columns == 15_000
    az = np.arctan2(rays.directions[:, 1], rays.directions[:, 0])
    el = np.arcsin(rays.directions[:, 2])
    h, v = np.radians(sensor.pattern.section.fov_deg)
    assert az.min() == pytest.approx(-h / 2, abs=1e-6) and az.max() == pytest.approx(h / 2, abs=1e-4)
    assert el.max() == pytest.approx(v / 2) and el.min() == pytest.approx(-v / 2, abs=v / len(rays) * 2)
    turns = np.count_nonzero(np.diff(np.sign(np.diff(az))) != 0)  # one turn of the fast mirror per line
    assert abs(turns - (sensor.pattern.section.lines - 1)) <= 1
    np.testing.assert_allclose(np.diff(el), -v / len(rays), rtol=1e-9)  # the slow mirror: linear


def test_pattern_section_is_validated(tmp_path):
    from simlidar.errors import SimlidarError

    with pytest.raises(SimlidarError, match="columns: expected the shots per frame"):
        load_sensor("mems-raster", yaml_overrides={"columns": 1000})
    with pytest.raises(SimlidarError, match="elevation_deg: expected one laser"):
        load_sensor("risley-mid40", yaml_overrides={"elevation_deg": [0.0, 1.0]})
    with pytest.raises(SimlidarError, match="pattern.lines"):
        load_sensor("mems-raster", yaml_overrides={"pattern": {"type": "raster", "fov_deg": [70, 30], "lines": 1,
                                                              "shot_rate_hz": 150000.0}})
