"""``{type: linear, speed_mps, heading_deg, yaw_rate_deg_s}``: a vehicle driving from the mount.

At t = 0 the sensor is on its start pose (the scene's mount). It travels at ``speed_mps`` along
the world heading h (rad, ccw from +x; default the mount's yaw: straight ahead), and the whole
platform turns at ``yaw_rate`` w (rad/s) about the world z axis, so it drives on a circle of
radius v / w (a straight line when w = 0):

    yaw offset    psi(t) = w t
    position      p(t) = p0 + v [ (sin(h + w t) - sin h) / w,  (cos h - cos(h + w t)) / w,  0 ]
                  (p0 + v t [cos h, sin h, 0] for w = 0)
    orientation   R(t) = Rz(w t) R0
"""

from __future__ import annotations

from typing import Annotated, Literal

import numpy as np
from pydantic import Field

from simlidar.platform.base import PLATFORMS, Platform, pose_matrices, rays_in_world
from simlidar.schema import Schema


Angle = Annotated[float, Field(ge=-360.0, le=360.0)]  # deg


class LinearSection(Schema):
    """A vehicle driving from the scene's mount at constant speed and yaw rate (simlidar.platform.linear)."""

    type: Literal["linear"]
    speed_mps: float = Field(ge=0.0, le=100.0, description="speed along the heading, m/s")
    heading_deg: Angle | None = Field(None, description="world direction of travel at t = 0, deg ccw from +x (default: the mount's yaw)")
    yaw_rate_deg_s: float = Field(0.0, ge=-360.0, le=360.0, description="turn rate about the world z axis, deg/s (0: a straight line)")


@PLATFORMS.register
class LinearPlatform(Platform):
    """Constant speed (m/s) and yaw rate (rad/s) from ``start`` (4,4) at t = 0; ``heading_rad`` is
    the world direction of travel at t = 0 (None: the start pose's yaw)."""

    type = "linear"
    Section = LinearSection

    def __init__(self, start: np.ndarray, speed_mps: float, heading_rad: float | None = None,
                 yaw_rate_rad_s: float = 0.0):
        self.start = np.asarray(start, dtype=np.float64).reshape(4, 4)
        self.speed = float(speed_mps)
        fwd = self.start[:3, 0]
        self.heading = float(np.arctan2(fwd[1], fwd[0])) if heading_rad is None else float(heading_rad)
        self.yaw_rate = float(yaw_rate_rad_s)

    def world_from_sensor(self, times_s: np.ndarray) -> np.ndarray:
        return pose_matrices(*self.rotations_positions(times_s))

    def rotations_positions(self, times_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        t = np.asarray(times_s, dtype=np.float64).reshape(-1)
        h, w, v = self.heading, self.yaw_rate, self.speed
        if w == 0.0:
            d = self._straight(t)
        else:
            d = np.stack([v * (np.sin(h + w * t) - np.sin(h)) / w, v * (np.cos(h) - np.cos(h + w * t)) / w,
                          np.zeros_like(t)], axis=1)
        c, s = np.cos(w * t), np.sin(w * t)
        rz = np.zeros((len(t), 3, 3))
        rz[:, 0, 0], rz[:, 0, 1], rz[:, 1, 0], rz[:, 1, 1], rz[:, 2, 2] = c, -s, s, c, 1.0
        return rz @ self.start[:3, :3], self.start[:3, 3] + d

    def _straight(self, t: np.ndarray) -> np.ndarray:
        h, v = self.heading, self.speed
        return np.stack([v * t * np.cos(h), v * t * np.sin(h), np.zeros_like(t)], axis=1)

    def rays_in_world(self, times_s: np.ndarray, origins: np.ndarray, directions: np.ndarray):
        if self.yaw_rate != 0.0:
            return super().rays_in_world(times_s, origins, directions)
        # a straight line: one rotation for every ray (the poses' matrices are never built)
        t = np.asarray(times_s, dtype=np.float64).reshape(-1)
        return rays_in_world(self.start[:3, :3], self.start[:3, 3] + self._straight(t), origins, directions)

    def rays_at_firings(self, instants_s: np.ndarray, index: np.ndarray, origins: np.ndarray, directions: np.ndarray):
        if self.yaw_rate != 0.0:
            return super().rays_at_firings(instants_s, index, origins, directions)
        return self.rays_in_world(np.asarray(instants_s, dtype=np.float64)[index], origins, directions)  # no poses built

    def record(self) -> dict:
        return {"type": "linear", "start_world_from_sensor": self.start.tolist(), "speed_mps": self.speed,
                "heading_deg": float(np.degrees(self.heading)), "yaw_rate_deg_s": float(np.degrees(self.yaw_rate))}

    @classmethod
    def build(cls, section, mount: np.ndarray, people=None, span_s=(0.0, 1.0)) -> LinearPlatform:
        h = section.heading_deg
        return cls(mount, float(section.speed_mps), None if h is None else np.radians(float(h)),
                   np.radians(float(section.yaw_rate_deg_s)))

    @classmethod
    def from_record(cls, record: dict) -> LinearPlatform:
        return cls(np.asarray(record["start_world_from_sensor"]), record["speed_mps"], np.radians(record["heading_deg"]),
                   np.radians(record["yaw_rate_deg_s"]))
