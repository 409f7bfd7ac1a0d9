"""The beam-edge model (simlidar.raycast.edge, the presets' default) against the sub-ray reference
(simlidar.sensor.footprint: 61 thin sub-ray grids reaching 2.5 half widths into the beam's tails,
each cast exactly, their returns resolved by the waveform model), on a plate and on a posed body:
the share of each beam on the surface, counts per ring, ranges, and the detection threshold."""

from __future__ import annotations

import numpy as np
import pytest

from simlidar.generate.config import load_generation_config
from simlidar.generate.shard import build_shard, iter_frames
from simlidar.raycast.compiled import cast_angular_compiled
from simlidar.raycast.edge import BeamShape, cast_edges
from simlidar.sensor import load_sensor, sweep_rays, with_overrides
from simlidar.sensor.rays import rotating_grid
from simlidar.sensor.footprint import footprint, subray_sensors

DIV = (3.14e-3, 1.57e-3)  # an elliptical beam, wider than the OS2 table's 3 mrad spacing across the scan


def _plate(distance: float, yaw_deg: float) -> tuple[np.ndarray, np.ndarray]:
    """A 0.6 m x 1.2 m plate centred ``distance`` m ahead (+x) at the sensor's height, turned by
    ``yaw_deg`` about z, facing the sensor (two triangles, counter-clockwise seen from it)."""
    y, z = np.array([-0.3, 0.3, 0.3, -0.3]), np.array([-0.6, -0.6, 0.6, 0.6])
    a = np.radians(yaw_deg)
    x = distance + y * np.sin(a)
    v = np.stack([x, y * np.cos(a), z], axis=1)
    return v[None], np.array([[0, 2, 1], [0, 3, 2]])


def _reference(sensor, verts, faces):
    """Per ray: the covered share of the beam and the power-weighted range, from the 61 sub-ray
    grids cast exactly (thin rays, Moller-Trumbore)."""
    ref = with_overrides(sensor, beam={"model": "subrays", "subrays": 61})
    w = footprint(ref).weights
    n = sensor.columns * sensor.num_beams
    cover, ranged = np.zeros(n), np.zeros(n)
    for j, sub in enumerate(subray_sensors(ref)):
        rays = sweep_rays(sub)
        h = cast_angular_compiled(rotating_grid(sub), np.eye(4), rays.origins.astype(np.float64), rays.directions.astype(np.float64),
                                  verts, faces, np.zeros(n, np.int64))
        cover[h.ray] += w[j]
        ranged[h.ray] += w[j] * h.t
    with np.errstate(invalid="ignore"):
        return cover, ranged / cover


@pytest.mark.parametrize("distance,yaw", [(12.0, 0.0), (20.0, 40.0)])
def test_plate_coverage_counts_per_ring_and_ranges_match_the_subray_reference(distance, yaw):
    sensor = with_overrides(load_sensor("lidarhuman26m"), beam={"divergence_rad": DIV, "model": "edge"})
    verts, faces = _plate(distance, yaw)
    rays = sweep_rays(sensor)
    e = cast_edges(rotating_grid(sensor), np.eye(4), rays.origins.astype(np.float64), rays.directions.astype(np.float64), verts, faces,
                   np.zeros(len(rays.laser), np.int64), BeamShape(DIV))
    cover_ref, range_ref = _reference(sensor, verts, faces)
    cover = np.zeros_like(cover_ref)
    cover[e.ray] = e.coverage
    ring = sensor.ring[np.arange(len(cover)) % sensor.num_beams]
    partial = (cover_ref > 0.02) & (cover_ref < 0.98)
    assert partial.sum() > 40  # the plate's edges cut many beams
    assert np.abs(cover - cover_ref)[cover_ref > 0].mean() < 0.02
    for tau in (0.05, 0.2, 0.5, 0.8):  # a return needs its share above a threshold fraction
        fast, slow = np.bincount(ring[cover >= tau], minlength=128), np.bincount(ring[cover_ref >= tau], minlength=128)
        assert abs(int(fast.sum()) - int(slow.sum())) <= 0.05 * slow.sum()
        big = slow >= 20
        assert np.all(np.abs(fast[big] - slow[big]) <= 0.05 * slow[big] + 1)
    both = np.flatnonzero((cover > 0.05) & (cover_ref > 0.05))
    at = np.searchsorted(e.ray, both)
    assert np.abs(e.range_m[at] - range_ref[both]).max() < 0.01  # well inside the 1 m range resolution


def test_a_plate_seen_edge_on_or_from_behind_covers_nothing():
    sensor = with_overrides(load_sensor("lidarhuman26m"), beam={"divergence_rad": DIV, "model": "edge"})
    verts, faces = _plate(15.0, 0.0)
    rays = sweep_rays(sensor)
    args = (rotating_grid(sensor), np.eye(4), rays.origins.astype(np.float64), rays.directions.astype(np.float64))
    key = np.zeros(len(rays.laser), np.int64)
    assert len(cast_edges(*args, verts, faces, key, BeamShape(DIV))) > 100
    assert len(cast_edges(*args, verts, faces[:, ::-1], key, BeamShape(DIV))) == 0  # its back


def _person_points(beam, distance: float, reflectivity: float = 0.5, threshold: float | None = None,
                   frames: float = 0.4, preset: str = "lidarhuman26m", platform: dict | None = None,
                   scope: str = "people") -> tuple[np.ndarray, np.ndarray]:
    """Points on one walking unclothed person (the open field, noise and random drop off, a hard
    detection threshold): (count per ring summed over the frames, their ranges)."""
    over = {"preset": preset, "beam": beam, "noise_sigma_a_m": 0.0, "noise_sigma_b": 0.0, "drop_prob": 0.0,
            "weak_drop_softness": 0.0, **({"platform": platform} if platform else {})}
    if threshold is not None:
        over["weak_drop_intensity"] = threshold
    cfg = load_generation_config({
        "seed": 2, "duration_s": frames, "sensors": [over], "scenes": ["open-field"], "motions": ["walking"],
        "bodies": {"population": "mean"}, "placements": [{"type": "line", "from": distance - 1.0, "to": distance + 1.0}],
        "simulation": {"scope": scope, "reflectivity": [reflectivity, reflectivity]}}, source="test")
    spec = cfg.shards[0]
    built = build_shard(spec)
    rings, ranges = np.zeros(built[0].num_beams, np.int64), []
    for _, _, pts, _ in iter_frames(spec, built):
        on = pts["instance"] == 1
        np.add.at(rings, pts["ring"][on], 1)
        ranges.append(pts["range"][on])
    return rings, np.concatenate(ranges)


@pytest.mark.parametrize("distance", [12.0, 20.0])
def test_a_posed_body_gets_the_subray_references_points_per_ring(distance):
    fast, r_fast = _person_points("edge", distance)
    ref, r_ref = _person_points({"subrays": 61}, distance)
    thin, _ = _person_points("thin", distance)
    assert fast.sum() > 1.1 * thin.sum()  # the beam's edges add points a thin ray misses
    assert abs(int(fast.sum()) - int(ref.sum())) <= 0.05 * ref.sum()
    assert np.abs(fast - ref).sum() <= 0.05 * ref.sum()  # ring by ring
    assert abs(float(r_fast.mean()) - float(r_ref.mean())) < 0.01


def test_the_detection_threshold_decides_edge_returns_as_the_reference_does():
    """A brighter surface returns from a smaller share of the beam: raising the reflectivity adds
    edge points (a thin ray's count barely moves), in the reference's numbers; a threshold above
    what a full beam on the surface reflects leaves nothing."""
    threshold = 0.02  # 0.2 x (10/12)^2 = 0.139 for a full beam at normal incidence: edges need a share of ~15 %
    counts = {}
    for beam in ("edge", "thin", "ref"):
        b = {"subrays": 61} if beam == "ref" else beam
        counts[beam] = [int(_person_points(b, 12.0, rho, threshold)[0].sum()) for rho in (0.2, 0.8)]
    for rho_i in range(2):
        assert abs(counts["edge"][rho_i] - counts["ref"][rho_i]) <= 0.05 * counts["ref"][rho_i]
    gain_edge = counts["edge"][1] - counts["edge"][0]
    gain_thin = counts["thin"][1] - counts["thin"][0]
    assert gain_edge > 0.1 * counts["edge"][0]
    assert gain_edge > 3 * gain_thin
    assert _person_points("edge", 12.0, 0.2, threshold=0.2)[0].sum() == 0  # above 0.139: no share of the beam suffices


def test_a_moving_sensor_measures_the_beams_edges_as_the_reference_does():
    """People seen from a car at 10 m/s (the any-ray caster, ``cast_edges_any``): points per ring
    within 5 % of the sub-ray reference's (61 grids cast per sweep), more than thin rays give; a
    platform standing still gives the static path's count."""
    car = {"type": "linear", "speed_mps": 10.0}
    fast, r_fast = _person_points("edge", 14.0, preset="vlp-16", platform=car, scope="all", frames=0.3)
    ref, r_ref = _person_points({"subrays": 61}, 14.0, preset="vlp-16", platform=car, scope="all", frames=0.3)
    thin, _ = _person_points("thin", 14.0, preset="vlp-16", platform=car, scope="all", frames=0.3)
    assert fast.sum() > 1.05 * thin.sum()
    assert np.abs(fast - ref).sum() <= 0.05 * ref.sum()
    assert abs(float(r_fast.mean()) - float(r_ref.mean())) < 0.01
    still, _ = _person_points("edge", 14.0, preset="vlp-16", platform={"type": "linear", "speed_mps": 0.0}, scope="all",
                              frames=0.3)
    static, _ = _person_points("edge", 14.0, preset="vlp-16", scope="all", frames=0.3)
    assert abs(int(still.sum()) - int(static.sum())) <= 0.02 * static.sum()


@pytest.mark.parametrize("mode", ["strongest", "last", "dual", "dual_strongest"])
def test_two_entry_returns_are_the_general_waveforms(mode):
    """The edge model's compiled two-entry resolver (the static hit and the person per pulse)
    gives the general waveform path's returns bit for bit: merged within the range resolution,
    separate beyond, every mode, the same draws."""
    from simlidar.sensor.waveform import pulse_returns, two_entry_returns

    rng = np.random.default_rng(1)
    m = 3000
    r = rng.uniform(5, 30, 2 * m)
    r[:m][rng.random(m) < 0.2] = np.inf  # pulses whose static entry is gone (the beam wholly on the person)
    near = rng.random(m) < 0.4
    r[m:][near] = r[:m][near] + rng.uniform(-1.2, 1.2, near.sum())  # within and beyond the 1 m resolution
    r[m:][~np.isfinite(r[m:])] = 12.0
    e = rng.uniform(0, 0.2, 2 * m)
    e[:50] = e[m:m + 50]  # ties of energy
    g = np.r_[rng.integers(0, 3, m), np.full(m, 7)]
    sensor = with_overrides(load_sensor("vlp-16"), return_model={"mode": mode})
    a = pulse_returns(sensor, r, e, g, np.arange(m), np.random.default_rng(3), weights=np.ones(2))
    b = two_entry_returns(sensor, r, e, g, np.random.default_rng(3))
    assert len(a) > 0.9 * m
    for k in ("ray", "source", "range_m", "intensity", "return_index", "mixed"):
        np.testing.assert_array_equal(getattr(a, k), getattr(b, k), err_msg=k)
