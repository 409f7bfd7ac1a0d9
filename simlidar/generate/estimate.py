"""How many bytes a generation will write, estimated from its shards before any is simulated.

The estimate errs high (``simlidar generate`` refuses a run the free space cannot hold,
``simlidar.limits.check_free_space``; ``--no-space-check`` overrides it), by counting as stored:

* every ray of every sweep (``store: all``; a ray that returns nothing stores nothing), times the
  returns a pulse may report, at the uncompressed bytes of a point's fields (the files compress
  them, typically 2-3x);
* with ``store: people``, each person's rays: the columns and beams of a box of
  ``PERSON_WIDTH_M`` x ``PERSON_HEIGHT_M`` at the person's nearest placement distance
  (``PERSON_NEAREST_M`` on a moving platform, which may come close), capped at every ray;
* with ``store: all`` and ``scope: people`` (only the people's columns are cast), every beam of
  the columns of that box, capped likewise;
* the per-frame labels, posed vertices when stored, camera images (``IMAGE_BYTES_PER_PIXEL``,
  uncompressed) and the LiDARCap export (``EXPORT_BYTES_PER_PERSON_FRAME``).
"""

from __future__ import annotations

import math

import numpy as np

from simlidar.formats.sequence import PEOPLE_FIELDS
from simlidar.generate.config import GenerationConfig, ShardSpec
from simlidar.placement import Placement
from simlidar.platform import PLATFORMS
from simlidar.point_fields import POINT_FIELDS, RETURN_FIELDS
from simlidar.sensor.waveform import reports_return_fields

PERSON_WIDTH_M = 2.0  # arms spread
PERSON_HEIGHT_M = 2.3  # a jump included
PERSON_NEAREST_M = 1.0  # the nearest a person comes to a sensor on a moving platform
IMAGE_BYTES_PER_PIXEL = 12  # RGB (3) + depth (4) + instance (2) + part (1) + headroom
BODY_VERTICES = 14_000  # the most vertices of a body model (the open body 13,718; SMPL 6,890)
EXPORT_BYTES_PER_PERSON_FRAME = 512 * 3 * 4 + 2 * 72 * 8 + 24 * 3 * 8 + 256  # points, pose, joints, the rest


def nearest_distance(placement: Placement, moving: bool) -> float:
    """The nearest a resolved placement's person comes to the sensor, m (at least ``PERSON_NEAREST_M``)."""
    values = [x for xs in placement.distances().values() for x in xs]
    return PERSON_NEAREST_M if moving or not values else max(PERSON_NEAREST_M, min(values))


def person_columns(sensor, distance_m: float) -> int:
    """Columns of one sweep of a rotating ``sensor`` within a person box's width at ``distance_m``."""
    return math.ceil(sensor.columns * 2 * math.atan2(PERSON_WIDTH_M / 2, distance_m) / (2 * math.pi)) + 1


def person_rays(sensor, distance_m: float) -> int:
    """Rays of one sweep of ``sensor`` that can fall on a person box at ``distance_m`` (a rotating
    sensor: its columns within the box's width, times its beams within the box's height; a scan
    pattern: every ray)."""
    rays = sensor.num_beams * sensor.columns
    if sensor.pattern_type != "rotating":
        return rays
    columns = person_columns(sensor, distance_m)
    span = 2 * math.atan2(PERSON_HEIGHT_M / 2, distance_m)
    elev = np.sort(np.asarray(sensor.elevation_rad, dtype=np.float64))
    beams = int((np.searchsorted(elev, elev + span, side="right") - np.arange(len(elev))).max())
    return min(rays, columns * beams)


def shard_bytes(spec: ShardSpec) -> int:
    """The estimated bytes of one shard's sequence file and camera images."""
    sensor, sim = spec.sensor, spec.simulation
    fields = dict(POINT_FIELDS, **(RETURN_FIELDS if reports_return_fields(sensor) else {}))
    point = sum(np.dtype(t).itemsize for t in fields.values()) + (12 if spec.deskew else 0)
    returns = 2 if reports_return_fields(sensor) else 1
    rays = sensor.num_beams * sensor.columns
    moving = spec.platform is not None and PLATFORMS[spec.platform.type].moves
    if sim.store == "people":
        rays = min(rays, sum(person_rays(sensor, nearest_distance(p["placement"], moving)) for p in spec.people))
    elif sim.scope == "people" and sensor.pattern_type == "rotating":
        columns = sum(person_columns(sensor, nearest_distance(p["placement"], moving)) for p in spec.people)
        rays = min(rays, columns * sensor.num_beams)
    label = sum(np.dtype(t).itemsize * math.prod(shape) for shape, t in PEOPLE_FIELDS.values())
    per_frame = rays * returns * point + len(spec.people) * label + 200  # + the frame's time and poses
    if sim.store_vertices:
        per_frame += len(spec.people) * BODY_VERTICES * 3 * 4  # float32
    images = sum(c.camera.width * c.camera.height * IMAGE_BYTES_PER_PIXEL * math.ceil(spec.duration_s * c.camera.fps + 1)
                 for c in spec.cameras)  # fmt: skip
    return spec.n_frames * per_frame + images + (1 << 16)  # + the file's own metadata


def generation_bytes(cfg: GenerationConfig, shards: list[ShardSpec], export: bool) -> int:
    """The estimated bytes ``shards`` of ``cfg`` write, with the LiDARCap export when ``export``."""
    total = sum(shard_bytes(s) for s in shards)
    if export:
        total += sum(s.n_frames * len(s.people) * EXPORT_BYTES_PER_PERSON_FRAME for s in cfg.shards)
    return total
