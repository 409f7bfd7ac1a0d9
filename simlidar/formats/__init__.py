"""Files simlidar writes and reads: point files, sequence HDF5, LiDARCap export, ROS 2 export.

``points_in_world(sequence_path, frame)`` maps a frame's points into the world exactly, each at
its own firing instant, ``deskewed_points`` into the sensor frame at the sweep's start
(``simlidar.formats.world``); the point schema is ``simlidar.point_fields.POINT_FIELDS``.
"""

from __future__ import annotations


def points_in_world(sequence_path, frame: int):
    """(N,3) float64 world coordinates of frame ``frame``'s points (``simlidar.formats.world``)."""
    from simlidar.formats.world import points_in_world as _points_in_world

    return _points_in_world(sequence_path, frame)


def deskewed_points(sequence_path, frame: int):
    """(N,3) float64: the frame's points in the sensor frame at its sweep's start (``simlidar.formats.world``)."""
    from simlidar.formats.world import deskewed_points as _deskewed_points

    return _deskewed_points(sequence_path, frame)
