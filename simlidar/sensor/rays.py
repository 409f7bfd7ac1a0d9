"""The rays of one revolution, in the sensor frame, with time, column, laser and ring per ray."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from simlidar.sensor.model import Sensor


@dataclass(frozen=True, eq=False)
class SweepRays:
    """One revolution (or some of its columns) in the SENSOR frame; index = column_position * L + laser.

    ``time_s`` = column * column_period + firing_offset[laser], in [0, 1/rate), seconds from the
    start of the sweep. ``azimuth_rad`` is the encoder azimuth at the firing instant plus the beam's
    azimuth offset, wrapped to [-pi, pi) (0 on +x, counter-clockwise positive).
    """

    origins: np.ndarray      # (N,3) float64 beam origin (Ouster beam-origin offset included), m
    directions: np.ndarray   # (N,3) float64 unit vectors
    time_s: np.ndarray       # (N,) float64
    column: np.ndarray       # (N,) int32
    laser: np.ndarray        # (N,) int16 laser id (firing order)
    ring: np.ndarray         # (N,) int16 elevation rank, 0 = lowest beam
    azimuth_rad: np.ndarray  # (N,) float64

    def __len__(self) -> int:
        return int(self.time_s.shape[0])

    @cached_property
    def direction_angles(self) -> tuple[np.ndarray, np.ndarray]:
        """(azimuth, elevation) (N,) of each ray's direction, rad (computed once per ray table)."""
        d = self.directions
        return np.arctan2(d[:, 1], d[:, 0]), np.arcsin(np.clip(d[:, 2] / np.linalg.norm(d, axis=1), -1.0, 1.0))

    @cached_property
    def origin_offset_m(self) -> np.ndarray:
        """(N,) each ray's origin's distance from the sensor's origin, m."""
        return np.linalg.norm(self.origins, axis=1)


def encoder_azimuth(sensor: Sensor, time_s: np.ndarray) -> np.ndarray:
    """Encoder azimuth (rad, ccw +, unwrapped) at time ``time_s`` after the sweep start."""
    sign = -1.0 if sensor.direction == "cw" else 1.0
    return sensor.start_azimuth_rad + sign * 2.0 * np.pi * sensor.rate_hz * np.asarray(time_s, dtype=np.float64)


@dataclass(frozen=True, eq=False)
class RotatingGrid:
    """A rotating sweep's rays as the regular grid a caster inverts (sensor frame, radians,
    metres): ray (column c, laser l), index c * L + l, has elevation ``elevation_rad[l]`` and
    azimuth ``azimuth0_rad[l] + step * c`` (mod 2 pi); its origin lies ``origin_offset_m`` from the axis along
    the encoder azimuth (Ouster's beam origin), which is the ray's azimuth minus
    ``azimuth_offset_rad[l]``. What the ray casters know of a rotating sensor (``rotating_grid``)."""

    elevation_rad: np.ndarray
    azimuth_offset_rad: np.ndarray
    origin_offset_m: float
    columns: int
    azimuth0_rad: np.ndarray  # (L,) each laser's azimuth in column 0
    step: float

    @property
    def num_beams(self) -> int:
        return int(self.elevation_rad.shape[0])


def rotating_grid(sensor: Sensor) -> RotatingGrid:
    """The ``RotatingGrid`` of a rotating sensor's sweep (``ray_grid``'s closed form)."""
    k, step = ray_grid(sensor)
    return RotatingGrid(np.asarray(sensor.elevation_rad, np.float64), np.asarray(sensor.azimuth_offset_rad, np.float64),
                        float(sensor.beam_origin_offset_m), int(sensor.columns), k, float(step))


def ray_grid(sensor: Sensor) -> tuple[np.ndarray, float]:
    """The grid of ``sweep_rays`` in closed form, (k (L,), step): ray (c, l) has azimuth
    k[l] + step * c modulo 2 pi (rad, sensor frame), with k[l] = encoder_azimuth(firing_offset[l])
    + azimuth_offset[l] and step = -/+ 2 pi / columns (cw/ccw). The angular body caster inverts it."""
    sign = -1.0 if sensor.direction == "cw" else 1.0
    k = encoder_azimuth(sensor, sensor.firing_offset_s) + sensor.azimuth_offset_rad
    return k.astype(np.float64), sign * 2.0 * np.pi / sensor.columns


def sweep_rays(sensor: Sensor, columns: slice | np.ndarray | None = None) -> SweepRays:
    """Rays of one revolution, or only the given columns (a slice or an array of column indices).

    Ray (c, l): fired at t = c / (rate * columns) + firing_offset[l]; encoder azimuth
    a_e = start_azimuth -/+ 2 pi rate t (cw/ccw); azimuth a = a_e + azimuth_offset[l];
    direction = (cos el cos a, cos el sin a, sin el); origin = n (cos a_e, sin a_e, 0) with
    n = beam_origin_offset_m (Ouster's lidar_origin_to_beam_origin; 0 for Velodyne).
    """
    all_cols = np.arange(sensor.columns, dtype=np.int64)
    if columns is None:
        cols = all_cols
    elif isinstance(columns, slice):
        cols = all_cols[columns]
    else:
        cols = np.asarray(columns, dtype=np.int64).reshape(-1)
        if cols.size and (cols.min() < 0 or cols.max() >= sensor.columns):
            raise IndexError(f"column indices must lie in [0, {sensor.columns}) for sensor '{sensor.name}'")
    n_beams = sensor.num_beams
    time = (cols[:, None] * sensor.column_period_s + sensor.firing_offset_s[None, :]).reshape(-1)
    enc = encoder_azimuth(sensor, time)
    az = enc + np.tile(sensor.azimuth_offset_rad, cols.shape[0])
    el = np.tile(sensor.elevation_rad, cols.shape[0])
    cos_el = np.cos(el)
    directions = np.stack([cos_el * np.cos(az), cos_el * np.sin(az), np.sin(el)], axis=1)
    n = sensor.beam_origin_offset_m
    origins = np.stack([n * np.cos(enc), n * np.sin(enc), np.zeros_like(enc)], axis=1)
    return SweepRays(
        origins=origins,
        directions=directions,
        time_s=time,
        column=np.repeat(cols, n_beams).astype(np.int32),
        laser=np.tile(np.arange(n_beams, dtype=np.int16), cols.shape[0]),
        ring=np.tile(sensor.ring.astype(np.int16), cols.shape[0]),
        azimuth_rad=np.mod(az + np.pi, 2.0 * np.pi) - np.pi,
    )
