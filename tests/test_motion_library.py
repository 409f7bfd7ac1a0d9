"""Library actions: ground contact, foot skate, speed, limits, looping; paths (real body LBS)."""

import numpy as np
import pytest
import torch

from simlidar.errors import SimlidarError
from simlidar.motion import list_actions, make_action, place_motion
from simlidar.motion.kinematics import body_model
from simlidar.motion.library import ACTIONS
from simlidar.motion.limits import limit_violations

G = 9.81


def _lbs(m):
    with torch.no_grad():
        out = body_model()(m.poses, m.betas, m.trans)
    return out.vertices.numpy(), out.joints.numpy()


def _foot_mask():
    return {s: np.isin(body_model().vertex_parts.numpy(), js) for s, js in (("L", [7, 10]), ("R", [8, 11]))}


def _segments(mask):
    """(start, end) index pairs of runs of True."""
    d = np.diff(np.concatenate([[0], mask.astype(int), [0]]))
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1)))


@pytest.mark.parametrize("fps", [10.0, pytest.param(100.0, marks=pytest.mark.slow)])
def test_every_action_keeps_feet_on_the_ground(fps):
    feet = _foot_mask()
    assert len(list_actions()) >= 20
    for name in list_actions():
        m = make_action(name, duration_s=10.0, fps=fps)
        assert m.num_frames == int(10 * fps) and np.isfinite(m.poses).all() and np.isfinite(m.trans).all()
        v, j = _lbs(m)
        lowest = v[..., 2].min(1)
        assert lowest.min() > -0.02, f"{name}: penetrates the ground by {-lowest.min():.3f} m"
        airborne = lowest > 0.02
        if ACTIONS[name].flight:  # airborne briefly; the pelvis rises no more than a ballistic arc
            for a, b in _segments(airborne):
                t = (b - a + 2) / fps
                assert t <= 0.7, f"{name}: airborne {t:.2f} s"
                rise = j[a:b, 0, 2].max() - j[max(a - 1, 0), 0, 2]
                assert rise <= G * t**2 / 8 + 0.03, f"{name}: pelvis rises {rise:.3f} m in {t:.2f} s of flight"
        else:
            assert not airborne.any(), f"{name}: floats {lowest.max():.3f} m above the ground"
        for side, sel in feet.items():  # per stance: the planted ankle stays put
            low = v[:, sel, 2].min(1)
            ankle = j[:, 7 if side == "L" else 8, :2]
            for a, b in _segments(low < 0.01):
                if b - a >= 2:
                    skate = np.linalg.norm(ankle[a:b] - ankle[a], axis=1).max()
                    assert skate < 0.05, f"{name} {side} foot skates {skate:.3f} m in one stance"


def test_walk_and_run_travel_at_the_requested_speed():
    for name, nominal in (("walking", 1.3), ("running", 3.0)):
        for speed in (0.7, 1.0, 1.4):
            m = make_action(name, duration_s=10.0, fps=30.0, speed=speed)
            _, j = _lbs(m)
            got = np.linalg.norm(j[-1, 0, :2] - j[0, 0, :2]) / ((m.num_frames - 1) / m.fps)
            assert abs(got - nominal * speed) < 0.1 * nominal * speed, (name, speed, got)


def test_joint_angles_within_documented_limits_for_all_parameters():
    for name in list_actions():
        for kw in ({}, {"amplitude": 2.0, "variation": 1.0, "seed": 3}, {"speed": 0.5, "amplitude": 0.3}):
            m = make_action(name, duration_s=6.0, fps=10.0, **kw)
            assert np.isfinite(m.poses).all()
            assert limit_violations(m.poses) == [], (name, kw)


def test_actions_loop_cleanly_and_seeds_are_reproducible():
    for name in ("waving", "walking", "jumping_jacks", "turning_around"):
        m = make_action(name, duration_s=8.0, fps=30.0, variation=0.5, seed=7)
        _, j = _lbs(m)
        _, j_next = _lbs(type(m)(*m.at_times([m.duration_s]), fps=m.fps, betas=m.betas))
        # the frame after the last equals frame 0 shifted by the loop displacement
        step = np.abs(np.diff(j, axis=0)).max()
        jump = np.abs(j_next[0] - m.loop_offset() - j[0]).max()
        assert jump < 2 * step + 1e-3, (name, jump, step)
        again = make_action(name, duration_s=8.0, fps=30.0, variation=0.5, seed=7)
        assert np.array_equal(again.poses, m.poses)
        other = make_action(name, duration_s=8.0, fps=30.0, variation=0.5, seed=8)
        assert not np.allclose(other.poses, m.poses)


def test_place_motion_line_faces_travel_and_keeps_height():
    walk = make_action("walking", duration_s=6.0, fps=30.0)
    m = place_motion(walk, {"type": "line", "from": 25.0, "to": 15.0, "azimuth_deg": 30.0}, sensor_xy=(1.0, 2.0), ground_z=0.5)
    _, j = _lbs(m)
    az = np.radians(30.0)
    d = np.linalg.norm(j[:, 0, :2] - [1.0, 2.0], axis=1)
    assert abs(d[0] - 25.0) < 0.15 and abs(d[-1] - (25.0 - 1.3 * (m.num_frames - 1) / 30)) < 0.3
    fwd = j[:, 1, :2] - j[:, 2, :2]  # hips: left minus right; facing = left rotated -90 deg
    facing = np.arctan2(-fwd[:, 0], fwd[:, 1])
    assert np.abs(np.angle(np.exp(1j * (facing - (az + np.pi))))).mean() < np.radians(10)
    np.testing.assert_allclose(m.trans[:, 2], walk.trans[:, 2] + 0.5)


def test_place_motion_standing_circle_random_walk():
    wave = make_action("waving", duration_s=3.0, fps=10.0)
    m = place_motion(wave, {"type": "standing", "distance": 12.0, "azimuth_deg": 90.0, "facing_deg": 0.0})
    _, j = _lbs(m)
    assert abs(np.linalg.norm(j[0, 0, :2]) - 12.0) < 0.1
    left = j[0, 1, :2] - j[0, 2, :2]
    facing = np.array([left[1], -left[0]])  # forward = left rotated by -90 deg
    assert np.dot(facing / np.linalg.norm(facing), -j[0, 0, :2] / 12.0) > 0.95  # faces the sensor
    walk = make_action("walking", duration_s=5.0, fps=10.0)
    c = place_motion(walk, {"type": "circle", "radius": 18.0})
    _, jc = _lbs(c)
    assert np.abs(np.linalg.norm(jc[:, 0, :2], axis=1) - 18.0).max() < 0.2
    r = place_motion(walk, {"type": "random_walk", "min": 12.0, "max": 28.0}, rng=np.random.default_rng(0))
    dist = np.linalg.norm(r.trans[:, :2], axis=1)
    assert 11.0 < dist.min() and dist.max() < 29.0
    with pytest.raises(SimlidarError, match="rng"):
        place_motion(walk, {"type": "random_walk", "min": 12.0, "max": 28.0})
    with pytest.raises(SimlidarError, match="type"):
        place_motion(walk, {"type": "teleport"})


def test_bad_action_parameters_are_user_errors():
    with pytest.raises(SimlidarError, match="one of"):
        make_action("moonwalk")
    with pytest.raises(SimlidarError, match="speed"):
        make_action("walking", speed=float("nan"))


def test_locomotion_at_a_standing_spot_stays_there_facing_the_sensor():
    from simlidar.body import load_body
    from simlidar.motion import make_action, place_motion

    walk = make_action("walking", duration_s=4.0, fps=30.0)
    placed = place_motion(walk, {"type": "standing", "distance": 15.0, "azimuth_deg": 10.0, "facing_deg": 0.0})
    body = load_body("open")
    j = body.posed_joints(placed.poses, None, placed.trans).numpy()
    d = np.hypot(j[:, 0, 0], j[:, 0, 1])
    assert np.abs(d - 15.0).max() < 0.3  # played on the spot, not walking off
    # facing the sensor: the body's forward = left x up (SMPL: x left, y up, z forward) points at it
    across = j[:, 1, :2] - j[:, 2, :2]  # right hip -> left hip
    forward = np.stack([across[:, 1], -across[:, 0]], 1)  # (left, 0) x (0, 0, 1)
    to_sensor = -j[:, 0, :2] / np.linalg.norm(j[:, 0, :2], axis=1, keepdims=True)
    cos = (forward * to_sensor).sum(1) / np.linalg.norm(forward, axis=1)
    assert np.median(cos) > 0.9
