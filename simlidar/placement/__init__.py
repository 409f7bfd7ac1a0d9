"""Placements: where a person's motion is put in the scene, relative to the sensor (a generation
config's ``placements``; ``simlidar.motion.place_motion`` follows the path).

    standing     {type: standing, distance, azimuth_deg, facing_deg}   one spot (a treadmill for walks)
    line         {type: line, from, to, azimuth_deg}                   radially, back and forth
    circle       {type: circle, radius, azimuth_deg, clockwise}        around the sensor
    random_walk  {type: random_walk, min, max, azimuth_deg, span_deg}  a smooth random route in a band

Distances in metres from the sensor, angles in degrees (azimuth 0 on +x, counter-clockwise). Each
kind is one module (``simlidar.placement.base`` says what a kind carries), a ``Placement`` built
from its validated section, added to ``PLACEMENTS`` by ``@PLACEMENTS.register``; the generation
schema validates each entry by it, and ``Placement.resolved`` fills its open choices per shard.
"""

from __future__ import annotations

from simlidar.placement import standing, line, circle, random_walk  # noqa: F401,I001  (register in this order: the docs' and errors' order)
from simlidar.placement.base import PLACEMENTS, Angle, Band, Distance, Placement, PlacementSection, ordered_band, placement_of

__all__ = ["PLACEMENTS", "Angle", "Band", "Distance", "Placement", "PlacementSection", "default_placements", "ordered_band",
           "placement_of"]


def default_placements() -> list[PlacementSection]:
    """A generation config's placements when it gives none: radially from 12 to 28 m."""
    return [line.LineSection(type="line", **{"from": 12.0, "to": 28.0})]
