"""simlidar: synthetic rotating-LiDAR scans of SMPL-format bodies for long-range motion capture."""

__version__ = "0.1.0"
