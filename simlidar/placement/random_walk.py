"""``{type: random_walk, min: d0, max: d1, azimuth_deg: a, span_deg: 90}``: a smooth random route
through waypoints inside the distance band and azimuth sector (its own seed, drawn per shard)."""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from simlidar.errors import fail
from simlidar.placement.base import PLACEMENTS, Distance, Placement, PlacementSection
from simlidar.schema import field_error


class RandomWalkSection(PlacementSection):
    type: Literal["random_walk"]
    min: Distance | None = Field(None, description="m (default: the scene's band)")
    max: Distance | None = Field(None, description="m (default: the scene's band)")
    span_deg: float = Field(90.0, gt=0.0, le=360.0)
    seed: int | None = Field(None, ge=0, le=2**31 - 1, description="route seed (default: drawn per shard)")

    @model_validator(mode="after")
    def _band(self):
        if self.min is not None and self.max is not None and self.min >= self.max:
            raise field_error("max", f"more than min ({self.min}), found {self.max}")
        return self


@PLACEMENTS.register
class RandomWalk(Placement):
    type = "random_walk"
    Section = RandomWalkSection
    distance_fields = ("min", "max")

    def resolve_own(self, scene, rng: np.random.Generator) -> dict:
        """The band's open ends from the scene's people band; the route's seed."""
        out = {}
        lo, hi = self.section.min, self.section.max
        if lo is None:
            out["min"] = lo = scene.people_distance_m[0]
        if hi is None:
            out["max"] = hi = scene.people_distance_m[1]
        if lo >= hi:  # one end given, the other the scene's
            raise fail("max" if "max" in out else "min", None, f"a band with min < max with the scene's people band "
                                                               f"{list(scene.people_distance_m)}, found min {lo}, max {hi}")
        if self.section.seed is None:
            out["seed"] = int(rng.integers(2**31))
        return out

    def polyline(self, sensor: np.ndarray, length: float, rng) -> np.ndarray:
        if rng is None:
            raise fail("path 'random_walk'", "rng", "a numpy Generator for the random route (place_motion(..., rng=...))")
        lo, hi = self.section.min, self.section.max
        span, az = np.radians(self.section.span_deg), self.azimuth_rad
        points = [sensor + 0.5 * (lo + hi) * self.direction()]
        total = 0.0
        while total < length * 1.5 + 5.0:
            d = rng.uniform(lo, hi)
            a = az + rng.uniform(-span / 2, span / 2)
            p = sensor + d * np.array([np.cos(a), np.sin(a)])
            total += float(np.linalg.norm(p - points[-1]))
            points.append(p)
        poly = np.array(points)
        for _ in range(4):  # Chaikin corner cutting: a smooth route
            q, r = 0.75 * poly[:-1] + 0.25 * poly[1:], 0.25 * poly[:-1] + 0.75 * poly[1:]
            poly = np.concatenate([poly[:1], np.stack([q, r], 1).reshape(-1, 2), poly[-1:]])
        return poly
