"""The per-point schema of every sweep: field name -> numpy dtype, in the order files store them.

Simulation (``simlidar.simulate.points``), the sequence and point-file writers, validation and the
ROS 2 export all read this one table (``docs/FORMAT.md`` documents each field). Coordinates are
in the sensor frame (x forward, y left, z up), metres; ``time`` is seconds since the sweep start.
"""

from __future__ import annotations

POINT_FIELDS: dict[str, str] = {
    "x": "float32", "y": "float32", "z": "float32",
    "range": "float32", "intensity": "float32",
    "ring": "int16", "laser": "int16", "column": "int32", "time": "float32",
    "label": "uint8", "instance": "uint16", "geom_id": "int32", "prim_id": "int32",
    "body_part": "int8", "body_vertex": "int32",
}

# written only by sensors that simulate a beam footprint or report two returns per pulse
# (``simlidar.sensor.waveform.reports_return_fields``): every other file keeps the fields above, byte for byte
RETURN_FIELDS: dict[str, str] = {"return_index": "uint8", "mixed": "uint8"}
