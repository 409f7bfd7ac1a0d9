"""The rotating multi-beam pattern of every spinning preset (``pattern: {type: rotating}``, the
default): columns of every laser, ``columns`` per revolution at ``rate_hz``."""

from __future__ import annotations

from typing import Literal

import numpy as np

from simlidar.schema import Schema
from simlidar.sensor.model import Sensor
from simlidar.sensor.patterns import PATTERNS
from simlidar.sensor.rays import SweepRays, sweep_rays


class RotatingSection(Schema):
    """No parameters of its own: the beam table and timing are the sensor file's."""

    type: Literal["rotating"]

    def shots_per_frame(self, rate_hz: float) -> None:
        return None  # its columns are the sensor file's own


@PATTERNS.register
class RotatingPattern:
    """A rotating multi-beam LiDAR: columns of ``sensor.num_beams`` rays, ``sensor.columns`` per
    revolution at ``sensor.rate_hz``; column c starts at c / (rate x columns) s and laser l of it
    fires ``firing_offset_s[l]`` later (``simlidar.sensor.rays.sweep_rays``)."""

    type = "rotating"
    Section = RotatingSection
    angular_grid = True  # the rays form the regular (column, laser) grid the angular body caster inverts
    repeats = True

    def __init__(self, sensor: Sensor, frame_index: int = 0):
        self.sensor = sensor

    @property
    def frame_period_s(self) -> float:
        return self.sensor.sweep_period_s

    @property
    def rays_per_frame(self) -> int:
        return self.sensor.columns * self.sensor.num_beams

    def columns_in(self, t_start_s: float = 0.0, t_end_s: float | None = None) -> np.ndarray:
        """(C,) int64: the columns whose start time c x column_period lies in [t_start_s, t_end_s)."""
        t_end_s = self.frame_period_s if t_end_s is None else t_end_s
        start = np.arange(self.sensor.columns, dtype=np.int64) * self.sensor.column_period_s
        return np.flatnonzero((start >= t_start_s) & (start < t_end_s)).astype(np.int64)

    def rays(self, t_start_s: float = 0.0, t_end_s: float | None = None) -> SweepRays:
        """The rays of the columns starting in [t_start_s, t_end_s) (a whole column is one slice:
        its lasers fire within one column period)."""
        if t_start_s <= 0.0 and (t_end_s is None or t_end_s >= self.frame_period_s):
            return sweep_rays(self.sensor)
        return sweep_rays(self.sensor, self.columns_in(t_start_s, t_end_s))

    def frame_rays(self) -> SweepRays:
        return sweep_rays(self.sensor)
