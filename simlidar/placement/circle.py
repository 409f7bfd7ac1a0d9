"""``{type: circle, radius: r, azimuth_deg: a0, clockwise: false}``: around the sensor at r m,
starting at azimuth a0."""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field, field_validator

from simlidar.placement.base import PLACEMENTS, Band, Distance, Placement, PlacementSection, ordered_band


class CircleSection(PlacementSection):
    type: Literal["circle"]
    radius: Distance | Band = Field(description="m around the sensor, or a band drawn per shard")
    clockwise: bool = False

    _band = field_validator("radius")(classmethod(lambda cls, v: ordered_band(v)))


@PLACEMENTS.register
class Circle(Placement):
    type = "circle"
    Section = CircleSection
    distance_fields = ("radius",)

    def polyline(self, sensor: np.ndarray, length: float, rng) -> np.ndarray:
        r, az = self.section.radius, self.azimuth_rad
        turns = length / (2 * np.pi * r) + 1
        sign = -1.0 if self.section.clockwise else 1.0
        a = az + sign * np.linspace(0, 2 * np.pi * turns, int(360 * turns) + 2)
        return sensor + r * np.stack([np.cos(a), np.sin(a)], -1)
