"""What every placement kind shares: the registry, the kind's base class, the section base and
the field types.

A placement kind (``PLACEMENTS``) is a ``Placement`` subclass with ``type``, ``Section`` (its
config schema, a ``PlacementSection``: every rule about its fields, cross-field ones included),
``stands`` (True: a travelling motion is played on the spot, facing as ``facing_deg`` says),
``distance_fields`` (its fields that are distances from the sensor, m: a number, a band drawn per
shard, or None), ``polyline(sensor_xy, length_m, rng)`` (the path in the world's xy plane, metres)
and, when it has open choices of its own, ``resolve_own(scene, rng)``. A kind is built from its
validated section: ``Kind(section)``.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, ClassVar

import numpy as np
from pydantic import Field

from simlidar.registry import Registry
from simlidar.schema import Schema

PLACEMENTS: Registry = Registry("placement")

Distance = Annotated[float, Field(gt=0.0, le=10000.0)]
Band = Annotated[list[Distance], Field(min_length=2, max_length=2)]
Angle = Annotated[float, Field(ge=-360.0, le=360.0)]


def ordered_band(v: Any) -> Any:
    """A band [min, max] must be ordered (a pydantic field check)."""
    if isinstance(v, list) and len(v) == 2 and v[0] > v[1]:
        raise ValueError("a band [min, max] with min <= max")
    return v


class PlacementSection(Schema):
    """The fields every placement has."""

    azimuth_deg: Angle | None = Field(None, description="world azimuth of the spot, deg (default: drawn in the scene's band)")
    facing_deg: Angle | None = Field(None, description="turn from facing the sensor, deg (standing: default drawn)")


class Placement:
    """A placement built from its validated ``section`` (the kind's ``Section``). Resolved for a
    shard (``resolved``: every open choice drawn), it is what ``simlidar.motion.place_motion``
    follows and what a sequence file records (``record``)."""

    type: ClassVar[str] = ""
    Section: ClassVar[type[PlacementSection]] = PlacementSection
    stands: ClassVar[bool] = False
    distance_fields: ClassVar[tuple[str, ...]] = ()  # the section's fields in metres from the sensor

    def __init__(self, section: PlacementSection):
        self.section = section

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.record()})"

    def __eq__(self, other: object) -> bool:
        return type(other) is type(self) and other.section == self.section

    @property
    def azimuth_rad(self) -> float:
        """The spot's world azimuth, rad (0: +x, before it is drawn)."""
        return float(np.radians(self.section.azimuth_deg or 0.0))

    @property
    def facing_rad(self) -> float:
        """The turn from facing the sensor, rad (0 when not given)."""
        return float(np.radians(self.section.facing_deg or 0.0))

    def direction(self) -> np.ndarray:
        """The unit xy vector of the azimuth."""
        az = self.azimuth_rad
        return np.array([np.cos(az), np.sin(az)])

    def distances(self) -> dict[str, list[float]]:
        """Each distance field as written (its alias: ``from``), with its values (a band's two), m."""
        out = {}
        for name in self.distance_fields:
            value = getattr(self.section, name)
            if value is not None:
                out[type(self.section).model_fields[name].alias or name] = value if isinstance(value, list) else [value]
        return out

    def resolved(self, scene, rng: np.random.Generator) -> Placement:
        """This placement with its open choices filled from the shard's generator: the azimuth (in
        the scene's band), the distance bands, then the kind's own (``resolve_own``)."""
        update = {}
        if self.section.azimuth_deg is None:
            lo, hi = scene.people_azimuth_rad
            update["azimuth_deg"] = float(np.round(math.degrees(rng.uniform(lo, hi)), 4))
        for name in self.distance_fields:
            value = getattr(self.section, name)
            if isinstance(value, list):
                update[name] = float(np.round(rng.uniform(value[0], value[1]), 4))
        out = type(self)(self.section.model_copy(update=update))
        update.update(out.resolve_own(scene, rng))
        return type(self)(self.section.model_copy(update=update))

    def resolve_own(self, scene, rng: np.random.Generator) -> dict[str, Any]:
        """The kind's own open choices, drawn after the shared ones: {field: value}."""
        return {}

    def record(self) -> dict:
        """The placement as written (the fields set, by their config names) with the choices
        drawn: what a sequence file records."""
        return self.section.model_dump(by_alias=True, exclude_unset=True, exclude_none=True)

    def polyline(self, sensor: np.ndarray, length: float, rng: np.random.Generator | None) -> np.ndarray:
        """(N,2) the path in the world's xy plane, m, from the sensor at ``sensor`` (2,), long
        enough for a motion travelling ``length`` m."""
        raise NotImplementedError


def placement_of(path: PlacementSection | dict | Placement, source: str = "path") -> Placement:
    """The placement kind built from a validated section, from a mapping (validated here by its
    kind's section: an edge outside a config, e.g. a caller's ``{type: standing, ...}``; a
    one-line error naming the key otherwise), or ``path`` itself when it is one."""
    if isinstance(path, Placement):
        return path
    section = path if isinstance(path, PlacementSection) else PLACEMENTS.parse(path, source)
    return PLACEMENTS[section.type](section)
