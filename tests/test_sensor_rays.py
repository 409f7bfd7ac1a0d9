"""Sweep rays: timing, spin direction, geometry (independent formulas), mount pose."""

from __future__ import annotations

import numpy as np
import pytest

from simlidar.sensor import load_sensor, sweep_rays, with_overrides, world_from_sensor


@pytest.mark.parametrize("name", ["vlp-16", "hdl-64e", "vls-128", "os1-64"])
def test_times_in_sweep_and_increasing_with_column(name):
    s = load_sensor(name)
    r = sweep_rays(s)
    L = s.num_beams
    assert len(r) == s.columns * L
    assert r.time_s.min() >= 0.0 and r.time_s.max() < 1.0 / s.rate_hz
    t = r.time_s.reshape(s.columns, L)
    # every ray of column c+1 fires after every ray of column c
    assert np.all(t[1:].min(axis=1) > t[:-1].max(axis=1))
    np.testing.assert_allclose(t - t[:, :1], np.broadcast_to(s.firing_offset_s - s.firing_offset_s[0], t.shape), atol=1e-12)
    np.testing.assert_array_equal(r.column.reshape(s.columns, L), np.arange(s.columns)[:, None].repeat(L, 1))
    np.testing.assert_array_equal(r.laser[:L], np.arange(L))
    np.testing.assert_array_equal(r.ring[:L], s.ring)


@pytest.mark.parametrize("direction", ["cw", "ccw"])
def test_azimuth_turns_with_the_documented_direction(direction):
    s = with_overrides(load_sensor("os1-64"), direction=direction)
    r = sweep_rays(s)
    az = np.unwrap(r.azimuth_rad.reshape(s.columns, s.num_beams)[:, 0])
    step = np.diff(az)
    expected = (-1 if direction == "cw" else 1) * 2 * np.pi / s.columns
    np.testing.assert_allclose(step, expected, rtol=1e-9)
    # column 0 starts at the back (start azimuth 180 deg): encoder azimuth = az - beam offset
    enc0 = np.mod(r.azimuth_rad[0] - s.azimuth_offset_rad[0], 2 * np.pi)
    assert enc0 == pytest.approx(np.pi, abs=1e-12)


def test_velodyne_rays_follow_the_table_and_time():
    s = load_sensor("hdl-64e")
    r = sweep_rays(s, columns=np.array([0, 500, 2082]))
    d = r.directions
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(np.arcsin(d[:, 2]), np.tile(s.elevation_rad, 3), atol=1e-12)
    # independent: azimuth = pi - 2 pi rate t + offset (clockwise spinner), compare on the circle
    az = np.arctan2(d[:, 1], d[:, 0])
    expect = np.pi - 2 * np.pi * s.rate_hz * r.time_s + np.tile(s.azimuth_offset_rad, 3)
    np.testing.assert_allclose(np.angle(np.exp(1j * (az - expect))), 0.0, atol=1e-12)
    np.testing.assert_allclose(np.angle(np.exp(1j * (r.azimuth_rad - az))), 0.0, atol=1e-12)
    np.testing.assert_array_equal(r.origins, 0.0)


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


def test_column_subsets_equal_the_full_sweep():
    s = load_sensor("vlp-16")
    full = sweep_rays(s)
    part = sweep_rays(s, slice(100, 110))
    sel = (full.column >= 100) & (full.column < 110)
    np.testing.assert_array_equal(part.directions, full.directions[sel])
    np.testing.assert_array_equal(part.time_s, full.time_s[sel])
    with pytest.raises(IndexError):
        sweep_rays(s, np.array([s.columns]))


def test_world_from_sensor_composition():
    roll, pitch, yaw = 0.1, np.radians(15.0), -0.7
    t = world_from_sensor((1.0, 2.0, 5.0, roll, pitch, yaw))
    r = t[:3, :3]
    np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(t[:3, 3], (1, 2, 5))
    # positive pitch alone tilts +x down
    fwd = world_from_sensor((0, 0, 0, 0, pitch, 0))[:3, :3] @ np.array([1.0, 0, 0])
    np.testing.assert_allclose(fwd, (np.cos(pitch), 0, -np.sin(pitch)), atol=1e-12)
    # yaw alone turns +x towards +y
    np.testing.assert_allclose(world_from_sensor((0, 0, 0, 0, 0, np.pi / 2))[:3, 0], (0, 1, 0), atol=1e-12)
    # R = Rz(yaw) Ry(pitch) Rx(roll), composed from single-axis poses
    c, s_ = np.cos, np.sin
    rz = np.array([[c(yaw), -s_(yaw), 0], [s_(yaw), c(yaw), 0], [0, 0, 1]])
    ry = np.array([[c(pitch), 0, s_(pitch)], [0, 1, 0], [-s_(pitch), 0, c(pitch)]])
    rx = np.array([[1, 0, 0], [0, c(roll), -s_(roll)], [0, s_(roll), c(roll)]])
    np.testing.assert_allclose(r, rz @ ry @ rx, atol=1e-12)
