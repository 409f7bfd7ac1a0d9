"""A second kind of scan pattern: the non-repetitive rosette of a Risley-prism LiDAR (Livox
Mid-40 / Avia style), to show that the simulator does not assume a rotating sensor.

Two wedge prisms on the optical axis (the sensor's +x) turn at constant rates w1, w2 (rad/s,
opposite signs) and deflect the beam by d1, d2 (rad). To first order (paraxial, the usual model
of the literature) the deflection adds as two rotating vectors in the plane across the axis:

    D(t) = d1 [cos w1 t, sin w1 t] + d2 [cos w2 t, sin w2 t]           (y left, z up components)
    off-axis angle phi = |D| <= d1 + d2,   direction = (cos phi, sin phi D/|D|)

|D|^2 = d1^2 + d2^2 + 2 d1 d2 cos((w1 - w2) t): every |w1 - w2| / 2 pi seconds the beam sweeps one
petal from the edge of the field of view (d1 + d2) through its centre (|d1 - d2|) and back; the
petals precess by w1 + w2, so the pattern does not repeat and the covered share of the circular
field of view grows with integration time. One laser fires ``shot_rate_hz`` shots per second; a
frame is ``frame_rate_hz``. In the ``SweepRays`` layout a shot is a one-ray "column" (laser 0,
ring 0), so the returns, the writers and the simulator's per-column bookkeeping apply unchanged.

The preset ``risley-mid40`` (``simlidar/sensor/presets/risley-mid40.yaml``) is *designed, not
calibrated*: 100,000 shots/s, a 38.4 deg circular field of view (d1 = d2 = 9.6 deg) and prism
speeds 7294 and -4664 rpm as published for the Livox Mid-40 (Liu et al., "Low-cost retina-like
robotic lidars based on incommensurable scanning", IEEE/ASME Trans. Mechatronics 2021); range
1-260 m and 2 cm range noise from its data sheet. Any other design is a sensor file with a
``pattern: {type: risley, ...}`` section.
"""

from __future__ import annotations

from dataclasses import dataclass

from typing import Annotated, Literal

import numpy as np
from pydantic import Field

from simlidar.schema import Schema
from simlidar.sensor.model import Sensor
from simlidar.sensor.patterns import PATTERNS, OneLaser
from simlidar.sensor.rays import SweepRays


@dataclass(frozen=True)
class RisleyDesign:
    """Two prisms: deflections (deg) and speeds (rpm, signed), one laser at ``shot_rate_hz``,
    frames at ``frame_rate_hz`` (the sensor's ``rate_hz``)."""

    deflection_deg: tuple[float, float]
    prism_rpm: tuple[float, float]
    shot_rate_hz: float
    frame_rate_hz: float

    @classmethod
    def of(cls, sensor: Sensor) -> RisleyDesign:
        """The design in ``sensor``'s ``pattern`` section (type ``risley``)."""
        p = sensor.pattern.section
        return cls(tuple(p.deflection_deg), tuple(p.prism_rpm), float(p.shot_rate_hz), float(sensor.rate_hz))

    @property
    def shots_per_frame(self) -> int:
        return int(round(self.shot_rate_hz / self.frame_rate_hz))

    @property
    def half_fov_rad(self) -> float:
        """Largest off-axis angle d1 + d2 (rad): the circular field of view's half angle."""
        return float(np.radians(sum(self.deflection_deg)))

    @property
    def petal_rate_hz(self) -> float:
        """Petals per second, |w1 - w2| / 2 pi: how often the beam passes through the centre."""
        return abs(self.prism_rpm[0] - self.prism_rpm[1]) / 60.0


class RisleySection(OneLaser, Schema):
    """A Risley-prism rosette: two wedge prisms on the +x axis, one
    laser; a frame is 1 / rate_hz s of the non-repeating pattern (``columns`` = shots per frame)."""

    type: Literal["risley"]
    deflection_deg: list[Annotated[float, Field(gt=0.0, le=45.0)]] = Field(min_length=2, max_length=2,
                                                                           description="each prism's beam deflection, deg")
    prism_rpm: list[Annotated[float, Field(ge=-100_000.0, le=100_000.0)]] = Field(
        min_length=2, max_length=2, description="each prism's signed rotation speed, rpm")
    shot_rate_hz: float = Field(gt=0.0, le=10_000_000.0, description="laser shots per second")


@PATTERNS.register
class RisleyPattern:
    """The rosette of ``sensor``'s design as a scan pattern (``simlidar.sensor.patterns``).
    ``frame_index`` offsets the prisms' phase: frame f starts at t = f / frame_rate_hz, so
    consecutive frames continue the non-repetitive pattern instead of restarting it."""

    type = "risley"
    Section = RisleySection
    angular_grid = False  # no regular (column, laser) grid: bodies go through the any-ray caster
    repeats = False

    def __init__(self, sensor: Sensor, frame_index: int = 0):
        self.sensor = sensor
        self.design = RisleyDesign.of(sensor)
        self.frame_index = int(frame_index)

    @property
    def frame_period_s(self) -> float:
        return 1.0 / self.design.frame_rate_hz

    @property
    def rays_per_frame(self) -> int:
        return self.design.shots_per_frame

    def directions_at(self, times_s: np.ndarray) -> np.ndarray:
        """(N,3) unit beam directions, sensor frame, at absolute prism times (s)."""
        t = np.asarray(times_s, dtype=np.float64)
        d1, d2 = np.radians(self.design.deflection_deg)
        w1, w2 = (2.0 * np.pi * r / 60.0 for r in self.design.prism_rpm)
        dy = d1 * np.cos(w1 * t) + d2 * np.cos(w2 * t)
        dz = d1 * np.sin(w1 * t) + d2 * np.sin(w2 * t)
        phi = np.hypot(dy, dz)
        s = np.where(phi > 0, np.sin(phi) / np.where(phi > 0, phi, 1.0), 1.0)
        return np.stack([np.cos(phi), s * dy, s * dz], axis=1)

    def rays(self, t_start_s: float = 0.0, t_end_s: float | None = None) -> SweepRays:
        """The shots fired in [t_start_s, t_end_s) of the frame (seconds since the frame start)."""
        n = self.design.shots_per_frame
        shot = np.arange(n, dtype=np.int64)
        time = shot / self.design.shot_rate_hz
        t_end_s = self.frame_period_s if t_end_s is None else t_end_s
        keep = (time >= t_start_s) & (time < t_end_s)
        shot, time = shot[keep], time[keep]
        dirs = self.directions_at(time + self.frame_index * self.frame_period_s)
        return SweepRays(origins=np.zeros((len(shot), 3)), directions=dirs, time_s=time, column=shot.astype(np.int32),
                         laser=np.zeros(len(shot), np.int16), ring=np.zeros(len(shot), np.int16),
                         azimuth_rad=np.arctan2(dirs[:, 1], dirs[:, 0]))

    def frame_rays(self) -> SweepRays:
        return self.rays()
