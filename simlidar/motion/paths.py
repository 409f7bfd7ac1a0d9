"""``place_motion``: put a motion on a path in the z-up world, relative to the sensor.

Path specs are placements (``simlidar.placement``: standing, line, circle, random_walk, each kind
one module; distances in metres from the sensor, angles in degrees, azimuth 0 on +x, CCW); a
random walk needs ``rng``.

A travelling motion (mean horizontal speed > 0.2 m/s) at a standing spot (a kind whose
``stands`` is True: ``standing``) is played on the
spot (a treadmill: travel removed, sway kept, facing as ``facing_deg`` says). On the other paths
it is bent onto the path: its travelled
distance becomes the distance along the path, its sway is kept, and it is turned so its direction
of travel follows the path (a walk faces along the path, a side-step stays sideways). A motion
on the spot stands at the path's start, facing along the path (or as ``facing_deg`` says). The
root height is kept from the motion; its ground (z = 0) is moved to ``ground_z``.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from simlidar.motion import kinematics, rot
from simlidar.motion.motion import Motion
from simlidar.placement import Placement, PlacementSection, placement_of

LOCOMOTION_SPEED = 0.2  # m/s


def _along(poly: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Points (N, 2) and headings (N,) at arc lengths s along a polyline."""
    seg = np.diff(poly, axis=0)
    seg_len = np.linalg.norm(seg, axis=1)
    keep = seg_len > 1e-9
    seg, seg_len, start = seg[keep], seg_len[keep], poly[:-1][keep]
    cum = np.concatenate([[0.0], np.cumsum(seg_len)])
    k = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(seg) - 1)
    frac = (s - cum[k]) / seg_len[k]
    return start[k] + frac[:, None] * seg[k], np.arctan2(seg[k, 1], seg[k, 0])


def _smooth(x: np.ndarray, window: int) -> np.ndarray:
    if window <= 1:
        return x
    kernel = np.ones(window) / window
    pad = np.pad(x, ((window // 2, window - 1 - window // 2), (0, 0)), mode="reflect", reflect_type="odd")
    return np.stack([np.convolve(pad[:, k], kernel, mode="valid") for k in range(x.shape[1])], -1)


def place_motion(motion: Motion, path: Placement | PlacementSection | dict, sensor_xy=(0.0, 0.0), ground_z: float = 0.0,
                 rng=None) -> Motion:
    """The motion moved onto ``path`` (see the module docstring): a ``simlidar.placement.Placement``
    (a shard's, resolved), its validated section, or a mapping such as ``{type: standing,
    distance: 12}`` (validated here by its kind's section); returns a new, non-looping Motion."""
    placement = placement_of(path)
    sensor = np.asarray(sensor_xy, dtype=np.float64)[:2]
    n = motion.num_frames
    j0 = kinematics.rest_joints(motion.betas)[0]
    pelvis = motion.trans + j0
    xy = pelvis[:, :2]
    smooth_xy = _smooth(xy, int(round(motion.fps * 1.0)) | 1)
    vel = np.gradient(smooth_xy, axis=0) * motion.fps if n > 1 else np.zeros((n, 2))
    step = np.linalg.norm(np.diff(smooth_xy, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(step)])
    travelling = n > 1 and s[-1] / max(motion.duration_s, 1e-9) > LOCOMOTION_SPEED
    poly = placement.polyline(sensor, float(s[-1]), rng)
    root = rot.aa_to_mat(motion.poses[:, :3])
    stands = placement.stands
    if travelling and stands:
        # locomotion at a standing spot: played on the spot (a treadmill), its travel removed,
        # its direction of travel turned to face the sensor (turned by facing_deg)
        heading = np.arctan2(vel[:, 1], vel[:, 0])
        q, _ = _along(poly, np.zeros(1))
        target = np.arctan2(*(sensor - q[0])[::-1]) + placement.facing_rad
        yaw = target - heading
        res = xy - smooth_xy
        c, sn = np.cos(yaw), np.sin(yaw)
        new_xy = q[0] + np.stack([c * res[:, 0] - sn * res[:, 1], sn * res[:, 0] + c * res[:, 1]], -1)
    elif travelling:
        heading = np.arctan2(vel[:, 1], vel[:, 0])
        q, h = _along(poly, s)
        yaw = h - heading
        res = xy - smooth_xy
        c, sn = np.cos(yaw), np.sin(yaw)
        new_xy = q + np.stack([c * res[:, 0] - sn * res[:, 1], sn * res[:, 0] + c * res[:, 1]], -1)
    else:
        q, h = _along(poly, np.zeros(1))
        fwd = root[0] @ np.array([0.0, 0.0, 1.0])
        facing0 = np.arctan2(fwd[1], fwd[0])
        target = h[0]
        if stands:
            to_sensor = np.arctan2(*(sensor - q[0])[::-1])
            target = to_sensor + placement.facing_rad
        yaw = np.full(n, target - facing0)
        c, sn = np.cos(yaw), np.sin(yaw)
        d = xy - xy[0]
        new_xy = q[0] + np.stack([c * d[:, 0] - sn * d[:, 1], sn * d[:, 0] + c * d[:, 1]], -1)
    rz = rot.axis_rot("z", yaw)
    poses = motion.poses.copy()
    poses[:, :3] = rot.mat_to_aa(rz @ root)
    trans = motion.trans.copy()
    trans[:, :2] = new_xy - j0[:2]
    trans[:, 2] += ground_z
    return replace(motion, poses=poses, trans=trans, loop=False, name=f"{motion.name}@{placement.type}")
