"""Analytic point counts on an upright person: beams inside the body's elevation interval times
columns across its width.

Geometry (world z-up, metres, radians): the sensor stands ``mount_height_m`` above the ground,
pitched down by ``pitch_rad`` (positive pitch tilts the sensor's +x axis down, as
``simlidar.sensor.world_from_sensor``), the person stands on the ground at horizontal distance
``distance_m`` straight ahead (sensor azimuth 0) and spans z in [0, body_height_m]. A rotation
about the sensor's y axis keeps angles in the vertical x-z plane, so a point at world elevation
e_w is seen at sensor elevation e_w + pitch. Laser l (sensor elevation e_l) crosses the body when
e_l lies in [e_feet, e_head]; it hits the body plane at sensor-frame horizontal radius
rho_l = d cos e_l / cos(e_l - pitch) and fires every 2 pi / columns in azimuth, so it puts
body_width / (rho_l * 2 pi / columns) points on a body of (effective) width body_width_m.
The real, non-uniform beam table is used; per-beam azimuth offsets do not change the count.

The effective width of a posed body is its silhouette area seen from the sensor's side divided
by its height (``silhouette``), i.e. the mean width over its height.

A sensor with a diverging beam (``beam.model`` "edge" or "subrays") also returns from beams whose
axis passes beside the body, while the part of the beam on it reflects enough: along each axis the
Gaussian beam's share beyond a straight edge at x half widths is Q(x / s), s = 1 / sqrt(2 ln 2)
(``edge_reach``), and a return needs a share tau = threshold / (reflectivity x cos x fall-off);
so every silhouette edge moves out by s Q^-1(tau) half widths (none when tau > 1/2): the
width by two of them at range rho_l, the elevation interval by one at each end
(``EDGE_REFLECTIVITY``, ``EDGE_COS``: a person's mean reflectivity and the incidence cosine of
the surface near its outline, which is grazing).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.special import ndtri

from simlidar.raycast import make_raycaster
from simlidar.sensor import Sensor
from simlidar.sensor.footprint import REACH

EDGE_REFLECTIVITY = 0.5  # the middle of the people's reflectivity band (simulation.reflectivity)
EDGE_COS = 0.35  # |cos incidence| near a limb's or torso's outline seen side-on (grazing: a cylinder's outer 15 %)


def edge_reach(sensor: Sensor, distance_m: np.ndarray | float, reflectivity: float = EDGE_REFLECTIVITY,
               cos_incidence: float = EDGE_COS) -> np.ndarray:
    """How far beyond a surface's outline a beam's axis can pass and still return (in half widths
    at half maximum), at ``distance_m``: s Q^-1(tau) with tau = weak_drop_intensity /
    (reflectivity x cos x fall-off), at least 0 (the count is geometric, before drops: a dim
    outline does not shrink the body, as weak drops do not thin the thin-ray count) and at most
    the beam's reach; 0 for a thin ray."""
    d = np.asarray(distance_m, dtype=np.float64)
    thin = sensor.beam.reach_half_widths == 0.0  # a beam model whose beam returns only on its axis
    if thin or sensor.return_model.weak_drop_intensity <= 0.0:
        return np.zeros_like(d) if thin else np.full_like(d, REACH)
    falloff = np.minimum(1.0, (sensor.return_model.intensity_ref_range_m / d) ** sensor.return_model.intensity_falloff_exp)
    tau = np.clip(sensor.return_model.weak_drop_intensity / (reflectivity * cos_incidence * falloff), 1e-9, 1.0 - 1e-9)
    return np.clip(-ndtri(tau) / np.sqrt(2.0 * np.log(2.0)), 0.0, REACH)  # Q^-1(tau) = -Phi^-1(tau), up to the beam's reach


def elevation_interval(distance_m: np.ndarray | float, mount_height_m: float, pitch_rad: float,
                       body_height_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Sensor-frame elevations (rad) of the feet and the head of an upright person at ``distance_m``."""
    d = np.asarray(distance_m, dtype=np.float64)
    feet = np.arctan2(-mount_height_m, d) + pitch_rad
    head = np.arctan2(body_height_m - mount_height_m, d) + pitch_rad
    return feet, head


def beams_on_body(sensor: Sensor, distance_m: np.ndarray | float, mount_height_m: float, pitch_rad: float,
                  body_height_m: float) -> np.ndarray:
    """Number of lasers whose elevation falls inside the person's elevation interval (int, shape of distance)."""
    feet, head = elevation_interval(distance_m, mount_height_m, pitch_rad, body_height_m)
    e = sensor.elevation_rad
    inside = (e >= feet[..., None]) & (e <= head[..., None])
    return inside.sum(axis=-1)


def expected_points(sensor: Sensor, distance_m: np.ndarray | float, mount_height_m: float, pitch_rad: float,
                    body_height_m: float, body_width_m: float) -> np.ndarray:
    """Expected returns (geometric, before random drop) on an upright person of height
    ``body_height_m`` and effective width ``body_width_m`` (m) at horizontal distance ``distance_m``
    (m) from a sensor ``mount_height_m`` above the ground, pitched down by ``pitch_rad``; a diverging
    beam's outline widened by ``edge_reach``. Shape of ``distance_m``."""
    d = np.asarray(distance_m, dtype=np.float64)
    feet, head = elevation_interval(d, mount_height_m, pitch_rad, body_height_m)
    x = edge_reach(sensor, d)[..., None]  # a diverging beam's outline moves out by x half widths
    h_h, h_v = 0.5 * sensor.beam.divergence_rad[0], 0.5 * sensor.beam.divergence_rad[1]
    e = sensor.elevation_rad
    inside = (e >= feet[..., None] - x * h_v) & (e <= head[..., None] + x * h_v)
    rho = d[..., None] * np.cos(e) / np.cos(e - pitch_rad)
    column_step = 2.0 * np.pi / sensor.columns
    width = np.maximum(body_width_m + 2.0 * x * h_h * rho, 0.0)
    return np.where(inside, width / (rho * column_step), 0.0).sum(axis=-1)


@dataclass(frozen=True)
class Silhouette:
    """A body's outline seen along a horizontal direction: ``area_m2`` (orthographic), vertical
    extent ``bottom_m``..``top_m`` (world z); ``width_m`` = area / height (mean width)."""

    area_m2: float
    bottom_m: float
    top_m: float

    @property
    def height_m(self) -> float:
        return self.top_m - self.bottom_m

    @property
    def width_m(self) -> float:
        return self.area_m2 / self.height_m


def silhouette(vertices: np.ndarray, faces: np.ndarray, view_xy: np.ndarray, pixel_m: float = 0.01) -> Silhouette:
    """Orthographic silhouette of a mesh (world z-up, metres) seen along the horizontal direction
    ``view_xy`` (from the viewer towards the body): parallel rays on a ``pixel_m`` grid in the
    vertical plane normal to the view; area = hit rays x pixel area."""
    v = np.asarray(vertices, dtype=np.float64)
    u = np.asarray(view_xy, dtype=np.float64)[:2]
    u = u / np.linalg.norm(u)
    fwd = np.array([u[0], u[1], 0.0])
    side = np.array([-u[1], u[0], 0.0])
    s = v @ side
    depth = v @ fwd
    z = v[:, 2]
    ss = np.arange(s.min(), s.max() + pixel_m, pixel_m) + 0.5 * pixel_m
    zz = np.arange(z.min(), z.max() + pixel_m, pixel_m) + 0.5 * pixel_m
    gs, gz = np.meshgrid(ss, zz, indexing="ij")
    start = depth.min() - 1.0
    origins = gs.reshape(-1, 1) * side + gz.reshape(-1, 1) * np.array([0.0, 0.0, 1.0]) + start * fwd
    dirs = np.broadcast_to(fwd, origins.shape)
    caster = make_raycaster()
    caster.add_mesh("body", v, faces)
    hits = caster.cast(np.ascontiguousarray(origins), np.ascontiguousarray(dirs),
                       t_max=float(depth.max() - start + 1.0))
    area = float(np.count_nonzero(hits.geom_id >= 0)) * pixel_m * pixel_m
    return Silhouette(area_m2=area, bottom_m=float(z.min()), top_m=float(z.max()))


def fit_power_law(distance_m: np.ndarray, counts: np.ndarray) -> tuple[float, float]:
    """Least-squares fit counts = a * d^-k in log-log over positive counts; returns (k, a)."""
    d = np.asarray(distance_m, dtype=np.float64)
    c = np.asarray(counts, dtype=np.float64)
    ok = (c > 0) & (d > 0)
    if ok.sum() < 2:
        return float("nan"), float("nan")
    slope, intercept = np.polyfit(np.log(d[ok]), np.log(c[ok]), 1)
    return float(-slope), float(np.exp(intercept))
