"""Files simlidar writes and reads: point files, sequence HDF5, LiDARCap export, ROS 2 export.

``points_in_world(sequence_path, frame)`` maps a frame's points into the world exactly, each at
its own firing instant, ``deskewed_points`` into the sensor frame at the sweep's start
(``simlidar.formats.world``); the point schema is ``simlidar.point_fields.POINT_FIELDS``.
"""

from simlidar.formats.world import deskewed_points, points_in_world

__all__ = ["deskewed_points", "points_in_world"]
