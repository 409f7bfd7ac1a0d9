"""Sweep rays against the preset files and independent references: unit directions on the
preset's beam table, the azimuth step 2 pi / columns in the spin direction, firing times that rise
through the sweep at the spin rate, the Ouster SDK's point formula, the mount pose against scipy."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.spatial.transform import Rotation

from simlidar.sensor import load_sensor, sweep_rays, with_overrides, world_from_sensor

PRESETS = Path(__file__).resolve().parent.parent / "simlidar" / "sensor" / "presets"
ROTATING = ["vlp-16", "hdl-64e", "vls-128", "os1-64"]


def _preset_file(name: str) -> dict:
    return yaml.safe_load((PRESETS / f"{name}.yaml").read_text())


def _on_circle(a: np.ndarray) -> np.ndarray:
    """An angle difference wrapped to (-pi, pi]."""
    return np.angle(np.exp(1j * a))


@pytest.mark.parametrize("name", ROTATING)
def test_directions_are_unit_vectors_on_the_preset_beam_table(name):
    s, table = load_sensor(name), _preset_file(name)
    r = sweep_rays(s)
    assert len(r) == s.columns * s.num_beams
    np.testing.assert_allclose(np.linalg.norm(r.directions, axis=1), 1.0, atol=1e-12)
    elevation = np.radians(np.asarray(table["elevation_deg"], dtype=np.float64))
    assert elevation.size == s.num_beams
    np.testing.assert_allclose(np.arcsin(r.directions[:, 2]), elevation[r.laser], atol=1e-9)
    # the ring is the elevation rank: ring 0 the lowest beam
    np.testing.assert_array_equal(np.argsort(np.argsort(elevation, kind="stable")), s.ring)
    np.testing.assert_array_equal(r.ring, s.ring[r.laser])
    # a direction's azimuth is the ray's reported azimuth
    np.testing.assert_allclose(_on_circle(np.arctan2(r.directions[:, 1], r.directions[:, 0]) - r.azimuth_rad), 0.0, atol=1e-9)


@pytest.mark.parametrize("name", ["vlp-16", "os1-64"])
@pytest.mark.parametrize("direction", ["cw", "ccw"])
def test_each_laser_steps_2pi_over_columns_in_the_spin_direction(name, direction):
    s = with_overrides(load_sensor(name), direction=direction)
    r = sweep_rays(s)
    az = r.azimuth_rad.reshape(s.columns, s.num_beams)
    step = _on_circle(np.diff(az, axis=0))
    sign = -1.0 if direction == "cw" else 1.0
    np.testing.assert_allclose(step, sign * 2 * np.pi / s.columns, atol=1e-9)
    # one revolution: the last column and one step more close the circle
    np.testing.assert_allclose(_on_circle(az[-1] + sign * 2 * np.pi / s.columns - az[0]), 0.0, atol=1e-9)


@pytest.mark.parametrize("name", ROTATING)
def test_firing_times_rise_through_the_sweep_at_the_spin_rate(name):
    s, table = load_sensor(name), _preset_file(name)
    r = sweep_rays(s)
    L = s.num_beams
    assert r.time_s.min() >= 0.0 and r.time_s.max() < 1.0 / s.rate_hz
    t = r.time_s.reshape(s.columns, L)
    assert np.all(t[1:].min(axis=1) > t[:-1].max(axis=1))  # every ray of column c+1 after every ray of c
    np.testing.assert_array_equal(r.column.reshape(s.columns, L), np.arange(s.columns)[:, None].repeat(L, 1))
    # within a column, the lasers fire at the preset file's offsets
    offsets = np.asarray(table.get("firing_offset_us", np.zeros(L)), dtype=np.float64) * 1e-6
    np.testing.assert_allclose(t - t[:, :1], np.broadcast_to(offsets - offsets[0], t.shape), atol=1e-9)
    # the encoder turns at rate_hz: a laser's azimuth advances 2 pi rate per second of firing time
    sign = -1.0 if s.direction == "cw" else 1.0
    az = r.azimuth_rad.reshape(s.columns, L)
    turned = _on_circle(az - az[:1] - sign * 2 * np.pi * s.rate_hz * (t - t[:1]))
    np.testing.assert_allclose(turned, 0.0, atol=1e-9)


@pytest.mark.parametrize("name", ROTATING)
def test_the_encoder_starts_at_the_preset_start_azimuth(name):
    """At time 0 of the sweep the encoder stands at the preset's start_azimuth_deg."""
    s, table = load_sensor(name), _preset_file(name)
    r = sweep_rays(s, columns=np.array([0]))
    sign = -1.0 if s.direction == "cw" else 1.0
    encoder_at_zero = r.azimuth_rad - s.azimuth_offset_rad[r.laser] - sign * 2 * np.pi * s.rate_hz * r.time_s
    np.testing.assert_allclose(_on_circle(encoder_at_zero - np.radians(table.get("start_azimuth_deg", 0.0))), 0.0, atol=1e-12)


def test_ouster_points_match_the_sdk_formula():
    """x = (r - n) cos(th_e + th_a) cos(phi) + n cos(th_e) ... (ouster_client make_xyz_lut), sensor frame."""
    s = load_sensor("os1-128")
    cols = np.arange(0, 1024, 37)
    r = sweep_rays(s, columns=cols)
    rng_m = 17.5
    pts = r.origins + rng_m * r.directions  # rng_m = distance from the beam origin
    n = s.beam_origin_offset_m
    meas = rng_m + n  # Ouster reports the range from the lidar origin side of the offset
    v = np.repeat(cols, s.num_beams)
    enc_lidar = 2 * np.pi - v * 2 * np.pi / s.columns  # lidar frame encoder
    az_beam = np.tile(s.azimuth_offset_rad, cols.size)  # = -beam_azimuth_angles (checked in test_sensor_presets)
    alt = np.tile(s.elevation_rad, cols.size)
    x = (meas - n) * np.cos(enc_lidar + az_beam) * np.cos(alt) + n * np.cos(enc_lidar)
    y = (meas - n) * np.sin(enc_lidar + az_beam) * np.cos(alt) + n * np.sin(enc_lidar)
    z = (meas - n) * np.sin(alt)
    # lidar_to_sensor_transform rotates 180 deg about z (its 36 mm z offset is the sensor-base origin, not modelled)
    np.testing.assert_allclose(pts, np.stack([-x, -y, z], axis=1), atol=1e-9)


def test_a_beam_without_origin_offset_starts_at_the_sensor_origin():
    r = sweep_rays(load_sensor("hdl-64e"), columns=np.array([0, 500, 2082]))
    np.testing.assert_array_equal(r.origins, 0.0)


def test_column_subsets_equal_the_full_sweep():
    s = load_sensor("vlp-16")
    full = sweep_rays(s)
    part = sweep_rays(s, slice(100, 110))
    sel = (full.column >= 100) & (full.column < 110)
    np.testing.assert_array_equal(part.directions, full.directions[sel])
    np.testing.assert_array_equal(part.time_s, full.time_s[sel])
    with pytest.raises(IndexError):
        sweep_rays(s, np.array([s.columns]))


def test_world_from_sensor_is_the_extrinsic_roll_pitch_yaw_rotation():
    """Against scipy: (x, y, z, roll, pitch, yaw) is the rotation about the world's x, then y, then
    z (R = Rz Ry Rx), then the translation; a positive pitch tilts +x down, a yaw turns +x to +y."""
    rng = np.random.default_rng(0)
    for _ in range(50):
        xyz = rng.uniform(-10, 10, 3)
        roll, pitch, yaw = rng.uniform(-np.pi, np.pi), rng.uniform(-np.pi / 2, np.pi / 2), rng.uniform(-np.pi, np.pi)
        t = world_from_sensor((*xyz, roll, pitch, yaw))
        np.testing.assert_allclose(t[:3, :3], Rotation.from_euler("xyz", [roll, pitch, yaw]).as_matrix(), atol=1e-12)
        np.testing.assert_allclose(t[:3, 3], xyz, atol=0)
        np.testing.assert_array_equal(t[3], [0, 0, 0, 1])
    pitch = np.radians(15.0)
    fwd = world_from_sensor((0, 0, 0, 0, pitch, 0))[:3, :3] @ np.array([1.0, 0, 0])
    assert fwd[2] < 0 and fwd[1] == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(world_from_sensor((0, 0, 0, 0, 0, np.pi / 2))[:3, 0], (0, 1, 0), atol=1e-12)
