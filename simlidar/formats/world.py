"""Points of a sequence file in the world frame, exactly: each posed at its own firing instant.

A real sensor reports every point in its own frame at the instant it fired; on a moving platform
that frame moves during the sweep (ego-motion distortion). The sequence file stores what undoes
it: per-point ``points/time`` (s since the sweep start), ``frames/time_s`` (the sweep start) and the
platform definition (attribute ``platform``, JSON, ``simlidar.platform.Platform.record()``). A file
without that attribute comes from a static sensor: every point of frame f uses
``frames/world_from_sensor[f]``.

Deskewing (motion compensation) expresses every point of a sweep in ONE sensor frame, the one at
the sweep's start: ``deskew`` does it in memory, the generation option ``deskew: true`` (per
sensor entry) also stores the result as ``points/x_deskewed, y_deskewed, z_deskewed``.
"""

from __future__ import annotations

import os

import h5py
import numpy as np

from simlidar.limits import parse_json
from simlidar.platform import from_record, points_at_firing


def sequence_platform(f: h5py.File):
    """The file's moving platform (``simlidar.platform.Platform``), or None for a static sensor."""
    if "platform" not in f.attrs:
        return None
    record = parse_json(f.attrs["platform"], f"{f.filename}: platform")
    if "platform/samples" in f:  # a path's samples are stored as a dataset, not in the attribute
        record["samples"] = f["platform/samples"][()]
    return from_record(record)


def points_in_world(sequence_path: str | os.PathLike, frame: int) -> np.ndarray:
    """(N,3) float64 world coordinates (m) of frame ``frame``'s points, in the order of its point
    table: p_w = R(t) p_s + p(t) with (R, p) the sensor's world pose at each point's absolute
    firing time t = frames/time_s[frame] + points/time."""
    with h5py.File(sequence_path, "r") as f:
        off = f["frames/offsets"]
        a, b = int(off[frame]), int(off[frame + 1])
        xyz = np.stack([f["points"][k][a:b] for k in ("x", "y", "z")], axis=1).astype(np.float64)
        platform = sequence_platform(f)
        if platform is None:
            return points_at_firing(xyz, None, f["frames/world_from_sensor"][frame])
        t = float(f["frames/time_s"][frame]) + f["points/time"][a:b].astype(np.float64)
    return points_at_firing(xyz, t, platform.world_from_sensor)


DESKEWED_FIELDS: dict[str, str] = {"x_deskewed": "float32", "y_deskewed": "float32", "z_deskewed": "float32"}


def deskew(xyz_sensor: np.ndarray, times_s: np.ndarray, platform, reference_s: float) -> np.ndarray:
    """(N,3) float64: points given in the sensor frame of their own absolute firing times
    ``times_s`` moved into the sensor frame at ``reference_s`` (the sweep's start):
    p_ref = T(ref)^-1 T(t) p."""
    world = points_at_firing(xyz_sensor, times_s, platform.world_from_sensor)
    ref = platform.pose(reference_s)
    return (world - ref[:3, 3]) @ ref[:3, :3]


def deskewed_points(sequence_path: str | os.PathLike, frame: int) -> np.ndarray:
    """(N,3) float64: frame ``frame``'s points motion-compensated into the sensor frame at its
    sweep's start (a static sensor's points come back unchanged, as float64)."""
    with h5py.File(sequence_path, "r") as f:
        T0 = f["frames/world_from_sensor"][frame]
    pw = points_in_world(sequence_path, frame)
    return (pw - T0[:3, 3]) @ T0[:3, :3]
