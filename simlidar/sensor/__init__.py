"""Rotating-LiDAR sensor model: real beam tables (presets), timing, rays, noise, intensity, ray drop.

Frames and units: sensor frame x forward, y left, z up; azimuth 0 on +x, counter-clockwise positive;
elevation positive up; metres, seconds, radians in code (degrees in YAML). See docs/SENSORS.md.
"""

from simlidar.sensor.config import list_presets, load_sensor, sensor_to_yaml
from simlidar.sensor.model import Sensor, world_from_sensor
from simlidar.sensor.rays import SweepRays, sweep_rays
from simlidar.sensor.returns import Returns, apply_returns

__all__ = [
    "Returns",
    "Sensor",
    "SweepRays",
    "apply_returns",
    "list_presets",
    "load_sensor",
    "sensor_to_yaml",
    "sweep_rays",
    "world_from_sensor",
]
