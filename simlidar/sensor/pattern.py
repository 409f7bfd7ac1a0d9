"""Scan patterns: which rays a sensor fires, when, and where they point, in the SENSOR frame.

A pattern answers one question for the simulator: for a time slice ``[t_start, t_end)`` of a
frame (seconds since the frame's start), the rays fired in it, each with its firing time,
direction and origin in the sensor frame (x forward, y left, z up; metres, unit directions),
laser and ring (``simlidar.sensor.rays.SweepRays``). Posing the rays in the world is the
platform's job (``simlidar.platform``), turning hits into returns the return model's
(``simlidar.sensor.returns.apply_returns``).

``RotatingPattern`` is the spinning multi-beam LiDAR of the real per-laser tables. It has no grid
maths of its own: every ray comes from ``simlidar.sensor.rays.sweep_rays`` (the one
implementation of the rotating ray grid), so its rays are that grid's, bit for bit. A new pattern
(``simlidar.sensor.risley``: a Risley-prism rosette; a solid-state raster) is a class with the
same members, registered in ``PATTERNS``; ``angular_grid = False`` tells the simulator its rays
are not the rotating grid, so bodies go through a ray-casting backend.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from simlidar.sensor.model import Sensor
from simlidar.sensor.rays import SweepRays, sweep_rays


class ScanPattern(Protocol):
    """What the simulator needs of a scan pattern (sensor frame, seconds since the frame start)."""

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

    def __init__(self, sensor: Sensor):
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


def _risley(name: str):
    def make(sensor: Sensor | None = None, frame_index: int = 0):
        from simlidar.sensor.risley import RISLEY_DESIGNS, RisleyPattern

        return RisleyPattern(RISLEY_DESIGNS[name], sensor, frame_index)

    return make


# name -> factory(sensor) of a pattern; "rotating" is every preset's own; "risley-mid40" the
# designed rosette (its sensor: simlidar.sensor.risley.risley_sensor)
PATTERNS: dict[str, object] = {"rotating": RotatingPattern, "risley-mid40": _risley("mid40")}


def make_pattern(sensor: Sensor | None, kind: str = "rotating") -> ScanPattern:
    """The scan pattern ``kind`` (a key of ``PATTERNS``); a Risley pattern makes its own sensor when
    ``sensor`` is None."""
    if kind not in PATTERNS:
        from simlidar.errors import fail

        raise fail("--pattern" if sensor is None else f"sensor '{sensor.name}'", "pattern",
                   f"one of {', '.join(sorted(PATTERNS))}, found {kind!r}")
    return PATTERNS[kind](sensor)
