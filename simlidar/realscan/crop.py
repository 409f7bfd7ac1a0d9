"""Each annotated person of a real sweep as a crop: the points in its box plus a margin, the ground
under it removed, per point the range, intensity and ring.

Ground: a plane z = a x + b y + c (sensor frame) fitted to the points in a band 0.5-3 m around the
box (horizontally, in the box's frame) and from 1 m below to 0.75 m above its bottom: start from a
level plane at the band's 10th percentile of z, then three least-squares fits, each to the points
within 0.3, 0.15, 0.1 m of the previous plane. Deterministic (no sampling). Fewer than
``MIN_GROUND_POINTS`` there, a plane steeper than 30 degrees or one more than 0.5 m from the box's
bottom under its centre, and the box's bottom (level) is the ground instead (``ground_fit`` "box").
Points less than ``ground_clearance_m`` above the plane are dropped.

Rings: from the file when it has them; else from a sensor's beam table, the beam whose elevation
is nearest the point's, seen from the beam origin (``beam_origin_offset_m`` out from the axis, an
Ouster's): elevation = atan2(z, hypot(x, y) - offset). Ring 0 = the lowest beam (``Sensor.ring``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from simlidar.realscan.boxes import Box3D
from simlidar.realscan.frame import RealFrame
from simlidar.sensor import load_sensor

MIN_GROUND_POINTS = 10
_BAND_M = (0.5, 3.0)
_BAND_Z_M = (-1.0, 0.75)
_FIT_TOLERANCES_M = (0.3, 0.15, 0.1)
_MAX_SLOPE = np.tan(np.radians(30.0))
_MAX_GROUND_OFFSET_M = 0.5


@dataclass(frozen=True, eq=False)
class PersonCrop:
    """One annotated person's points (sensor frame, metres, radians).

    ``points`` (M,3) float32, ``range_m`` (M,) float32 from the beam origin, ``intensity`` (M,)
    float32 or None, ``ring`` (M,) int16 or None with ``ring_source`` "file", "beam table" or None;
    ``ground`` (a, b, c) of the plane z = a x + b y + c, ``ground_fit`` "fit" or "box",
    ``ground_removed`` points of the box + margin dropped as ground; ``points_in_box``: the sweep's
    points inside the box itself (no margin, ground kept: what annotators count, e.g. nuScenes'
    ``num_lidar_pts``); ``frame_id`` and ``box_index`` (in ``RealFrame.boxes``) say where it came from.
    """

    frame_id: str
    box_index: int
    box: Box3D
    points: np.ndarray
    range_m: np.ndarray
    intensity: np.ndarray | None
    ring: np.ndarray | None
    ring_source: str | None
    ground: tuple[float, float, float]
    ground_fit: str
    ground_removed: int
    points_in_box: int

    @property
    def num_points(self) -> int:
        return int(self.points.shape[0])

    @property
    def distance_xy_m(self) -> float:
        """The box centre's distance from the sensor in the horizontal (x, y) plane, m."""
        return float(np.hypot(self.box.centre[0], self.box.centre[1]))

    @property
    def distance_m(self) -> float:
        """The box centre's 3-D distance from the sensor, m."""
        return float(np.linalg.norm(self.box.centre))

    @property
    def azimuth_rad(self) -> float:
        """The box centre's azimuth, counter-clockwise from +x, rad."""
        return float(np.arctan2(self.box.centre[1], self.box.centre[0]))

    @property
    def heading_rad(self) -> float:
        """The box's yaw (its length axis from +x, counter-clockwise), rad."""
        return float(self.box.yaw)

    @property
    def height_m(self) -> float:
        """The box's height, m."""
        return float(self.box.size[2])

    @property
    def truncated(self) -> float | None:
        return self.box.meta.get("truncated")

    @property
    def occluded(self) -> int | None:
        """KITTI's occlusion state (0 fully visible, 1 partly, 2 largely, 3 unknown), None when not annotated."""
        return self.box.meta.get("occluded")

    def ring_counts(self) -> tuple[np.ndarray, np.ndarray]:
        """(rings hit, ascending; points on each), both int64; empty without rings."""
        if self.ring is None:
            return np.zeros(0, np.int64), np.zeros(0, np.int64)
        rings, counts = np.unique(self.ring.astype(np.int64), return_counts=True)
        return rings, counts

    @property
    def rings_hit(self) -> int:
        return int(len(self.ring_counts()[0]))


def beam_origin_elevation(points: np.ndarray, origin_offset_m: float = 0.0) -> np.ndarray:
    """(N,) float64 elevation of each point (N,3, sensor frame) seen from a beam origin
    ``origin_offset_m`` out from the axis towards the point, rad."""
    p = np.asarray(points, dtype=np.float64)
    return np.arctan2(p[:, 2], np.hypot(p[:, 0], p[:, 1]) - origin_offset_m)


def assign_rings(points: np.ndarray, sensor) -> np.ndarray:
    """(N,) int16 ring of each point (N,3, sensor frame): the ``simlidar.sensor.Sensor``'s beam of
    nearest elevation, seen from its beam origin; 0 = the lowest beam."""
    elev = np.sort(np.asarray(sensor.elevation_rad, dtype=np.float64))  # ring r's elevation is elev[r]
    edges = 0.5 * (elev[1:] + elev[:-1])
    return np.searchsorted(edges, beam_origin_elevation(points, float(sensor.beam_origin_offset_m))).astype(np.int16)


def _plane_z(plane: tuple[float, float, float], xy: np.ndarray) -> np.ndarray:
    a, b, c = plane
    return a * xy[:, 0] + b * xy[:, 1] + c


def fit_ground(points: np.ndarray, box: Box3D) -> tuple[tuple[float, float, float], str]:
    """The ground plane (a, b, c), z = a x + b y + c in the sensor frame, around ``box`` from
    ``points`` (N,3), and how it was found: "fit" or "box" (module docstring)."""
    local = box.to_local(points)
    half = 0.5 * np.asarray(box.size[:2])
    outer = np.all(np.abs(local[:, :2]) <= half + _BAND_M[1], axis=1)
    inner = np.all(np.abs(local[:, :2]) <= half + _BAND_M[0], axis=1)
    dz = local[:, 2] + 0.5 * box.size[2]  # height above the box's bottom
    band = np.asarray(points, dtype=np.float64)[outer & ~inner & (dz >= _BAND_Z_M[0]) & (dz <= _BAND_Z_M[1])]
    level = (0.0, 0.0, box.bottom_z)
    if len(band) < MIN_GROUND_POINTS:
        return level, "box"
    cx, cy = box.centre[0], box.centre[1]
    xy = band[:, :2] - (cx, cy)  # fit about the box's centre: well conditioned far from the sensor
    plane = (0.0, 0.0, float(np.percentile(band[:, 2], 10)))
    for tol in _FIT_TOLERANCES_M:
        keep = np.abs(band[:, 2] - _plane_z(plane, xy)) < tol
        if keep.sum() < MIN_GROUND_POINTS:
            return level, "box"
        A = np.c_[xy[keep], np.ones(int(keep.sum()))]
        plane = tuple(float(v) for v in np.linalg.lstsq(A, band[keep, 2], rcond=None)[0])
    a, b, c0 = plane
    if np.hypot(a, b) > _MAX_SLOPE or abs(c0 - box.bottom_z) > _MAX_GROUND_OFFSET_M:
        return level, "box"
    return (a, b, c0 - a * cx - b * cy), "fit"


def crop_box(frame: RealFrame, box_index: int, *, margin_m: float = 0.2, sensor=None,
             ground_clearance_m: float = 0.12) -> PersonCrop:
    """The crop of ``frame.boxes[box_index]`` (see ``crop_people``)."""
    box = frame.boxes[box_index]
    pts = frame.points
    # the points near the box only (every later step looks at these)
    reach = float(np.hypot(*box.size[:2])) / 2 + _BAND_M[1] + margin_m
    near = np.flatnonzero(np.hypot(pts[:, 0] - box.centre[0], pts[:, 1] - box.centre[1]) <= reach)
    p = pts[near]
    plane, how = fit_ground(p, box)
    height = (p[:, 2] - _plane_z(plane, p[:, :2].astype(np.float64))) / np.sqrt(1.0 + plane[0] ** 2 + plane[1] ** 2)
    in_margin = box.contains(p, margin_m)
    keep = in_margin & (height >= ground_clearance_m)
    idx = near[keep]
    offset = float(sensor.beam_origin_offset_m) if sensor is not None else 0.0
    q = pts[idx].astype(np.float64)
    rng = np.hypot(np.hypot(q[:, 0], q[:, 1]) - offset, q[:, 2]).astype(np.float32)
    if frame.ring is not None:
        ring, source = frame.ring[idx], "file"
    elif sensor is not None:
        ring, source = assign_rings(pts[idx], sensor), "beam table"
    else:
        ring, source = None, None
    return PersonCrop(
        frame_id=frame.frame_id, box_index=box_index, box=box, points=pts[idx], range_m=rng,
        intensity=None if frame.intensity is None else frame.intensity[idx], ring=ring, ring_source=source,
        ground=plane, ground_fit=how, ground_removed=int(np.count_nonzero(in_margin & ~keep)),
        points_in_box=int(np.count_nonzero(box.contains(p))),
    )  # fmt: skip


def crop_people(frame: RealFrame, *, margin_m: float = 0.2, sensor=None, min_points: int = 1,
                ground_clearance_m: float = 0.12) -> list[PersonCrop]:
    """A crop of every person box of ``frame`` (``Box3D.is_person``) with at least ``min_points``
    points after the ground's removal (0: every person, empty crops too). ``margin_m``: how far
    outside the box points are kept, m; ``sensor``: a ``simlidar.sensor.Sensor`` (or preset name)
    whose beam table assigns the rings when the file has none (None: no rings then);
    ``ground_clearance_m``: points less than this above the ground plane are dropped, m."""
    if isinstance(sensor, str):
        sensor = load_sensor(sensor)
    crops = [crop_box(frame, i, margin_m=margin_m, sensor=sensor, ground_clearance_m=ground_clearance_m)
             for i, b in enumerate(frame.boxes) if b.is_person]  # fmt: skip
    return [c for c in crops if c.num_points >= min_points]
