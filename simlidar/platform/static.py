"""``{type: static}``: the sensor stands on the scene's mount for the whole sequence (the default)."""

from __future__ import annotations

from typing import Literal

import numpy as np

from simlidar.platform.base import PLATFORMS, Platform, rays_in_world
from simlidar.schema import Schema


class StaticSection(Schema):
    """The sensor stays on the scene's mount (the default when ``platform`` is not given)."""

    type: Literal["static"]


@PLATFORMS.register
class StaticPlatform(Platform):
    """One pose ``world_from_sensor`` (4,4) for every time."""

    type = "static"
    Section = StaticSection
    moves = False

    def __init__(self, world_from_sensor: np.ndarray):
        self.T = np.asarray(world_from_sensor, dtype=np.float64).reshape(4, 4)

    def world_from_sensor(self, times_s: np.ndarray) -> np.ndarray:
        n = np.asarray(times_s).reshape(-1).shape[0]
        return np.broadcast_to(self.T, (n, 4, 4)).copy()

    def rays_in_world(self, times_s: np.ndarray, origins: np.ndarray, directions: np.ndarray):
        # one pose for every ray (a non-repeating pattern on the mount): no (N,4,4) copies of it
        n = np.asarray(times_s).reshape(-1).shape[0]
        return rays_in_world(self.T[:3, :3], np.broadcast_to(self.T[:3, 3], (n, 3)), origins, directions)

    def rays_at_firings(self, instants_s: np.ndarray, index: np.ndarray, origins: np.ndarray, directions: np.ndarray):
        return self.rays_in_world(np.asarray(index).reshape(-1), origins, directions)

    def record(self) -> dict:
        return {"type": "static", "world_from_sensor": self.T.tolist()}

    @classmethod
    def build(cls, section, mount: np.ndarray, people=None, span_s=(0.0, 1.0)) -> StaticPlatform:
        return cls(mount)

    @classmethod
    def from_record(cls, record: dict) -> StaticPlatform:
        return cls(np.asarray(record["world_from_sensor"]))
