"""Platforms: what carries the sensor, as its world pose at any time (``Platform.world_from_sensor``).

    static      {type: static}                                       the scene's mount (default)
    linear      {type: linear, speed_mps, heading_deg, yaw_rate_deg_s} driving from the mount
    trajectory  {type: trajectory, file}                             a CSV of t, x, y, z, roll, pitch, yaw
    attached    {type: attached, joint, person, offset_m}            rides on a person's joint (head-mounted)

``make_platform(spec, mount)`` builds one from a config entry (YAML units: degrees), ``from_record``
rebuilds one from what a sequence file stores. A new platform is a ``Platform`` subclass with
``world_from_sensor`` and ``record``, added to both functions (docs/ARCHITECTURE.md).
"""

from __future__ import annotations

import numpy as np

from simlidar.platform.attached import AttachedPlatform
from simlidar.platform.base import Platform, pose_matrices, rotate_vectors, transform_points
from simlidar.platform.linear import LinearPlatform
from simlidar.platform.static import StaticPlatform
from simlidar.platform.trajectory import TrajectoryPlatform, read_trajectory

__all__ = ["AttachedPlatform", "LinearPlatform", "Platform", "StaticPlatform", "TrajectoryPlatform", "from_record", "make_platform",
           "pose_matrices", "read_trajectory", "rotate_vectors", "transform_points"]


def make_platform(spec: dict | None, mount: np.ndarray, people: list | None = None,
                  span_s: tuple[float, float] = (0.0, 1.0)) -> Platform:
    """The platform of a config entry ``spec`` (None or {type: static} = the mount) starting from
    ``mount`` (4,4), the scene's world-from-sensor. ``attached`` rides on ``people[person - 1]``
    (a ``simlidar.simulate.people.Person``) and samples its path over ``span_s`` for the file."""
    spec = dict(spec or {"type": "static"})
    kind = spec.get("type", "static")
    if kind == "static":
        return StaticPlatform(mount)
    if kind == "linear":
        h = spec.get("heading_deg")
        return LinearPlatform(mount, float(spec["speed_mps"]), None if h is None else np.radians(float(h)),
                              np.radians(float(spec.get("yaw_rate_deg_s", 0.0))))
    if kind == "trajectory":
        return TrajectoryPlatform.from_file(spec["file"])
    if kind == "attached":
        from simlidar.body import SMPL_JOINT_NAMES

        person = people[int(spec.get("person", 1)) - 1]
        j = SMPL_JOINT_NAMES.index(spec.get("joint", "head"))

        def joint_frames(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            rot, pos = person.joint_frames(t)
            return rot[:, j], pos[:, j]

        return AttachedPlatform(joint_frames, SMPL_JOINT_NAMES[j], int(spec.get("person", 1)),
                                spec.get("offset_m", (0.0, 0.25, 0.05)), span_s,
                                breakpoints_fps=float(getattr(person.motion, "fps", 0.0)) or None)
    raise ValueError(f"unknown platform type {kind!r}")


def from_record(record: dict) -> Platform:
    """Rebuild the platform a sequence file stored (``Platform.record()``)."""
    kind = record["type"]
    if kind == "static":
        return StaticPlatform(np.asarray(record["world_from_sensor"]))
    if kind == "linear":
        return LinearPlatform(np.asarray(record["start_world_from_sensor"]), record["speed_mps"],
                              np.radians(record["heading_deg"]), np.radians(record["yaw_rate_deg_s"]))
    if kind in ("trajectory", "attached"):  # attached: its path as sampled when the file was written
        return TrajectoryPlatform(np.asarray(record["samples"]), record.get("file", f"attached to {record.get('joint', '')}"))
    raise ValueError(f"unknown platform type {kind!r}")
