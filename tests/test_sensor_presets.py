"""Presets reproduce the real calibration files; ring, tables and YAML round trip."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from simlidar.sensor import list_presets, load_sensor, sensor_to_yaml, with_overrides

# the real calibration files, shipped with the tests (tests/data/calibration/README.md: origin and licences)
REF = Path(__file__).resolve().parent / "data" / "calibration"

VELODYNE = {
    "vlp-16": "velodyne_VLP16db.yaml",
    "vlp-32c": "velodyne_VeloView-VLP-32C.yaml",
    "hdl-32e": "velodyne_32db.yaml",
    "hdl-64e": "velodyne_64e_utexas.yaml",
    "vls-128": "velodyne_VLS128.yaml",
}
OUSTER = {
    "os1-64": "ouster_os1-64_legacy.json",
    "os1-128": "ouster_os1-128_1024x10.json",
    "os0-128": "ouster_os0-128_1024x10.json",
    "os2-128": "ouster_os2-128_1024x10.json",
    "lidarhuman26m": "ouster_os2-128_1024x10.json",
}


DESIGNED = {"risley-mid40", "mems-raster"}  # non-rotating patterns, designed from published figures (no calibration file)


def test_every_named_preset_ships():
    assert set(list_presets()) == set(VELODYNE) | set(OUSTER) | {"waymo-top"} | DESIGNED


def test_calibration_files_ship_with_the_tests():
    names = set(VELODYNE.values()) | set(OUSTER.values()) | {"LICENSE-velodyne.txt", "LICENSE-ouster.txt", "README.md"}
    assert names <= {p.name for p in REF.iterdir()}


@pytest.mark.parametrize("name", sorted(VELODYNE))
def test_velodyne_preset_matches_calibration_file(name):
    lasers = sorted(yaml.safe_load((REF / VELODYNE[name]).read_text())["lasers"], key=lambda l: l["laser_id"])
    s = load_sensor(name)
    # vert_correction / rot_correction are radians; rot_correction is ccw-positive in the ROS frame
    np.testing.assert_allclose(np.degrees(s.elevation_rad), np.degrees([l["vert_correction"] for l in lasers]), rtol=0, atol=1e-6)
    np.testing.assert_allclose(np.degrees(s.azimuth_offset_rad), np.degrees([l["rot_correction"] for l in lasers]), rtol=0, atol=1e-6)
    assert s.beam_origin_offset_m == 0.0 and s.direction == "cw"


@pytest.mark.parametrize("name", sorted(OUSTER))
def test_ouster_preset_matches_calibration_file(name):
    meta = json.loads((REF / OUSTER[name]).read_text())
    beams = meta.get("beam_intrinsics", meta)
    s = load_sensor(name)
    np.testing.assert_allclose(np.degrees(s.elevation_rad), beams["beam_altitude_angles"], rtol=0, atol=1e-6)
    # Ouster measures beam azimuth clockwise; simlidar counter-clockwise
    np.testing.assert_allclose(np.degrees(s.azimuth_offset_rad), -np.asarray(beams["beam_azimuth_angles"]), rtol=0, atol=1e-6)
    assert s.beam_origin_offset_m == pytest.approx(beams["lidar_origin_to_beam_origin_mm"] / 1000.0, abs=1e-12)
    np.testing.assert_array_equal(s.firing_offset_s, 0.0)


def test_lidarhuman26m_is_os2_128_at_2048x10():
    """The working assumption (docs/VALIDATION.md): the OS2-128's table and return model at 2048 x 10."""
    import dataclasses

    s, os2 = load_sensor("lidarhuman26m"), load_sensor("os2-128")
    assert (s.columns, s.rate_hz, s.num_beams) == (2048, 10.0, 128)
    assert s.points_per_second == 2_621_440
    for f in dataclasses.fields(s):
        if f.name not in ("name", "source", "pattern"):
            np.testing.assert_array_equal(getattr(s, f.name), getattr(os2, f.name), err_msg=f.name)
    for f in dataclasses.fields(s.pattern):  # the rotating pattern's firing but for its columns
        if f.name != "columns":
            np.testing.assert_array_equal(getattr(s.pattern, f.name), getattr(os2.pattern, f.name), err_msg=f.name)
    # tilted 12 deg down from 5 m (scene 1) it sees the feet at 12 m and the head at 28 m
    top, bottom = np.degrees(s.elevation_rad.max()) - 12.0, np.degrees(s.elevation_rad.min()) - 12.0
    assert bottom < -np.degrees(np.arctan2(5.0, 12.0)) and top > -np.degrees(np.arctan2(5.0 - 1.9, 28.0))


@pytest.mark.parametrize("name", ["vlp-16", "hdl-64e", "os0-128", "waymo-top"])
def test_ring_is_elevation_rank(name):
    s = load_sensor(name)
    ring = s.ring
    assert sorted(ring) == list(range(s.num_beams))
    # independent: the ring-r beam is the r-th lowest elevation
    np.testing.assert_array_equal(s.elevation_rad[np.argsort(ring)], np.sort(s.elevation_rad))
    assert s.elevation_rad[ring == 0][0] == s.elevation_rad.min()


def test_waymo_top_design():
    s = load_sensor("waymo-top")
    el = np.sort(np.degrees(s.elevation_rad))
    assert s.num_beams == 64 and s.return_model.max_range_m == 75.0
    assert el[0] == pytest.approx(-17.6, abs=1e-9) and el[-1] == pytest.approx(2.4, abs=1e-9)
    steps = np.diff(el)
    assert np.all(np.diff(steps) < 0)  # spacing shrinks towards the top (horizon side): denser near the horizon
    assert steps[-1] < 0.5 * steps[0]
    assert "not" in s.source and "designed" in s.source


def test_timing_figures():
    vlp = load_sensor("vlp-16")
    assert vlp.columns == 1808 and vlp.column_period_s == pytest.approx(1 / 18080)
    np.testing.assert_allclose(vlp.firing_offset_s, np.arange(16) * 2.304e-6)
    hdl = load_sensor("hdl-64e")
    np.testing.assert_allclose(hdl.firing_offset_s, (np.arange(64) % 32) * 1.152e-6)
    vls = load_sensor("vls-128")
    assert vls.firing_offset_s.max() == pytest.approx(16 * 2.665e-6) and vls.firing_offset_s.max() < 53.3e-6


@pytest.mark.parametrize("name", ["vlp-16", "os1-128", "hdl-64e"])
def test_resolved_yaml_round_trips(tmp_path, name):
    s = with_overrides(load_sensor(name), columns=512, start_azimuth_rad=np.radians(12.0))
    path = tmp_path / "mine.yaml"
    path.write_text(sensor_to_yaml(s))
    t = load_sensor(path)
    np.testing.assert_allclose(t.elevation_rad, s.elevation_rad, rtol=0, atol=1e-11)
    np.testing.assert_allclose(t.azimuth_offset_rad, s.azimuth_offset_rad, rtol=0, atol=1e-11)
    np.testing.assert_allclose(t.firing_offset_s, s.firing_offset_s, rtol=0, atol=1e-12)
    assert t.start_azimuth_rad == pytest.approx(s.start_azimuth_rad, abs=1e-11)
    assert (t.columns, t.name, t.return_model) == (512, s.name, s.return_model)


def test_user_file_with_base_and_overrides(tmp_path):
    path = tmp_path / "tilted.yaml"
    path.write_text("base: os1-128\ncolumns: 2048\nstart_azimuth_deg: 90\n")
    s = load_sensor(path, rate_hz=5.0)
    assert (s.columns, s.rate_hz, s.num_beams, s.name) == (2048, 5.0, 128, "tilted")
    assert s.start_azimuth_rad == pytest.approx(np.radians(90))
    n = s.noiseless()
    q = n.return_model
    assert q.noise_sigma_a_m == q.noise_sigma_b == q.drop_prob == q.weak_drop_intensity == 0.0
