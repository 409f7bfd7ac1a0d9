"""The beam's footprint: a diverging beam sampled by N sub-rays (centre + rings), with weights.

A real beam is not a thin ray: it leaves the sensor with a divergence of a few milliradians
(``Sensor.beam.divergence_rad``: horizontal, vertical full width at half maximum, FWHM), so at
20 m its footprint is a few centimetres wide and can fall on a person and the wall behind at
once. ``footprint(sensor)`` samples it with ``sensor.beam.subrays`` sub-rays in a fixed pattern:

- sub-ray 0 is the beam's axis (the thin ray of the one-sub-ray model);
- ring k = 1..K holds 6k sub-rays at angles 2 pi i / (6k) (i = 0..6k-1, angle 0 along the
  scan, counter-clockwise seen from the sensor), at radius k D in units of the half-maximum
  ellipse (semi-axes FWHM_h / 2, FWHM_v / 2), D = ``REACH`` / (K + 1/2): the rings reach into the
  beam's tails, where a surface beyond the half maximum still returns part of the beam;
  N = 1 + 3 K (K + 1): 1, 7, 19, 37, 61 (``SUBRAY_COUNTS``).

Weights: the beam's profile is Gaussian; each sub-ray stands for its cell of the polar grid
(the centre: the disc to radius D / 2; ring k: the annulus (k -/+ 1/2) D, split evenly among
its 6k sub-rays; the last ring's annulus extends to infinity) and weighs the beam power in that
cell. In units of the half-maximum radius the power outside radius a is 2^(-a^2), so the weights
are closed-form and sum to 1. This is the reference for the fast beam-edge model
(``simlidar.raycast.edge``): 61 sub-rays sample the beam to ``REACH`` half widths as it does.

Sub-ray j of a rotating sensor is the same ray grid with every laser's elevation shifted by
dv_j and its azimuth offset by dh_j / cos(elevation) (a horizontal angle dh across the beam is
an azimuth change of dh / cos(elevation), to first order): ``subray_sensors`` returns those
sensors, so the casters see N ordinary (column, laser) grids with the same firing times.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from simlidar.sensor.model import SUBRAY_COUNTS, Sensor

REACH = 2.5  # the outer ring's cell edge, in half widths at half maximum (beam power beyond: 2^-6.25 = 1.3 %)


@dataclass(frozen=True, eq=False)
class Footprint:
    """The sub-rays of one beam, in the beam's frame (rad): ``offsets_rad[j] = (dh, dv)``, dh
    across the beam along the scan (counter-clockwise positive), dv up; ``weights`` (N,) the beam
    power each sub-ray stands for (sums to 1)."""

    offsets_rad: np.ndarray  # (N,2) float64
    weights: np.ndarray      # (N,) float64


def rings(subrays: int) -> int:
    """K, the number of rings of an N-sub-ray footprint (N = 1 + 3 K (K + 1))."""
    if subrays not in SUBRAY_COUNTS:
        raise ValueError(f"subrays must be one of {SUBRAY_COUNTS}, got {subrays!r}")
    return SUBRAY_COUNTS.index(subrays)


def unit_pattern(subrays: int) -> tuple[np.ndarray, np.ndarray]:
    """(N,2) sub-ray positions in units of the half-maximum semi-axes (ring K at radius
    K REACH / (K + 1/2)) and (N,) their Gaussian-beam weights (the centre first, then ring by
    ring, angle 0 first)."""
    k_rings = rings(subrays)
    if k_rings == 0:
        return np.zeros((1, 2)), np.ones(1)
    spacing = REACH / (k_rings + 0.5)
    ks = np.arange(1, k_rings + 1)
    k = np.repeat(ks, 6 * ks)  # the ring of each ring sub-ray
    i = np.concatenate([np.arange(6 * n) for n in ks])  # its place on the ring
    phi = 2.0 * np.pi * i / (6 * k)
    rho = k * spacing
    pos = np.concatenate([np.zeros((1, 2)), np.stack([rho * np.cos(phi), rho * np.sin(phi)], axis=1)])
    outside = 2.0 ** -(((np.arange(k_rings + 1) + 0.5) * spacing) ** 2)  # power outside radius (k + 1/2) D
    outside[-1] = 0.0  # the last ring's cell reaches infinity
    inside = np.concatenate([[1.0], outside[:-1]])  # power outside each cell's inner radius
    cell = inside - outside  # the centre disc, then each ring's annulus
    weights = np.concatenate([cell[:1], (cell[1:] / (6 * ks))[k - 1]])
    return pos, weights


def footprint(sensor: Sensor) -> Footprint:
    """The sensor's sub-ray pattern: ``unit_pattern`` scaled by half the divergence (rad)."""
    pos, weights = unit_pattern(sensor.beam.subrays)
    half = 0.5 * np.asarray(sensor.beam.divergence_rad, dtype=np.float64)
    return Footprint(offsets_rad=pos * half, weights=weights)


def subray_sensors(sensor: Sensor) -> list[Sensor]:
    """One thin-ray sensor (``subrays`` 1) per sub-ray: the same grid and timing with elevation + dv_j
    and azimuth offset + dh_j / cos(elevation) per laser (sub-ray 0: the sensor's own table)."""
    fp = footprint(sensor)
    cos_el = np.cos(sensor.elevation_rad)
    one = dataclasses.replace(sensor.beam, subrays=1)
    out = [dataclasses.replace(sensor, beam=one)]
    for dh, dv in fp.offsets_rad[1:]:
        el = sensor.elevation_rad + dv
        az = sensor.azimuth_offset_rad + dh / cos_el
        el.setflags(write=False)
        az.setflags(write=False)
        out.append(dataclasses.replace(sensor, elevation_rad=el, azimuth_offset_rad=az, beam=one))
    return out


def reach_rad(sensor: Sensor) -> float:
    """Largest azimuth offset from its axis at which a beam still returns (rad): the outer
    sub-ray's, the edge model's reach (``REACH`` half widths), 0 for a thin ray."""
    return float(_reach_half_widths(sensor) * 0.5 * sensor.beam.divergence_rad[0] / np.cos(sensor.elevation_rad).min())


def vertical_reach_rad(sensor: Sensor) -> float:
    """Largest elevation offset from its axis at which a beam still returns (rad), as ``reach_rad``."""
    return float(_reach_half_widths(sensor) * 0.5 * sensor.beam.divergence_rad[1])


def _reach_half_widths(sensor: Sensor) -> float:
    """How far from its axis a beam still returns, in half widths (0 for a thin ray): the beam model's."""
    return float(sensor.beam.reach_half_widths)
