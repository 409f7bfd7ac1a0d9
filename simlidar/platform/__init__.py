"""Platforms: what carries the sensor, as its world pose at any time (``Platform.world_from_sensor``).

    static      {type: static}                                       the scene's mount (default)
    linear      {type: linear, speed_mps, heading_deg, yaw_rate_deg_s} driving from the mount
    trajectory  {type: trajectory, file}                             a CSV of t, x, y, z, roll, pitch, yaw
    attached    {type: attached, joint, person, offset_m}            rides on a person's joint (head-mounted)

``make_platform(section, mount)`` builds one from a validated config section (YAML units: degrees), ``from_record``
rebuilds one from what a sequence file stores. Each kind is one module: a ``Platform`` subclass
with its ``type``, config ``Section``, ``world_from_sensor``, ``record``, ``build`` and
``from_record``, added to ``PLATFORMS`` (a ``simlidar.registry`` registry) by
``@PLATFORMS.register``; the generation schema validates a sensor entry's ``platform`` by it.
"""

from __future__ import annotations

import numpy as np

from simlidar.platform.attached import AttachedPlatform
from simlidar.platform.base import PLATFORMS, Platform, PlatformSection, points_at_firing, pose_matrices, rotate_vectors, transform_points
from simlidar.platform.linear import LinearPlatform
from simlidar.platform.static import StaticPlatform
from simlidar.platform.trajectory import TrajectoryPlatform, read_trajectory

__all__ = ["PLATFORMS", "AttachedPlatform", "LinearPlatform", "Platform", "PlatformSection", "StaticPlatform", "TrajectoryPlatform", "from_record", "make_platform",
           "points_at_firing", "pose_matrices", "read_trajectory", "rotate_vectors", "transform_points"]


def make_platform(section: PlatformSection | None, mount: np.ndarray, people: list | None = None,
                  span_s: tuple[float, float] = (0.0, 1.0)) -> Platform:
    """The platform of a validated config ``section`` (a kind's ``Section``, e.g. a generation
    sensor entry's ``platform``, or ``PLATFORMS.parse(mapping, source)`` at another edge; None:
    static on the mount) starting from ``mount`` (4,4), the scene's world-from-sensor
    (``Platform.build``; ``people``: the sequence's ``simlidar.simulate.people.Person``,
    ``span_s``: the times it covers)."""
    if section is None:
        return StaticPlatform(mount)
    return PLATFORMS[section.type].build(section, mount, people, span_s)


def from_record(record: dict) -> Platform:
    """Rebuild the platform a sequence file stored (``Platform.record()``)."""
    return PLATFORMS[record["type"]].from_record(record)
