"""The three concepts of the simulation core: the rotating scan pattern gives the ray grid's rays bit
for bit, and every platform gives vectorised world-from-sensor poses that match their definition."""

import numpy as np
import pytest

from simlidar.errors import SimlidarError
from simlidar.platform import PLATFORMS, LinearPlatform, StaticPlatform, TrajectoryPlatform, from_record, make_platform
from simlidar.sensor import load_sensor, sweep_rays, world_from_sensor
from simlidar.sensor.patterns import RotatingPattern, make_pattern

FIELDS = ("origins", "directions", "time_s", "column", "laser", "ring", "azimuth_rad")


@pytest.mark.parametrize("preset", ["vlp-16", "os1-64"])
def test_rotating_pattern_is_sweep_rays_bit_for_bit(preset):
    sensor = load_sensor(preset, columns=256)
    pattern = make_pattern(sensor)
    ref = sweep_rays(sensor)
    for got in (pattern.frame_rays(), pattern.rays()):
        for k in FIELDS:
            a, b = getattr(got, k), getattr(ref, k)
            assert a.dtype == b.dtype and a.tobytes() == b.tobytes(), k
    # a time slice: exactly the columns starting in it, the same bits as asking sweep_rays for them
    t0, t1 = 0.25 * pattern.frame_period_s, 0.5 * pattern.frame_period_s
    part = pattern.rays(t0, t1)
    cols = np.unique(part.column)
    assert cols[0] * sensor.column_period_s >= t0 and cols[-1] * sensor.column_period_s < t1
    assert len(cols) == 64
    sub = sweep_rays(sensor, cols)
    for k in FIELDS:
        assert getattr(part, k).tobytes() == getattr(sub, k).tobytes(), k
    assert isinstance(pattern, RotatingPattern) and pattern.rays_per_frame == 256 * sensor.num_beams


def test_static_and_linear_platforms():
    T0 = world_from_sensor([1.0, 2.0, 1.9, 0.0, np.radians(5), np.radians(30)])
    t = np.array([0.0, 0.05, 0.1, 1.0])
    static = make_platform(None, T0)
    assert isinstance(static, StaticPlatform) and not static.moves
    assert np.array_equal(static.world_from_sensor(t), np.broadcast_to(T0, (4, 4, 4)))
    straight = make_platform(PLATFORMS.parse({"type": "linear", "speed_mps": 10.0}, "test"), T0)
    P = straight.world_from_sensor(t)
    assert np.allclose(P[:, :3, :3], T0[:3, :3])  # no turning
    heading = np.array([np.cos(np.radians(30)), np.sin(np.radians(30)), 0.0])  # default: the mount's yaw
    assert np.allclose(P[:, :3, 3], T0[:3, 3] + 10.0 * t[:, None] * heading)
    turning = make_platform(PLATFORMS.parse({"type": "linear", "speed_mps": 10.0, "heading_deg": 90.0, "yaw_rate_deg_s": 36.0}, "test"), T0)
    P = turning.world_from_sensor(np.linspace(0.0, 10.0, 101))  # one full turn in 10 s: a circle of radius v / w
    r = 10.0 / np.radians(36.0)
    centre = T0[:3, 3] + np.array([-r, 0.0, 0.0])  # heading +y, turning left
    assert np.allclose(np.linalg.norm(P[:, :2, 3] - centre[:2], axis=1), r)
    assert np.allclose(P[-1], T0, atol=1e-9)
    dt = 1e-6
    a, b = turning.world_from_sensor(np.array([3.0, 3.0 + dt]))
    assert np.linalg.norm(b[:3, 3] - a[:3, 3]) / dt == pytest.approx(10.0, rel=1e-6)
    for p in (static, straight, turning):
        assert np.array_equal(from_record(p.record()).world_from_sensor(t), p.world_from_sensor(t))


def test_trajectory_platform(tmp_path):
    rows = np.array([[0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0],
                     [1.0, 4.0, 2.0, 2.0, 10.0, 0.0, 90.0],
                     [3.0, 4.0, 6.0, 3.0, 0.0, -20.0, 180.0]])
    path = tmp_path / "path.csv"
    path.write_text("t,x,y,z,roll,pitch,yaw\n# a comment\n" + "\n".join(",".join(f"{v:g}" for v in r) for r in rows) + "\n")
    traj = make_platform(PLATFORMS.parse({"type": "trajectory", "file": str(path)}, "test"), np.eye(4))
    assert isinstance(traj, TrajectoryPlatform)
    P = traj.world_from_sensor(rows[:, 0])
    for p, r in zip(P, rows):  # at the samples: exactly the rows' poses (the mount's convention)
        assert np.allclose(p, world_from_sensor([*r[1:4], *np.radians(r[4:7])]), atol=1e-12)
    mid = traj.pose(0.5)
    assert np.allclose(mid[:3, 3], [2.0, 1.0, 2.0])  # linear in position
    yaw = np.degrees(np.arctan2(mid[1, 0], mid[0, 0]))
    assert yaw == pytest.approx(45.0, abs=0.5)  # slerp: half way (roll 5 deg at the same time)
    with pytest.raises(SimlidarError, match="times within"):
        traj.world_from_sensor(np.array([3.5]))
    assert np.array_equal(from_record(traj.record()).world_from_sensor(np.array([0.3, 2.2])),
                          traj.world_from_sensor(np.array([0.3, 2.2])))
    bad = tmp_path / "bad.csv"
    bad.write_text("0,0,0,0,0,0,0\n0,1,0,0,0,0,0\n")
    with pytest.raises(SimlidarError, match="strictly increasing"):
        TrajectoryPlatform.from_file(bad)


def test_linear_platform_travel_bound():
    p = LinearPlatform(np.eye(4), 10.0, 0.0, np.radians(20.0))
    dist, ang = p.max_travel(0.0, 0.1)
    assert dist == pytest.approx(0.5, rel=1e-3) and ang == pytest.approx(np.radians(1.0), rel=1e-6)


def test_one_pose_per_firing_instant_is_the_per_ray_pose_bit_for_bit(tmp_path):
    """``rays_at_firings`` (one pose per firing instant, what ``cast_moving`` calls) gives the very
    numbers of the (N,4,4) pose per ray of ``Platform.rays_in_world``, for every kind."""
    from simlidar.platform.base import Platform
    from simlidar.simulate.scene_scan import scene_caster

    rows = np.array([[0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0], [1.0, 4.0, 2.0, 2.0, 10.0, 0.0, 90.0]])
    path = tmp_path / "path.csv"
    path.write_text("\n".join(",".join(f"{v:g}" for v in r) for r in rows) + "\n")
    mount = world_from_sensor([1.0, 2.0, 1.7, 0.01, -0.02, 0.3])
    kinds = [StaticPlatform(mount), LinearPlatform(mount, 10.0), LinearPlatform(mount, 8.0, 1.0, np.radians(5.0)),
             TrajectoryPlatform.from_file(path)]
    rays = make_pattern(load_sensor("hdl-64e")).frame_rays()
    instants, firing = np.unique(rays.time_s, return_inverse=True)
    assert len(instants) < len(rays.time_s)  # lasers fire together: fewer poses than rays
    for p in kinds:
        for t0 in (0.0, 0.3):
            want = Platform.rays_in_world(p, t0 + rays.time_s, rays.origins, rays.directions)
            got = p.rays_at_firings(t0 + instants, firing.reshape(-1), rays.origins, rays.directions)
            assert all(np.array_equal(a, b) for a, b in zip(got, want)), type(p).__name__
    from simlidar.scene import load_scene

    scene = load_scene("patio")
    assert scene_caster(scene, "default") is scene_caster(load_scene("patio"), "default")  # kept across shards
