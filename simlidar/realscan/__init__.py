"""Real LiDAR scans with annotated people: readers for KITTI's object layout, point files with a
box file, nuScenes keyframes with mmdetection3d's info pickle and ROS 2 recordings
(``read_frames``), and each annotated person as a crop (``crop_people``). docs/REALSCANS.md.

Frames and units: the sensor frame (x forward, y left, z up), metres, radians.
"""

from simlidar.realscan.boxes import Box3D, read_box_file
from simlidar.realscan.crop import PersonCrop, assign_rings, crop_people, fit_ground
from simlidar.realscan.frame import RealFrame
from simlidar.realscan.readers import read_frames

__all__ = ["Box3D", "PersonCrop", "RealFrame", "assign_rings", "crop_people", "fit_ground", "read_box_file", "read_frames"]
