"""``{type: line, from: d0, to: d1, azimuth_deg: a}``: radially from d0 to d1 m (back and forth if
the motion travels further)."""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from simlidar.placement.base import PLACEMENTS, Distance, Placement, PlacementSection
from simlidar.schema import field_error


class LineSection(PlacementSection):
    type: Literal["line"]
    start: Distance = Field(alias="from", description="start distance, m")
    end: Distance = Field(alias="to", description="end distance, m (back and forth if the motion goes further)")

    @model_validator(mode="after")
    def _distinct(self):
        if abs(self.end - self.start) < 1e-6:
            raise field_error("to", f"a distance different from 'from' ({self.start})")
        return self


@PLACEMENTS.register
class Line(Placement):
    type = "line"
    Section = LineSection
    distance_fields = ("start", "end")

    def polyline(self, sensor: np.ndarray, length: float, rng) -> np.ndarray:
        d0, d1, u = self.section.start, self.section.end, self.direction()
        legs = int(np.ceil(length / abs(d1 - d0))) + 1
        ds = [d0 if k % 2 == 0 else d1 for k in range(legs + 1)]
        return np.stack([sensor + d * u for d in ds])
