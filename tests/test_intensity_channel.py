"""What a point's intensity reports (``intensity_channel``, simlidar.sensor.returns): a flat
Lambertian wall of known reflectivity at normal incidence, at several ranges, against the closed
forms (calibrated reflectivity = reflectivity x |cos|, whatever the range; signal and energy fall
as r^-k beyond r_ref); the weak drop, the ranges and the labels do not depend on the channel, on
every returns path; an Ouster sensor file selecting SIGNAL changes only the intensities; hdl-64e
people report a reflectivity without the raw energy's range trend."""

from __future__ import annotations

import numpy as np
import pytest

from simlidar.errors import SimlidarError
from simlidar.scene import SEMANTIC_CLASSES, Scene, SceneMesh
from simlidar.sensor import load_sensor, with_overrides
from simlidar.sensor.config import sensor_mapping
from simlidar.simulate.scene_scan import cast_static
from simlidar.simulate.sweep import simulate_sweep

REFLECTIVITY = 0.6
RANGES = (5.0, 15.0, 30.0, 60.0)  # below and beyond r_ref = 10 m


def _wall(d: float, reflectivity: float = REFLECTIVITY) -> Scene:
    """A wall facing the sensor at x = d (40 m wide, 20 m high: every forward ray of +-15 deg hits it)."""
    v = np.array([[d, -40.0, -10.0], [d, 40.0, -10.0], [d, 40.0, 10.0], [d, -40.0, 10.0]])
    mesh = SceneMesh("wall", v, np.array([[0, 1, 2], [0, 2, 3]], np.int32), "wall", SEMANTIC_CLASSES["wall"], reflectivity)
    return Scene("wall", [mesh], (0.0, 0.0, 0.0, 0.0, 0.0, 0.0), (5.0, 20.0), (-np.pi, np.pi))


def _near_normal(pts) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The wall points within 10 deg of the normal: (intensity, |cos incidence| from the point's
    direction, true range d / cos), float64. The direction does not carry the range noise."""
    xyz = np.stack([pts["x"], pts["y"], pts["z"]], axis=1).astype(np.float64)
    cos = xyz[:, 0] / np.linalg.norm(xyz, axis=1)
    keep = cos > np.cos(np.radians(10.0))
    return pts["intensity"][keep].astype(np.float64), cos[keep], keep


def _sweep(sensor, scene, bodies=(), seed=0):
    return simulate_sweep(cast_static(sensor, scene), list(bodies), 0.0, np.random.default_rng(seed))


def test_reflectivity_reports_the_surface_at_every_range_and_signal_falls_as_r_to_the_k():
    """vlp-16 (noise and drops on): the calibrated reflectivity is the wall's reflectivity x |cos|
    (computed from the true range: the range noise does not reach it), the same at 5 m and at 60 m;
    the signal channel is its counts scale x the raw energy, reflectivity x |cos| x min(1, (10 / r)^2)."""
    velodyne = load_sensor("vlp-16")
    assert (velodyne.return_model.intensity_channel, velodyne.return_model.intensity_scale) == ("reflectivity", 1.0)
    signal = with_overrides(velodyne, return_model={"intensity_channel": "signal", "intensity_scale": 1000.0})
    medians = {}
    for d in RANGES:
        refl, cos, _ = _near_normal(_sweep(velodyne, _wall(d)))
        assert len(refl) > 100
        np.testing.assert_allclose(refl, REFLECTIVITY * cos, rtol=1e-5)
        counts, cos_s, _ = _near_normal(_sweep(signal, _wall(d)))
        true_r = d / cos_s
        np.testing.assert_allclose(counts, 1000.0 * REFLECTIVITY * cos_s * np.minimum(1.0, (10.0 / true_r) ** 2), rtol=1e-5)
        medians[d] = (np.median(refl), np.median(counts))
    refl_medians = np.array([m[0] for m in medians.values()])
    assert np.ptp(refl_medians) < 0.01 * REFLECTIVITY and abs(refl_medians.mean() - REFLECTIVITY) < 0.02
    assert medians[15.0][1] / medians[30.0][1] == pytest.approx(4.0, rel=0.02)  # r^-2 beyond r_ref
    assert medians[30.0][1] / medians[60.0][1] == pytest.approx(4.0, rel=0.02)
    assert medians[5.0][1] == pytest.approx(1000.0 * REFLECTIVITY, rel=0.01)  # no fall-off within r_ref


def test_reflectivity_is_clipped_to_the_diffuse_range_and_carries_the_scale():
    """intensity_scale: 100 (Velodyne's byte as nuScenes stores it): a 0.6 wall reads ~60; a white
    wall at normal incidence reads at most 100 (a 100 % diffuse target), never above."""
    byte = load_sensor("hdl-32e", beam={"model": "thin"}, yaml_overrides={"intensity_scale": 100.0}).noiseless()
    refl, cos, _ = _near_normal(_sweep(byte, _wall(20.0)))
    np.testing.assert_allclose(refl, 100.0 * REFLECTIVITY * cos, rtol=1e-5)
    white, _, _ = _near_normal(_sweep(byte, _wall(20.0, reflectivity=1.0)))
    assert white.max() <= 100.0 and white.max() > 99.0


def _person_before_wall():
    from simlidar.simulate.people import standing_person

    scene = Scene("wall", _wall(11.0).meshes, (0.0, 0.0, 1.0, 0.0, 0.0, 0.0), (5.0, 20.0), (-np.pi, np.pi))
    return scene, [standing_person(scene, 8.0)]


@pytest.mark.parametrize("beam, returns", [
    ("thin", {"mode": "strongest"}),                                   # one thin ray, one slot: per-hit weak drop
    ("edge", {"mode": "strongest"}),                                   # the beam-edge model: two entries per pulse
    ({"divergence_mrad": [8.0, 8.0], "subrays": 7}, {"mode": "dual"}),  # the sub-ray waveform, two slots
])  # fmt: skip
def test_the_weak_drop_ranges_and_labels_do_not_depend_on_the_channel(beam, returns):
    """A person 3 m before a wall, the preset's weak drop and noise on, one seed: every returns path
    keeps the same points (valid mask), ranges and labels bit for bit whatever the channel; only
    the intensity differs, and reflectivity x fall-off(true range) is the energy."""
    scene, bodies = _person_before_wall()
    base = load_sensor("vlp-16", yaml_overrides={"beam": beam, "returns": returns})
    assert base.return_model.weak_drop_intensity > 0 and base.return_model.noise_sigma_a_m > 0
    out = {ch: _sweep(with_overrides(base, return_model={"intensity_channel": ch}), scene, bodies, seed=3)
           for ch in ("reflectivity", "signal", "energy")}
    ref = out["energy"]
    assert (ref["instance"] == 1).sum() > 20
    for ch, pts in out.items():
        assert pts.fields.keys() == ref.fields.keys()
        for k in ref.fields:
            if k != "intensity":
                assert pts[k].tobytes() == ref[k].tobytes(), (ch, k)
    np.testing.assert_array_equal(out["signal"]["intensity"], ref["intensity"])  # signal at scale 1 = the energy
    refl = out["reflectivity"]["intensity"].astype(np.float64)
    assert refl.max() <= 1.0 and (refl >= ref["intensity"]).all()
    far = ref["range"] > 10.2  # beyond r_ref, by more than the noise: the channels differ
    assert (refl[far] > 1.1 * ref["intensity"][far]).mean() > 0.9


def test_an_ouster_file_selecting_signal_changes_only_the_intensities(tmp_path):
    """``base: os1-64`` with ``intensity_channel: signal``: the same sensor but for the two intensity
    fields, the same points, ranges and labels, and the intensity = the counts scale x the raw energy."""
    f = tmp_path / "os1-64-signal.yaml"
    f.write_text("base: os1-64\nintensity_channel: signal\nintensity_scale: 2000.0\n")
    preset, signal = load_sensor("os1-64"), load_sensor(f)
    assert preset.return_model.intensity_channel == "reflectivity"
    a, b = sensor_mapping(preset), sensor_mapping(signal)
    assert {k for k in a if a[k] != b[k]} == {"name", "intensity_channel", "intensity_scale"}
    scene = _wall(30.0)
    pa, pb = _sweep(preset, scene, seed=5), _sweep(signal, scene, seed=5)
    for k in pa.fields:
        if k != "intensity":
            assert pa[k].tobytes() == pb[k].tobytes(), k
    energy = pa["intensity"].astype(np.float64) * np.minimum(1.0, (10.0 / pa["range"].astype(np.float64)) ** 2)
    np.testing.assert_allclose(pb["intensity"], 2000.0 * energy, rtol=0.02)  # measured vs true range: the noise
    counts, cos, _ = _near_normal(pb)
    assert np.median(counts) == pytest.approx(2000.0 * REFLECTIVITY * (10.0 / 30.0) ** 2, rel=0.05)  # at normal incidence


@pytest.mark.parametrize("override, key", [
    ({"intensity_channel": "energy", "intensity_scale": 100.0}, "intensity_scale"),
    ({"intensity_channel": "calibrated"}, "intensity_channel"),
    ({"intensity_scale": 0.0}, "intensity_scale"),
])  # fmt: skip
def test_bad_intensity_fields_are_named(override, key):
    with pytest.raises(SimlidarError, match=key):
        load_sensor("vlp-16", yaml_overrides=override)


def test_hdl64e_people_report_a_reflectivity_without_the_range_trend():
    """``simlidar scan --sensor hdl-64e`` (the scan command's person and simulator, in process), the
    mean body (reflectivity 0.5, unclothed) at 9, 18, 25 and 34 m in the open field: the person's
    intensity medians stay within a factor 0.6-1.6 of the 9 m one, at most what its reflectivity
    reads through the preset's response (scale x 0.5^gamma) and above 0.2 (KITTI's people: 0.23-0.42,
    clothed); the raw energy falls about as r^-2 (the 34 m / 9 m ratio near (9 / 34)^2 = 0.07), and
    within r_ref the reflectivity is the energy through the response."""
    from simlidar.cli.scan import scan_person
    from simlidar.scene import load_scene
    from simlidar.simulate.simulator import Simulator

    scene = load_scene("open-field")
    medians = {}
    for channel in ("reflectivity", "energy"):
        sensor = load_sensor("hdl-64e", yaml_overrides=None if channel == "reflectivity" else
                             {"intensity_channel": channel, "intensity_scale": 1.0, "intensity_gamma": 1.0})
        sim = Simulator(sensor, scene, None)
        static = sim.scan(0.0)
        for d in (9.0, 18.0, 25.0, 34.0):
            pts = sim.sweep([scan_person(scene, d, "mean", 0)], 0.0, np.random.default_rng(0), scan=static)
            person = pts["label"] == SEMANTIC_CLASSES["person"]
            assert person.sum() >= 20, (d, person.sum())
            if channel == "reflectivity":
                rm = sensor.return_model
                assert pts["intensity"][person].max() <= rm.intensity_scale * 0.5**rm.intensity_gamma * 1.01
            medians[channel, d] = float(np.median(pts["intensity"][person]))
    refl = np.array([medians["reflectivity", d] for d in (9.0, 18.0, 25.0, 34.0)])
    top = load_sensor("hdl-64e").return_model
    assert 0.6 <= refl[-1] / refl[0] <= 1.6 and np.all((refl > 0.2) & (refl < top.intensity_scale * 0.5**top.intensity_gamma)), refl
    assert medians["energy", 34.0] / medians["energy", 9.0] < 0.15
    rm = load_sensor("hdl-64e").return_model
    assert rm.intensity_scale * medians["energy", 9.0] ** rm.intensity_gamma == pytest.approx(medians["reflectivity", 9.0], rel=0.05)


def test_a_response_exponent_reads_as_calibrate_applies_it_after_the_fact():
    """The same sweep with ``intensity_gamma`` 0.5 reports what ``calibrate.respond`` makes of the
    linear sweep's intensities (the response is the channel's last step: the same points, the
    same draws); a response on a signal channel is refused in one line."""
    from simlidar.errors import SimlidarError
    from simlidar.fidelity.calibrate import respond
    from simlidar.scene import load_scene
    from simlidar.sensor import load_sensor
    from simlidar.sensor.config import with_overrides
    from simlidar.simulate.people import standing_person
    from simlidar.simulate.simulator import Simulator

    linear = load_sensor("hdl-64e", columns=512)
    curved = with_overrides(linear, return_model={"intensity_gamma": 0.5})
    scene = load_scene("open-field")
    person = standing_person(scene, 15.0)
    a, b = (Simulator(s, scene).sweep([person], 0.0, np.random.default_rng(3)) for s in (linear, curved))
    assert np.array_equal(a.xyz, b.xyz) and len(a.xyz) > 100
    np.testing.assert_allclose(b["intensity"], respond(linear, a["intensity"], (0.5, 1.0)), rtol=2e-6, atol=1e-7)
    assert not np.allclose(a["intensity"], b["intensity"])
    with pytest.raises(SimlidarError, match="intensity_gamma"):
        with_overrides(linear, return_model={"intensity_gamma": 0.5, "intensity_channel": "signal"})
