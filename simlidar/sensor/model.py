"""The rotating-LiDAR description (``Sensor``) and the mount pose (world from sensor).

Code units: metres, seconds, radians. Sensor frame: x forward, y left, z up; azimuth 0 on +x,
counter-clockwise positive; elevation positive up. Per-beam arrays are in firing (laser) order.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from simlidar.sensor.beams import BeamModel

Mount = tuple[float, float, float, float, float, float]
SUBRAY_COUNTS = (1, 7, 19, 37, 61)  # 1 + 3 K (K + 1): the footprint's centre and K rings of 6k sub-rays
RETURN_MODES = ("strongest", "last", "dual", "dual_strongest")  # simlidar.sensor.waveform
# what a point's intensity reports (simlidar.sensor.returns.reported_intensity): the driver's calibrated,
# range-compensated reflectivity; its raw signal (photon counts, falling with range); the model's raw energy
INTENSITY_CHANNELS = ("reflectivity", "signal", "energy")


@dataclass(frozen=True)
class ReturnModel:
    """What the receiver makes of a pulse (``simlidar.sensor.returns``, ``simlidar.sensor.waveform``):
    returns between ``min_range_m`` and ``max_range_m``; range noise sigma = a + b x range
    (``noise_sigma_a_m``, ``noise_sigma_b``); random drop ``drop_prob``; returns weaker than
    ``weak_drop_intensity`` dropped with a soft edge ``weak_drop_softness``; intensity falling
    off as (``intensity_ref_range_m`` / range) ^ ``intensity_falloff_exp``; returns closer than
    ``range_resolution_m`` merge into one, and ``mode`` ("strongest", "last", "dual",
    "dual_strongest": ``RETURN_MODES``) picks what is reported. The weak drop and the return
    selection act on the raw energy; a point's intensity reports ``intensity_channel``
    (``INTENSITY_CHANNELS``) in units of ``intensity_scale`` (reported per unit reflectivity or
    energy; a reflectivity channel through its response ``intensity_gamma``; ``simlidar.sensor.returns.reported_intensity``). Their one default is the sensor
    file's (``simlidar.sensor.schema``): build one with ``load_sensor``."""

    min_range_m: float
    max_range_m: float
    intensity_channel: str
    intensity_scale: float
    noise_sigma_a_m: float
    noise_sigma_b: float
    drop_prob: float
    weak_drop_intensity: float
    weak_drop_softness: float
    intensity_ref_range_m: float
    intensity_falloff_exp: float
    intensity_gamma: float
    mode: str
    range_resolution_m: float


@dataclass(frozen=True, eq=False)
class Sensor:
    """A LiDAR device: its beam table and timing, with its return model (``return_model``), its
    beam (``beam``) and its scan pattern (``pattern``: the sensor file's ``pattern`` section, YAML
    units; None: a spinning multi-beam sensor; another ``simlidar.sensor.patterns`` kind is a
    one-laser scanner whose ``columns`` are its shots per frame). Build one with ``load_sensor``;
    change it with ``simlidar.sensor.with_overrides``.

    Per-beam arrays (length L = number of lasers) are indexed by laser id = firing order.
    ``firing_offset_s[l]`` is the time of laser l's firing after the start of its column;
    every offset is below ``column_period_s``. ``start_azimuth_rad`` is the encoder azimuth at
    t = 0 (column 0); the encoder turns clockwise seen from above for ``direction == "cw"``;
    ``beam_origin_offset_m`` is an Ouster beam origin's offset from the axis.
    """

    name: str
    elevation_rad: np.ndarray
    azimuth_offset_rad: np.ndarray
    beam_origin_offset_m: float
    columns: int
    rate_hz: float
    direction: str
    firing_offset_s: np.ndarray
    return_model: ReturnModel
    source: str
    beam: BeamModel  # a simlidar.sensor.beams kind (thin, edge, subrays, ...)
    start_azimuth_rad: float
    pattern: dict | None = None

    @property
    def pattern_type(self) -> str:
        return "rotating" if self.pattern is None else str(self.pattern["type"])

    @property
    def num_beams(self) -> int:
        return int(self.elevation_rad.shape[0])

    @property
    def ring(self) -> np.ndarray:
        """(L,) int: rank of each laser by elevation, 0 = lowest beam (ties broken by laser id)."""
        order = np.argsort(self.elevation_rad, kind="stable")
        ring = np.empty(self.num_beams, dtype=np.int64)
        ring[order] = np.arange(self.num_beams)
        return ring

    @property
    def vertical_fov_deg(self) -> float:
        return float(np.degrees(self.elevation_rad.max() - self.elevation_rad.min()))

    @property
    def points_per_second(self) -> float:
        """Rays fired per second (single return): beams x columns x rate."""
        return float(self.num_beams * self.columns * self.rate_hz)

    @property
    def column_period_s(self) -> float:
        """Time between two columns (firings) = 1 / (rate x columns), seconds."""
        return 1.0 / (self.rate_hz * self.columns)

    @property
    def sweep_period_s(self) -> float:
        return 1.0 / self.rate_hz

    def noiseless(self) -> Sensor:
        """The same sensor with range noise, random drop and weak-return drop switched off."""
        quiet = dataclasses.replace(self.return_model, noise_sigma_a_m=0.0, noise_sigma_b=0.0, drop_prob=0.0,
                                    weak_drop_intensity=0.0)
        return dataclasses.replace(self, return_model=quiet)


def world_from_sensor(mount: Mount | np.ndarray) -> np.ndarray:
    """(4,4) float64 pose of the sensor in the world from (x, y, z [m], roll, pitch, yaw [rad]).

    R = Rz(yaw) @ Ry(pitch) @ Rx(roll) (right-handed; positive pitch tilts the sensor's +x axis down),
    translation = (x, y, z). ``p_world = T[:3,:3] @ p_sensor + T[:3,3]``.
    """
    x, y, z, roll, pitch, yaw = (float(v) for v in np.asarray(mount, dtype=np.float64).reshape(6))
    cr, sr, cp, sp, cy, sy = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch), np.cos(yaw), np.sin(yaw)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    t = np.eye(4)
    t[:3, :3] = rz @ ry @ rx
    t[:3, 3] = (x, y, z)
    return t
