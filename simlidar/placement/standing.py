"""``{type: standing, distance: d, azimuth_deg: a, facing_deg: f}``: at d m, facing the sensor
turned by f deg (0 = facing it, 180 = back to it); a travelling motion is played on the spot."""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field, field_validator

from simlidar.placement.base import PLACEMENTS, Band, Distance, Placement, PlacementSection, ordered_band


class StandingSection(PlacementSection):
    type: Literal["standing"]
    distance: Distance | Band = Field(description="m from the sensor, or a band [a, b] drawn per shard")

    _band = field_validator("distance")(classmethod(lambda cls, v: ordered_band(v)))


@PLACEMENTS.register
class Standing(Placement):
    type = "standing"
    Section = StandingSection
    stands = True
    distance_fields = ("distance",)

    def resolve_own(self, scene, rng: np.random.Generator) -> dict:
        if self.section.facing_deg is None:
            return {"facing_deg": float(np.round(rng.uniform(0, 360), 3))}
        return {}

    def polyline(self, sensor: np.ndarray, length: float, rng) -> np.ndarray:
        d, u = self.section.distance, self.direction()
        return np.stack([sensor + d * u, sensor + (d - 1.0) * u])
