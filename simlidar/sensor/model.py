"""The rotating-LiDAR description (``Sensor``) and the mount pose (world from sensor).

Code units: metres, seconds, radians. Sensor frame: x forward, y left, z up; azimuth 0 on +x,
counter-clockwise positive; elevation positive up. Per-beam arrays are in firing (laser) order.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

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
class Firing:
    """The scan pattern of a sensor (``Sensor.pattern``): its kind and when and where each shot
    fires. ``section``: the sensor file's ``pattern`` section, typed (its kind's ``Section`` of
    ``simlidar.sensor.patterns.PATTERNS``, YAML units: ``type`` and the kind's own keys;
    ``{type: rotating}`` by default); frames at ``rate_hz`` of ``columns`` firing groups each (a
    rotating sensor's columns per revolution, a one-laser scanner's shots per frame). The
    rotating grid's own: ``start_azimuth_rad``, the encoder azimuth at t = 0 (column 0), turning
    clockwise seen from above for ``direction == "cw"``, and ``firing_offset_s[l]``, the time of
    laser l's firing after the start of its column (every offset below ``column_period_s``).
    ``simlidar.sensor.patterns.make_pattern`` builds the kind's rays from it."""

    section: Any
    columns: int
    rate_hz: float
    direction: str
    start_azimuth_rad: float
    firing_offset_s: np.ndarray

    @property
    def type(self) -> str:
        return str(self.section.type)

    @property
    def column_period_s(self) -> float:
        """Time between two columns (firings) = 1 / (rate x columns), seconds."""
        return 1.0 / (self.rate_hz * self.columns)

    @property
    def sweep_period_s(self) -> float:
        return 1.0 / self.rate_hz


FIRING_FIELDS = tuple(f.name for f in dataclasses.fields(Firing) if f.name != "section")


@dataclass(frozen=True, eq=False)
class Sensor:
    """A LiDAR: the device — its beam table (per-laser elevation and azimuth offset, an Ouster
    beam origin's offset ``beam_origin_offset_m`` from the axis), its return model
    (``return_model``: noise, drop, intensity) and its beam model (``beam``, a
    ``simlidar.sensor.beams`` kind) — and its scan pattern (``pattern``, a ``Firing``: the kind,
    columns, rate, direction, start azimuth and firing offsets; the properties of the same names
    read it). Build one with ``load_sensor``; change it with ``simlidar.sensor.with_overrides``.

    Per-beam arrays (length L = number of lasers) are indexed by laser id = firing order.
    """

    name: str
    elevation_rad: np.ndarray
    azimuth_offset_rad: np.ndarray
    beam_origin_offset_m: float
    return_model: ReturnModel
    source: str
    beam: BeamModel  # a simlidar.sensor.beams kind (thin, edge, subrays, ...)
    pattern: Firing

    @property
    def columns(self) -> int:
        """The pattern's firing groups per frame (columns per revolution; a one-laser scanner's shots)."""
        return self.pattern.columns

    @property
    def rate_hz(self) -> float:
        """The pattern's frames (revolutions) per second."""
        return self.pattern.rate_hz

    @property
    def direction(self) -> str:
        return self.pattern.direction

    @property
    def start_azimuth_rad(self) -> float:
        return self.pattern.start_azimuth_rad

    @property
    def firing_offset_s(self) -> np.ndarray:
        return self.pattern.firing_offset_s

    @property
    def pattern_type(self) -> str:
        return self.pattern.type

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
        return self.pattern.column_period_s

    @property
    def sweep_period_s(self) -> float:
        return self.pattern.sweep_period_s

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
