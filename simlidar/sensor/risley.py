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

``RISLEY_DESIGNS['mid40']`` is *designed, not calibrated*: 100,000 shots/s, a 38.4 deg circular
field of view (d1 = d2 = 9.6 deg) and prism speeds 7294 and -4664 rpm as published for the
Livox Mid-40 (Liu et al., "Low-cost retina-like robotic lidars based on incommensurable
scanning", IEEE/ASME Trans. Mechatronics 2021); range 1-260 m and 2 cm range noise from its
data sheet.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from simlidar.sensor.model import Sensor
from simlidar.sensor.rays import SweepRays


@dataclass(frozen=True)
class RisleyDesign:
    """Two prisms: deflections (deg) and speeds (rpm, signed), one laser at ``shot_rate_hz``."""

    name: str
    deflection_deg: tuple[float, float] = (9.6, 9.6)
    prism_rpm: tuple[float, float] = (7294.0, -4664.0)
    shot_rate_hz: float = 100_000.0
    frame_rate_hz: float = 10.0
    min_range_m: float = 1.0
    max_range_m: float = 260.0
    noise_sigma_m: float = 0.02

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


RISLEY_DESIGNS: dict[str, RisleyDesign] = {"mid40": RisleyDesign("mid40")}


def risley_sensor(design: RisleyDesign) -> Sensor:
    """The ``Sensor`` that carries a Risley design's timing, range limits and return model: one
    laser, ``shots_per_frame`` one-ray columns per frame at ``frame_rate_hz``."""
    from simlidar.sensor.config import build_sensor

    return build_sensor({
        "name": f"risley-{design.name}", "elevation_rad": np.zeros(1), "azimuth_offset_rad": np.zeros(1),
        "beam_origin_offset_m": 0.0, "columns": design.shots_per_frame, "rate_hz": design.frame_rate_hz,
        "direction": "ccw", "firing_offset_s": np.zeros(1), "min_range_m": design.min_range_m,
        "max_range_m": design.max_range_m, "noise_sigma_a_m": design.noise_sigma_m, "noise_sigma_b": 0.0,
        "drop_prob": 0.0, "weak_drop_intensity": 0.0, "weak_drop_softness": 0.25, "intensity_ref_range_m": 10.0,
        "intensity_falloff_exp": 2.0, "source": f"designed Risley rosette '{design.name}' (simlidar.sensor.risley)",
        "start_azimuth_rad": 0.0}, source=f"risley design '{design.name}'")


class RisleyPattern:
    """The rosette of ``design`` as a scan pattern (``simlidar.sensor.pattern.ScanPattern``).
    ``frame_index`` offsets the prisms' phase: frame f starts at t = f / frame_rate_hz, so
    consecutive frames continue the non-repetitive pattern instead of restarting it."""

    kind = "risley"
    angular_grid = False  # no regular (column, laser) grid: bodies are cast by a ray-casting backend

    def __init__(self, design: RisleyDesign, sensor: Sensor | None = None, frame_index: int = 0):
        self.design = design
        self.sensor = sensor or risley_sensor(design)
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
