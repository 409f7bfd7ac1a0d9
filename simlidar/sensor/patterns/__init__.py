"""Scan patterns: which rays a sensor fires, when, and where they point, in the SENSOR frame.

A pattern answers one question for the simulator: for a time slice ``[t_start, t_end)`` of a
frame (seconds since the frame's start), the rays fired in it, each with its firing time,
direction and origin in the sensor frame (x forward, y left, z up; metres, unit directions),
laser and ring (``simlidar.sensor.rays.SweepRays``). Posing the rays in the world is the
platform's job (``simlidar.platform``), turning hits into returns the return model's
(``simlidar.sensor.returns.apply_returns``).

The sensor file's ``pattern`` section picks the kind (``PATTERNS``, a ``simlidar.registry``
registry, by its ``type``), one module each:

- ``rotating`` (``rotating.py``; every spinning preset, the default): ``RotatingPattern``, whose
  rays all come from ``simlidar.sensor.rays.sweep_rays`` (the one implementation of the rotating
  ray grid);
- ``risley`` (``risley.py``): a non-repeating Risley-prism rosette; frame f continues the pattern
  where frame f - 1 stopped;
- ``raster`` (``raster.py``): a two-axis MEMS raster, the same every frame.

A kind is a class with ``type`` and ``Section`` (its schema, validated with the sensor file),
``angular_grid`` (True only for the rotating (column, laser) grid the angular body caster
inverts; otherwise people go through the any-ray caster), ``repeats`` (the same rays every frame:
the static scene is then cast once per sequence), ``frame_period_s``, ``rays_per_frame``,
``rays`` and ``frame_rays``, built as ``cls(sensor, frame_index)``; ``@PATTERNS.register`` adds
it. The section is recorded in every file's ``sensor`` attribute; it says what the pattern asks of
the rest of the sensor file through ``shots_per_frame(rate_hz)``: None (the rotating pattern: the
file's columns and beam table are its own), or, mixing in ``OneLaser``, the shots a frame fires,
which the file's ``columns`` must equal, with one laser and a thin ray.
"""

from __future__ import annotations

from typing import Protocol

from simlidar.registry import Registry
from simlidar.sensor.model import Sensor
from simlidar.sensor.rays import SweepRays


class ScanPattern(Protocol):
    """What the simulator needs of a scan pattern (sensor frame, seconds since the frame start)."""

    type: str
    angular_grid: bool  # the rays are the rotating (column, laser) grid
    repeats: bool  # every frame fires the same rays
    frame_period_s: float  # one frame (a sweep, a rosette period), s

    def rays(self, t_start_s: float = 0.0, t_end_s: float | None = None) -> SweepRays:
        """Every ray fired in ``[t_start_s, t_end_s)`` of a frame (default: the whole frame)."""

    def frame_rays(self) -> SweepRays:
        """Every ray of one frame, in firing order of its columns."""


PATTERNS: Registry[ScanPattern] = Registry("scan pattern")


class OneLaser:
    """The rule a one-laser pattern's section puts on its sensor file: ``shot_rate_hz`` shots per
    second make ``shots_per_frame`` columns (mixed into the section: it adds no field). A section
    without the mixin (the rotating pattern) has ``shots_per_frame`` None: its columns are its own;
    the sensor file (``simlidar.sensor.schema.SensorFile``) then asks one laser and a beam model
    that any pattern can drive."""

    def shots_per_frame(self, rate_hz: float) -> float:
        return self.shot_rate_hz / rate_hz


def make_pattern(sensor: Sensor, frame_index: int = 0) -> ScanPattern:
    """The scan pattern of ``sensor`` (its ``pattern`` section's type) at frame ``frame_index``
    of a sequence (a non-repeating pattern continues from frame to frame)."""
    return PATTERNS[sensor.pattern_type](sensor, frame_index)


from simlidar.sensor.patterns import raster, risley, rotating  # noqa: E402  (the built-in kinds register themselves)
from simlidar.sensor.patterns.rotating import RotatingPattern  # noqa: E402

__all__ = ["PATTERNS", "RotatingPattern", "ScanPattern", "make_pattern", "raster", "risley", "rotating"]
