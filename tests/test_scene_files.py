"""Scenes: every shipped scene loads, both backends agree on it, bad scene files are refused."""

from __future__ import annotations

import numpy as np
import pytest

from simlidar.cli import main
from simlidar.errors import SimlidarError
from simlidar.raycast.agreement import cast_with, compare_hits
from simlidar.scene import list_scenes, load_scene
from simlidar.sensor import load_sensor, sweep_rays, world_from_sensor


def test_shipped_scenes():
    assert {"patio", "courtyard", "open-field", "street"} <= set(list_scenes())
    patio, court, street = load_scene("patio"), load_scene("courtyard"), load_scene("street")
    assert patio.sensor_mount[2] == 5.0 and patio.people_distance_m == (12.0, 28.0)
    assert court.sensor_mount[2] == 7.0 and court.people_distance_m == (14.0, 24.0)
    assert 1.7 <= street.sensor_mount[2] <= 2.0
    assert any(m.semantic == "vehicle" for m in street.meshes)


@pytest.mark.parametrize("name", list_scenes())
def test_embree_and_mitsuba_agree_on_every_shipped_scene(name):
    scene = load_scene(name)
    sensor = load_sensor("os1-64", columns=512)
    rays = sweep_rays(sensor)
    T = world_from_sensor(scene.sensor_mount)
    o = rays.origins @ T[:3, :3].T + T[:3, 3]
    d = rays.directions @ T[:3, :3].T
    meshes = [(m.name, m.vertices, m.faces) for m in scene.meshes]
    a = cast_with("embree", meshes, o, d)
    b = cast_with("mitsuba", meshes, o, d)
    agree = compare_hits(a, b)
    assert agree.hits > 1000
    assert agree.ok(1e-4), agree


def test_patio_mount_sees_the_feet_at_12_m():
    # the paper's setup: a level OS1-128 at 5 m misses feet at 12 m (lowest beam ~ -21 deg);
    # the patio's pitched mount must see them
    sensor = load_sensor("lidarhuman26m")
    feet = np.degrees(np.arctan2(-5.0, 12.0))
    assert np.degrees(sensor.elevation_rad.min()) > feet
    pitch = np.degrees(load_scene("patio").sensor_mount[4])
    assert np.degrees(sensor.elevation_rad.min()) - pitch < feet


@pytest.mark.parametrize("body, field", [
    ("objects: []\n", "objects"),
    ("objects:\n  - {type: blob}\n", "objects[0].type"),
    ("objects:\n  - {type: box, center: [0, 0, 0], size: [1, -1, 1]}\n", "objects[0].size"),
    ("objects:\n  - {type: mesh, file: nowhere.obj}\n", "objects[0].file"),
    ("objects:\n  - {type: ground, class: lava}\n", "objects[0].class"),
    ("objects:\n  - {type: ground, reflectivity: 3}\n", "objects[0].reflectivity"),
    ("objects: [\n", "line"),
])
def test_bad_scene_files(tmp_path, capsys, body, field):
    p = tmp_path / "bad.yaml"
    p.write_text(body)
    with pytest.raises(SimlidarError) as e:
        load_scene(p)
    assert str(p) in str(e.value) and field in str(e.value)
    out = tmp_path / "scan.ply"
    assert main(["scan", "--scene", str(p), "--out", str(out)]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1
    assert not out.exists()


def test_a_generation_config_moves_a_scenes_sensor(tmp_path, capsys):
    """``scenes: [{scene: street, mount: {z: 1.73}}]``: the shards' scene is the street with the
    given mount fields replaced and the rest its own, under the entry's name; a config naming only
    scenes by name keeps its hash; a bad mount field is one line naming it."""
    import math

    import yaml

    from simlidar.cli import main
    from simlidar.generate.config import load_generation_config

    base = {"duration_s": 0.1, "sensors": ["hdl-64e"], "motions": ["walking"], "placements": [{"type": "standing", "distance": 12.0, "azimuth_deg": 0.0}]}
    street = load_scene("street")
    moved = load_generation_config({**base, "scenes": [{"scene": "street", "mount": {"z": 1.73, "pitch_deg": 1.0}, "name": "low"}]})
    scene = moved.shards[0].scene
    assert scene.name == "low" and [m.name for m in scene.meshes] == [m.name for m in street.meshes]
    assert scene.sensor_mount[2] == 1.73 and math.isclose(scene.sensor_mount[4], math.radians(1.0))
    assert scene.sensor_mount[:2] == street.sensor_mount[:2] and scene.sensor_mount[5] == street.sensor_mount[5]
    assert "low" in moved.shards[0].name
    assert moved.config_hash != load_generation_config({**base, "scenes": ["street"]}).config_hash
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump({**base, "scenes": [{"scene": "street", "mount": {"pitch_deg": 120.0}}]}))
    assert main(["config", "show", str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "scenes[0]" in err[0] and "pitch_deg" in err[0]
