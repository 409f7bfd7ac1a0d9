"""The LiDAR sensor: the device (beam table, timing, origin offsets: ``Sensor``), its return model
(ranges, noise, drop, intensity, waveform: ``ReturnModel``), its beam (``BeamModel``) and its scan
pattern (``simlidar.sensor.patterns``), built from the one sensor-file schema (``load_sensor``).

Frames and units: sensor frame x forward, y left, z up; azimuth 0 on +x, counter-clockwise positive;
elevation positive up; metres, seconds, radians in code (degrees in YAML). See docs/SENSORS.md.
"""

from simlidar.sensor.config import list_presets, load_sensor, sensor_to_yaml, with_overrides
from simlidar.sensor.beams import BeamModel
from simlidar.sensor.model import Firing, ReturnModel, Sensor, world_from_sensor
from simlidar.sensor.rays import SweepRays, sweep_rays
from simlidar.sensor.returns import Returns, apply_returns

__all__ = [
    "BeamModel",
    "Firing",
    "ReturnModel",
    "Returns",
    "Sensor",
    "SweepRays",
    "apply_returns",
    "list_presets",
    "load_sensor",
    "sensor_to_yaml",
    "sweep_rays",
    "with_overrides",
    "world_from_sensor",
]
