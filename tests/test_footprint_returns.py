"""Beam footprint and waveform returns (simlidar.sensor.footprint, simlidar.sensor.waveform), against
independent computations: a plate in front of a wall seen by a level sensor with noise off (ray-plane
intersections, the edge's angular position and the footprint's radius), Gaussian beam powers by
numerical integration, the generator's draw count, thin-ray sweeps of each sub-ray grid for people,
and the default (one sub-ray, strongest) bit for bit."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from simlidar.scene import SEMANTIC_CLASSES, Scene, SceneMesh
from simlidar.sensor import load_sensor, sensor_to_yaml, with_overrides
from simlidar.sensor.footprint import footprint, subray_sensors, unit_pattern
from simlidar.sensor.rays import sweep_rays
from simlidar.sensor.returns import return_intensity
from simlidar.sensor.waveform import pulse_returns
from simlidar.simulate.scene_scan import cast_static
from simlidar.simulate.sweep import simulate_sweep

D_PLATE, HALF_PLATE = 10.0, 1.0  # the plate: x = 10 m, |y| <= 1 m, |z| <= 1 m
DIV = 0.02  # 20 mrad FWHM: the footprint's half-maximum radius R = 10 mrad (about 6.5 columns of 4096)
EDGE_MARGIN = 2e-5  # rad: pulses with a sub-ray this close to an edge may fall either way (first-order geometry)


def _rect(name: str, x: float, half_y: float, half_z: float, semantic: str) -> SceneMesh:
    v = np.array([[x, -half_y, -half_z], [x, half_y, -half_z], [x, half_y, half_z], [x, -half_y, half_z]], float)
    return SceneMesh(name, v, np.array([[0, 1, 2], [0, 2, 3]], np.int32), semantic, SEMANTIC_CLASSES[semantic], 0.5)


def _plate_scene(d_wall: float) -> Scene:
    """The plate (geometry 0) in front of a wall (geometry 1) at x = d_wall; sensor level at the origin."""
    meshes = [_rect("plate", D_PLATE, HALF_PLATE, 1.0, "prop"), _rect("wall", d_wall, 40.0, 10.0, "wall")]
    return Scene("plate", meshes, (0.0, 0.0, 0.0, 0.0, 0.0, 0.0), (12.0, 28.0), (-np.pi, np.pi))


def _sensor(**kw):
    """9 lasers over +-2 deg (the plate covers them all: no horizontal edge), 4096 columns, noise off."""
    n = 9
    quiet = load_sensor("vlp-16").noiseless()
    base = with_overrides(quiet, elevation_rad=np.radians(np.linspace(-2.0, 2.0, n)), azimuth_offset_rad=np.zeros(n),
                          firing_offset_s=np.zeros(n), columns=4096, start_azimuth_rad=np.pi, beam={"model": "thin"},
                          return_model={"min_range_m": 0.5})
    return with_overrides(base, **kw) if kw else base


def _axes(sensor) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each pulse's azimuth and elevation (C*L,) and unit axis (C*L,3), from the encoder formula
    (cw from 180 deg, offsets 0), index column * L + laser."""
    c = np.repeat(np.arange(sensor.columns), sensor.num_beams)
    az = np.pi - 2.0 * np.pi * c / sensor.columns
    el = np.tile(sensor.elevation_rad, sensor.columns)
    return az, el, np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)], axis=1)


def _subray_dirs(sensor, az, el) -> np.ndarray:
    """(P,N,3) sub-ray directions: each pulse's axis turned by the angle |(dh, dv)| towards
    dh along the horizontal tangent and dv along the vertical one (an exact rotation in the beam's frame)."""
    off = footprint(sensor).offsets_rad
    u0 = np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)], axis=1)[:, None]
    e_h = np.stack([-np.sin(az), np.cos(az), np.zeros_like(az)], axis=1)[:, None]
    e_v = np.stack([-np.sin(el) * np.cos(az), -np.sin(el) * np.sin(az), np.cos(el)], axis=1)[:, None]
    theta = np.hypot(off[:, 0], off[:, 1])[None, :, None]
    side = np.where(theta > 0, (off[None, :, :1] * e_h + off[None, :, 1:] * e_v) / np.where(theta > 0, theta, 1), 0)
    return np.cos(theta) * u0 + np.sin(theta) * side


def _analytic(sensor, d_wall: float):
    """Per pulse (index column * L + laser; meaningful where it points forward): its axis, its sub-ray
    hits (on the plate?, range, energy w * refl * |cos| * fall-off), whether its footprint straddles
    an edge (from the edge geometry), whether a sub-ray lies too close to an edge to tell, and whether
    it points near the plate (|azimuth| < 0.3 rad: the wall's sub-ray hits spread over less than 0.1 m)."""
    az, el, u = _axes(sensor)
    d = _subray_dirs(sensor, az, el)
    with np.errstate(divide="ignore", invalid="ignore"):
        y_at_plate = D_PLATE * d[..., 1] / d[..., 0]
        on_plate = (np.abs(y_at_plate) < HALF_PLATE) & (d[..., 0] > 0)
        r = np.where(on_plate, D_PLATE, d_wall) / d[..., 0]
        energy = footprint(sensor).weights * 0.5 * np.abs(d[..., 0]) * np.minimum(1.0, (10.0 / r) ** 2)
    # the footprint straddles an edge iff the axis lies within R (the outer ring's radius) of the edge's
    # plane (the plane through the sensor and the vertical edge y = +-1 at x = 10), in front
    radius = _outer_radius(sensor)
    alpha = np.arctan2(HALF_PLATE, D_PLATE)
    dist = np.stack([np.arcsin(np.abs(u[:, 1] * np.cos(a) - u[:, 0] * np.sin(a))) for a in (alpha, -alpha)]).min(0)
    straddle = (dist < radius) & (u[:, 0] > 0)
    border = (np.abs(dist - radius) < EDGE_MARGIN) | (np.abs(np.abs(y_at_plate) - HALF_PLATE) < EDGE_MARGIN * D_PLATE).any(1)
    return u, on_plate, r, energy, straddle, border | (np.abs(az) > 0.3)


def _outer_radius(sensor) -> float:
    """The footprint's outer ring radius (rad; the pattern is circular for equal divergences)."""
    return float(np.hypot(*footprint(sensor).offsets_rad.T).max())


def _pulses(pts, sensor) -> np.ndarray:
    return pts["column"].astype(np.int64) * sensor.num_beams + pts["laser"]


def test_thin_rays_put_no_point_between_plate_and_wall():
    sensor = _sensor()
    pts = simulate_sweep(cast_static(sensor, _plate_scene(12.0)), [], 0.0, np.random.default_rng(0))
    _, _, u = _axes(sensor)
    ux = u[_pulses(pts, sensor), 0]
    r = pts["range"].astype(np.float64)
    to_plate, to_wall = np.abs(r - D_PLATE / ux), np.abs(r - 12.0 / ux)
    assert np.minimum(to_plate, to_wall).max() < 1e-4
    assert (to_plate < 1e-4).sum() > 1000 and (to_wall < 1e-4).sum() > 1000
    assert "return_index" not in pts.fields and "mixed" not in pts.fields


@pytest.mark.parametrize("mode", ["strongest", "dual", "last"])
def test_footprint_straddling_an_edge_separated_beyond_the_range_resolution(mode):
    """Wall 2 m behind the plate (resolution 1 m): straddling pulses see two surfaces, never in between."""
    sensor = _sensor(beam={"divergence_rad": (DIV, DIV), "subrays": 7}, return_model={"mode": mode, "range_resolution_m": 1.0})
    pts = simulate_sweep(cast_static(sensor, _plate_scene(12.0)), [], 0.0, np.random.default_rng(0))
    u, on_plate, r_sub, energy, straddle, border = _analytic(sensor, 12.0)
    pulse = _pulses(pts, sensor)
    keep = ~border[pulse]
    pulse = pulse[keep]
    r, ret_index, geom = pts["range"][keep].astype(np.float64), pts["return_index"][keep], pts["geom_id"][keep]
    with np.errstate(invalid="ignore"):  # each surface's return: the energy-weighted mean of its sub-ray hits
        rp = ((energy * r_sub * on_plate).sum(1) / (energy * on_plate).sum(1))[pulse]
        rw = ((energy * r_sub * ~on_plate).sum(1) / (energy * ~on_plate).sum(1))[pulse]
    on_p = np.abs(r - rp) < 2e-4
    assert (on_p | (np.abs(r - rw) < 2e-4)).all()  # no mixed-pixel range: the two are beyond the resolution
    assert np.all(rw[~on_p] - D_PLATE / u[pulse[~on_p], 0] > 1.9)  # and not the plate's
    assert not pts["mixed"].any()
    np.testing.assert_array_equal(geom, np.where(on_p, 0, 1))  # labels: the surface of that return
    two = pulse[ret_index == 1]
    if mode == "dual":  # both surfaces for every straddling pulse: the nearer (plate) first
        assert set(two.tolist()) == set(np.flatnonzero(straddle & ~border))
        first = pulse[ret_index == 0]
        assert np.isin(two, first).all()
        assert on_p[ret_index == 0][np.isin(first, two)].all() and not on_p[ret_index == 1].any()
        # the share of straddling pulses: per laser, 2 edges x 2R / (column step x cos elevation), +-1 column per edge
        second = _pulses(pts, sensor)[pts["return_index"] == 1]  # every pulse near the plate, borderline ones too
        az_second = np.pi - 2 * np.pi * (second // sensor.num_beams) / sensor.columns
        laser = second[np.abs(np.angle(np.exp(1j * az_second))) < 0.3] % sensor.num_beams  # (far out, the slanted wall spreads)
        step = 2 * np.pi / sensor.columns
        expect = 2 * 2 * _outer_radius(sensor) / (step * np.cos(sensor.elevation_rad))
        counts = np.bincount(laser, minlength=sensor.num_beams)
        assert np.all(np.abs(counts - expect) <= 2), (counts, expect)
    else:
        assert len(two) == 0 and len(np.unique(pulse)) == len(pulse)
        clean = straddle[pulse]
        if mode == "last":  # the wall, behind
            assert clean.sum() > 100 and not on_p[clean].any()
        else:  # the surface with more energy, from the analytic sub-ray hits
            want = ((energy * on_plate).sum(1) > (energy * ~on_plate).sum(1))[pulse]
            np.testing.assert_array_equal(on_p[clean], want[clean])
            assert 0 < want[clean].sum() < clean.sum()  # both outcomes occur along the edge


def test_footprint_within_the_range_resolution_gives_the_mixed_pixel():
    """Wall 0.5 m behind the plate (resolution 1 m): a straddling pulse reports one return whose range is
    the energy-weighted mean of its sub-ray hits, in between the two surfaces, flagged mixed."""
    d_wall = 10.5
    sensor = _sensor(beam={"divergence_rad": (DIV, DIV), "subrays": 7}, return_model={"mode": "strongest", "range_resolution_m": 1.0})
    pts = simulate_sweep(cast_static(sensor, _plate_scene(d_wall)), [], 0.0, np.random.default_rng(0))
    u, on_plate, r_sub, energy, straddle, border = _analytic(sensor, d_wall)
    i = _pulses(pts, sensor)
    clean = ~border[i]
    assert np.array_equal(pts["mixed"][clean].astype(bool), straddle[i][clean])
    with np.errstate(invalid="ignore"):
        expect_r = (energy * r_sub).sum(1) / energy.sum(1)
    np.testing.assert_allclose(pts["range"][clean], expect_r[i][clean], rtol=0, atol=2e-4)
    # the preset's calibrated reflectivity: the summed energy with the fall-off at the return's range undone
    reflectivity = np.minimum(1.0, energy.sum(1) / np.minimum(1.0, (10.0 / expect_r) ** 2))
    np.testing.assert_allclose(pts["intensity"][clean], reflectivity[i][clean], rtol=1e-5)
    mixed = pts["mixed"].astype(bool)
    r, ux = pts["range"].astype(np.float64), u[i, 0]
    assert mixed.sum() > 50
    assert np.all((r[mixed] > D_PLATE / ux[mixed] + 1e-3) & (r[mixed] < d_wall / ux[mixed] - 1e-3))  # in between
    # labels: the surface with more of the energy
    e_plate = (energy * on_plate).sum(1)[i]
    dominant_plate = e_plate > 0.5 * energy.sum(1)[i]
    np.testing.assert_array_equal(pts["geom_id"][clean & mixed] == 0, dominant_plate[clean & mixed])


def test_gaussian_weights_are_the_beam_power_of_each_cell():
    """Ring by ring, the weights are the power of a Gaussian beam (FWHM 2 in the pattern's units)
    in the ring's annulus, integrated numerically; ring k at radius k D, D = 2.5 / (K + 1/2), the
    outer cell reaching 2.5 half widths into the tails."""
    sigma = 1.0 / np.sqrt(2 * np.log(2))
    for n in (7, 19, 37, 61):
        pos, w = unit_pattern(n)
        k_rings = {7: 1, 19: 2, 37: 3, 61: 4}[n]
        spacing = 2.5 / (k_rings + 0.5)
        rho = np.hypot(pos[:, 0], pos[:, 1])
        assert w.sum() == pytest.approx(1.0, abs=1e-12) and rho.max() == pytest.approx(k_rings * spacing)
        np.testing.assert_allclose(pos.mean(0), 0.0, atol=1e-12)  # symmetric about the axis
        edges = np.r_[0.0, (np.arange(k_rings) + 0.5) * spacing, 12.0]  # beyond 12: 2^-144 of the power
        for k in range(k_rings + 1):
            x = np.linspace(edges[k], edges[k + 1], 400_001)
            power = np.trapezoid(x * np.exp(-x ** 2 / (2 * sigma ** 2)), x) / sigma ** 2
            ring = np.isclose(rho, k * spacing)
            assert ring.sum() == max(1, 6 * k)
            assert w[ring].sum() == pytest.approx(power, abs=1e-8)
    pos, w = unit_pattern(1)
    assert w.tolist() == [1.0] and pos.tolist() == [[0.0, 0.0]]


def test_subray_grids_point_at_their_offsets():
    """Sub-ray j of every ray of a steep table (OS0-128, +-45 deg) lies at the angle |(dh, dv)| from the
    ray, dh counter-clockwise and dv up (dot products of the swept rays)."""
    sensor = with_overrides(load_sensor("os0-128", columns=64), beam={"divergence_rad": (0.02, 0.01), "subrays": 19})
    axis = sweep_rays(sensor).directions
    off = footprint(sensor).offsets_rad
    for s, (dh, dv) in zip(subray_sensors(sensor)[1:], off[1:]):
        d = sweep_rays(s).directions
        angle = np.arccos(np.clip(np.einsum("ij,ij->i", axis, d), -1, 1))
        np.testing.assert_allclose(angle, np.hypot(dh, dv), rtol=0.02)
        up = d[:, 2] - axis[:, 2]
        ccw = np.cross(axis, d)[:, 2]
        assert np.all(np.sign(up[np.abs(up) > 1e-9]) == np.sign(dv)) and np.all(np.sign(ccw[np.abs(ccw) > 1e-9]) == np.sign(dh))


@pytest.mark.parametrize("mode,k", [("strongest", 1), ("dual", 2), ("dual_strongest", 2)])
def test_draws_are_a_fixed_number_per_pulse(mode, k):
    sensor = _sensor(beam={"divergence_rad": (DIV, DIV), "subrays": 7}, return_model={"mode": mode})
    rng = np.random.default_rng(5)
    n_rays, n = 400, 150
    r = rng.uniform(5, 30, 7 * n_rays).astype(np.float32)
    r[rng.random(r.size) < 0.3] = np.inf
    rays = np.sort(rng.choice(np.flatnonzero(np.isfinite(r[:n_rays])), n, replace=False))
    surface = rng.integers(0, 3, r.size)
    a, b = np.random.default_rng(9), np.random.default_rng(9)
    pulse_returns(sensor, r, return_intensity(sensor, r, np.ones(r.size), np.full(r.size, 0.5)), surface, rays, a)
    b.standard_normal(n * k, dtype=np.float32), b.random(n * k, dtype=np.float32), b.random(n * k, dtype=np.float32)
    assert a.bit_generator.state == b.bit_generator.state


def test_a_sweep_that_hits_nothing_draws_nothing():
    for sensor in (_sensor(), _sensor(beam={"divergence_rad": (DIV, DIV), "subrays": 7}, return_model={"mode": "dual"})):
        rng = np.random.default_rng(2)
        state = rng.bit_generator.state
        r = np.full(7 * 10, np.inf, np.float32)
        out = pulse_returns(sensor, r, np.zeros(r.size), np.full(r.size, -1), np.zeros(0, np.int64), rng)
        assert len(out) == 0 and rng.bit_generator.state == state


def test_thin_rays_and_strongest_are_the_thin_model_bit_for_bit():
    """``beam: thin`` over a preset, an explicit thin section (with or without a divergence) and
    returns: {mode: strongest} simulate exactly the same sweep, noise and drops on, with a person,
    and dump without a beam section (the thin-ray files)."""
    from simlidar.scene import load_scene
    from simlidar.simulate.people import standing_person

    scene = load_scene("open-field")
    bodies = [standing_person(scene, 14.0)]
    default = load_sensor("lidarhuman26m", yaml_overrides={"beam": "thin"}, columns=1024)
    assert default.beam.model == "thin" and "beam:" not in sensor_to_yaml(default)
    explicit = [load_sensor("lidarhuman26m", yaml_overrides={"beam": beam, "returns": {"mode": "strongest"}}, columns=1024)
                for beam in ({"model": "thin", "subrays": 1}, {"model": "thin", "divergence_mrad": [8.0, 8.0], "subrays": 1})]
    ref = simulate_sweep(cast_static(default, scene), bodies, 0.05, np.random.default_rng(3))
    assert (ref["instance"] == 1).sum() > 20
    for sensor in explicit:
        assert sensor_to_yaml(sensor) == sensor_to_yaml(default)  # the files' sensor attribute too
        got = simulate_sweep(cast_static(sensor, scene), bodies, 0.05, np.random.default_rng(3))
        assert list(got.fields) == list(ref.fields)
        for k in ref.fields:
            assert got[k].dtype == ref[k].dtype and got[k].tobytes() == ref[k].tobytes(), k


def test_people_seen_by_any_subray_get_their_return():
    """Dual mode, a person 3 m before a wall: the pulses with a person return are exactly those whose
    sub-ray grids, swept one by one as thin rays, hit the person (the people casters per grid)."""
    from simlidar.simulate.people import standing_person

    n = 24
    sensor = with_overrides(load_sensor("vlp-16").noiseless(), elevation_rad=np.radians(np.linspace(-8.0, 6.0, n)),
                            azimuth_offset_rad=np.zeros(n), firing_offset_s=np.zeros(n), columns=2048, start_azimuth_rad=np.pi,
                            beam={"divergence_rad": (0.008, 0.008), "subrays": 7}, return_model={"mode": "dual"})
    scene = Scene("wall", [_rect("wall", 11.0, 40.0, 10.0, "wall")], (0.0, 0.0, 1.0, 0.0, 0.0, 0.0), (5.0, 20.0),
                  (-np.pi, np.pi))  # no ground: the person's sub-ray hits are the only ones within the resolution
    bodies = [standing_person(scene, 8.0)]
    pts = simulate_sweep(cast_static(sensor, scene), bodies, 0.0, np.random.default_rng(0))
    seen = set(_pulses(pts, sensor)[pts["instance"] == 1].tolist())
    per_grid = []
    for s in subray_sensors(sensor):  # thin rays, one grid at a time
        thin = simulate_sweep(cast_static(s, scene), bodies, 0.0, np.random.default_rng(0))
        per_grid.append(set(_pulses(thin, s)[thin["instance"] == 1].tolist()))
    union = set().union(*per_grid)
    assert len(per_grid[0]) > 30 and len(union) > len(per_grid[0])  # the footprint widens the person's silhouette
    assert seen == union
    person = pts["instance"] == 1
    assert (pts["body_part"][person] >= 0).all() and (pts["label"][person] == SEMANTIC_CLASSES["person"]).all()


def test_footprint_sections_merge_with_the_base(tmp_path):
    """A file or an override naming only beam.subrays keeps the preset's datasheet divergence."""
    path = tmp_path / "wide.yaml"
    path.write_text("base: vls-128\nbeam: {subrays: 7}\nreturns: {mode: dual}\n")
    s = load_sensor(path)
    assert (s.beam.subrays, s.return_model.mode, s.return_model.range_resolution_m) == (7, "dual", 1.0)
    assert s.beam.divergence_rad == pytest.approx((3.0e-3, 1.5e-3))
    o = load_sensor("os1-128", yaml_overrides={"beam": {"subrays": 19}})
    assert o.beam.divergence_rad == pytest.approx((3.14e-3, 3.14e-3)) and o.beam.subrays == 19
    dumped = tmp_path / "dumped.yaml"  # the resolved dump carries both sections and loads back
    dumped.write_text(sensor_to_yaml(s))
    back = load_sensor(dumped)
    assert (back.beam.subrays, back.return_model.mode) == (7, "dual") and back.beam.divergence_rad == pytest.approx((3.0e-3, 1.5e-3))


def test_generated_files_carry_return_fields_only_with_a_footprint(tmp_path):
    from simlidar.cli import main
    from simlidar.formats.sequence import SequenceFile
    from simlidar.generate.validate import validate_dataset

    wide = {"preset": "vlp-16", "beam": {"divergence_mrad": [10.0, 10.0], "subrays": 7}, "returns": {"mode": "dual"}}
    for name, entry in (("thin", {"preset": "vlp-16", "beam": "thin"}), ("wide", wide)):
        cfg = {"name": name, "duration_s": 0.1, "sensors": [entry], "scenes": ["patio"], "motions": ["walking"],
               "placements": [{"type": "standing", "distance": 14.0}], "simulation": {"store": "all"}}
        (tmp_path / f"{name}.yaml").write_text(yaml.safe_dump(cfg))
        out = tmp_path / name
        assert main(["generate", str(tmp_path / f"{name}.yaml"), "--out", str(out), "--no-export"]) == 0
        assert validate_dataset(out) == []
        (seq,) = (out / "sequences").glob("*.h5")
        with SequenceFile(seq) as f:
            pts = f.frame(0)
            if name == "thin":
                assert "return_index" not in pts and "mixed" not in pts
            else:
                assert pts["return_index"].dtype == np.uint8 and pts["mixed"].dtype == np.uint8
                assert (pts["return_index"] == 1).sum() > 0 and (pts["mixed"] == 1).sum() > 0
                assert yaml.safe_load(f.attrs["sensor"])["beam"] == {"model": "subrays", **wide["beam"]}


def test_moving_platform_casts_every_subray_grid():
    """A moving platform that stands still (linear, 0 m/s) casts each sub-ray grid per sweep: the same
    returns as the static fast path."""
    from simlidar.platform import PLATFORMS, make_platform
    from simlidar.sensor import world_from_sensor
    from simlidar.simulate.scene_scan import cast_moving, prepare_moving

    sensor = _sensor(beam={"divergence_rad": (DIV, DIV), "subrays": 7}, return_model={"mode": "dual", "range_resolution_m": 1.0})
    scene = _plate_scene(12.0)
    still = make_platform(PLATFORMS.parse({"type": "linear", "speed_mps": 0.0}, "test"), world_from_sensor(scene.sensor_mount))
    moving = cast_moving(prepare_moving(sensor, scene, still), 0.0)
    assert moving.moving and len(moving.subrays) == 6
    a = simulate_sweep(cast_static(sensor, scene), [], 0.0, np.random.default_rng(1))
    b = simulate_sweep(moving, [], 0.0, np.random.default_rng(1))
    for k in ("column", "laser", "return_index", "mixed", "geom_id"):
        np.testing.assert_array_equal(a[k], b[k])
    np.testing.assert_allclose(a["range"], b["range"], rtol=0, atol=1e-5)
    assert (a["return_index"] == 1).sum() > 100


def test_a_footprint_needs_the_rotating_pattern():
    from simlidar.errors import SimlidarError
    from simlidar.sensor import load_sensor

    with pytest.raises(SimlidarError, match="beam: expected a thin ray with the risley pattern"):
        load_sensor("risley-mid40", yaml_overrides={"beam": {"divergence_mrad": [2.0, 2.0], "subrays": 7}})
