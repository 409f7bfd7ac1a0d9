"""Scan patterns: which rays a sensor fires, when, and where they point, in the SENSOR frame.

A pattern answers one question for the simulator: for a time slice ``[t_start, t_end)`` of a
frame (seconds since the frame's start), the rays fired in it, each with its firing time,
direction and origin in the sensor frame (x forward, y left, z up; metres, unit directions),
laser and ring (``simlidar.sensor.rays.SweepRays``). Posing the rays in the world is the
platform's job (``simlidar.platform``), turning hits into returns the return model's
(``simlidar.sensor.returns.apply_returns``).

The sensor file's ``pattern`` section picks the kind (``PATTERNS``, by its ``type``):

- ``rotating`` (every spinning preset; the default): ``RotatingPattern``, whose rays all come
  from ``simlidar.sensor.rays.sweep_rays`` (the one implementation of the rotating ray grid);
- ``risley`` (``simlidar.sensor.risley``): a non-repeating Risley-prism rosette; frame f
  continues the pattern where frame f - 1 stopped;
- ``raster`` (``simlidar.sensor.raster``): a two-axis MEMS raster, the same every frame.

A pattern has ``kind``, ``angular_grid`` (True only for the rotating (column, laser) grid the
angular body caster inverts; otherwise people go through the any-ray caster), ``repeats`` (the
same rays every frame: the static scene is then cast once per sequence), ``frame_period_s``,
``rays_per_frame``, ``rays`` and ``frame_rays``. A new kind is a class with those members and
a ``(sensor, frame_index)`` constructor, registered in ``PATTERNS`` and given a section in
``simlidar.sensor.schema``.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from simlidar.sensor.model import Sensor
from simlidar.sensor.rays import SweepRays, sweep_rays


class ScanPattern(Protocol):
    """What the simulator needs of a scan pattern (sensor frame, seconds since the frame start)."""

    kind: str
    angular_grid: bool  # the rays are the rotating (column, laser) grid
    repeats: bool  # every frame fires the same rays
    frame_period_s: float  # one frame (a sweep, a rosette period), s

    def rays(self, t_start_s: float = 0.0, t_end_s: float | None = None) -> SweepRays:
        """Every ray fired in ``[t_start_s, t_end_s)`` of a frame (default: the whole frame)."""

    def frame_rays(self) -> SweepRays:
        """Every ray of one frame, in firing order of its columns."""


class RotatingPattern:
    """A rotating multi-beam LiDAR: columns of ``sensor.num_beams`` rays, ``sensor.columns`` per
    revolution at ``sensor.rate_hz``; column c starts at c / (rate x columns) s and laser l of it
    fires ``firing_offset_s[l]`` later (``simlidar.sensor.rays.sweep_rays``)."""

    kind = "rotating"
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


def _kinds() -> dict[str, type]:
    from simlidar.sensor.raster import RasterPattern
    from simlidar.sensor.risley import RisleyPattern

    return {"rotating": RotatingPattern, "risley": RisleyPattern, "raster": RasterPattern}


PATTERNS: dict[str, type] = {}  # type -> class(sensor, frame_index); filled on first use (the kinds import this module)


def make_pattern(sensor: Sensor, frame_index: int = 0) -> ScanPattern:
    """The scan pattern of ``sensor`` (its ``pattern`` section's type) at frame ``frame_index``
    of a sequence (a non-repeating pattern continues from frame to frame)."""
    if not PATTERNS:
        PATTERNS.update(_kinds())
    return PATTERNS[sensor.pattern_type](sensor, frame_index)
