"""A third kind of scan pattern: the raster of a two-axis MEMS LiDAR.

One laser; a resonant fast mirror swings the beam across the horizontal field of view H
sinusoidally and a slow mirror walks it linearly down the vertical field of view V once per
frame. Both directions of the fast swing are used, so a frame of ``lines`` lines is
``lines / 2`` resonant periods (mirror frequency f = lines x rate_hz / 2). Shot k of a frame
fires at t = k / shot_rate_hz (seconds since the frame start, 0 <= t < 1 / rate_hz) toward

    azimuth   = -(H / 2) cos(2 pi f t)                (sweeps -H/2 -> +H/2 -> -H/2 ...)
    elevation = V / 2 - V (t x rate_hz)               (top to bottom over the frame)

in the sensor frame (x forward, y left, z up), the direction (cos el cos az, cos el sin az,
sin el). The shots bunch at the edges of each line, where the mirror turns, as a real resonant
scanner's do. The pattern is the same every frame. ``mems-raster``
(``simlidar/sensor/presets/mems-raster.yaml``) is designed, not calibrated.
"""

from __future__ import annotations

from typing import Annotated, Literal

import numpy as np
from pydantic import Field

from simlidar.schema import Schema
from simlidar.sensor.model import Sensor
from simlidar.sensor.patterns import PATTERNS, OneLaser
from simlidar.sensor.rays import SweepRays


class RasterSection(OneLaser, Schema):
    """A two-axis MEMS raster: a resonant mirror sweeps the beam across
    ``fov_deg[0]`` sinusoidally, line after line, while a slow mirror steps it down ``fov_deg[1]``;
    one laser, ``lines`` lines per frame (``columns`` = shots per frame)."""

    type: Literal["raster"]
    fov_deg: list[Annotated[float, Field(gt=0.0, le=180.0)]] = Field(min_length=2, max_length=2,
                                                                     description="[horizontal, vertical] field of view, deg")
    lines: int = Field(ge=2, le=10_000, description="scan lines per frame (two per resonant period: both directions)")
    shot_rate_hz: float = Field(gt=0.0, le=10_000_000.0, description="laser shots per second")


@PATTERNS.register
class RasterPattern:
    """The raster of ``sensor``'s ``pattern: {type: raster, fov_deg, lines, shot_rate_hz}``."""

    type = "raster"
    Section = RasterSection
    angular_grid = False  # no rotating (column, laser) grid: bodies go through the any-ray caster
    repeats = True

    def __init__(self, sensor: Sensor, frame_index: int = 0):
        p = sensor.pattern.section
        self.sensor = sensor
        self.fov_rad = tuple(float(np.radians(v)) for v in p.fov_deg)
        self.lines = int(p.lines)
        self.shot_rate_hz = float(p.shot_rate_hz)

    @property
    def frame_period_s(self) -> float:
        return 1.0 / self.sensor.rate_hz

    @property
    def rays_per_frame(self) -> int:
        return int(self.sensor.columns)

    @property
    def mirror_hz(self) -> float:
        """The resonant mirror's frequency: two lines per period."""
        return 0.5 * self.lines * self.sensor.rate_hz

    def angles_at(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(azimuth, elevation) rad of shots at ``t`` s since the frame start."""
        h, v = self.fov_rad
        az = -0.5 * h * np.cos(2.0 * np.pi * self.mirror_hz * t)
        el = 0.5 * v - v * (t * self.sensor.rate_hz)
        return az, el

    def rays(self, t_start_s: float = 0.0, t_end_s: float | None = None) -> SweepRays:
        """The shots fired in [t_start_s, t_end_s) of the frame; a shot is a one-ray column."""
        shot = np.arange(self.rays_per_frame, dtype=np.int64)
        time = shot / self.shot_rate_hz
        t_end_s = self.frame_period_s if t_end_s is None else t_end_s
        keep = (time >= t_start_s) & (time < t_end_s)
        shot, time = shot[keep], time[keep]
        az, el = self.angles_at(time)
        dirs = np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)], axis=1)
        return SweepRays(origins=np.zeros((len(shot), 3)), directions=dirs, time_s=time, column=shot.astype(np.int32),
                         laser=np.zeros(len(shot), np.int16), ring=np.zeros(len(shot), np.int16), azimuth_rad=az)

    def frame_rays(self) -> SweepRays:
        return self.rays()
