"""Files simlidar writes and reads: point files, sequence HDF5, LiDARCap export, ROS 2 export.

``points_in_world(sequence_path, frame)`` maps a frame's points into the world exactly, each at
its own firing instant (``simlidar.formats.world``); the point schema is ``point_fields.POINT_FIELDS``.
"""

from __future__ import annotations


def points_in_world(sequence_path, frame: int):
    """(N,3) float64 world coordinates of frame ``frame``'s points (``simlidar.formats.world``)."""
    from simlidar.formats.world import points_in_world as _points_in_world

    return _points_in_world(sequence_path, frame)
