"""The realistic population (NHANES 2015-2018 adults, clothed) and ``bodies.population`` of
generation configs: heights against the cited figures, outfits of the catalogue, the default
config's people, ``mean`` as the bodies were before populations, ``paper`` draws unchanged."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from simlidar.body import load_body
from simlidar.body.clothing import OUTFITS
from simlidar.errors import SimlidarError
from simlidar.generate.config import load_generation_config
from simlidar.body.population import (
    PAPER_CLOTHING, POPULATIONS, betas_for_heights, dataset_population, draw_bodies, draw_heights, rest_height,
    shape_generator,
)

# Fryar et al. 2021 (NCHS Vital Health Stat 3(46)), adults 2015-2018: mean height, cm, and the SD
# the population takes (approximate, from the 5th-95th percentiles)
MEN_CM, WOMEN_CM, MEN_SD_CM, WOMEN_SD_CM = 175.4, 161.7, 7.4, 6.8
CONFIG = {
    "name": "pop", "seed": 2, "duration_s": 0.2, "sensors": [{"preset": "vlp-16"}], "scenes": ["open-field"],
    "motions": ["walking"], "placements": [{"type": "standing", "distance": 14.0}], "simulation": {"store": "people"},
}


@pytest.fixture(scope="module")
def body():
    return load_body("open")


def _people(cfg) -> list[dict]:
    return [p for s in cfg.shards for p in s.people]


def test_realistic_heights_follow_nhanes(body):
    """2,000 realistic bodies: their rest heights (the shaped template's extent) are the drawn
    heights to 1 mm, half men and half women, each sex's mean within 0.6 cm and SD within 0.5 cm
    of the cited figures, every height inside [1.45, 2.05] m."""
    pop, n, seed = POPULATIONS["realistic"], 2000, 9
    sex, drawn = draw_heights(pop, n, shape_generator(seed))
    betas = np.stack([b for b, _ in draw_bodies(pop, body, n, seed, np.random.default_rng(seed), clothing=())])
    h = rest_height(body, betas) * 100.0  # cm
    np.testing.assert_allclose(h, drawn * 100.0, atol=0.1)
    assert 0.45 < (sex == 0).mean() < 0.55
    for k, mean, sd in ((0, MEN_CM, MEN_SD_CM), (1, WOMEN_CM, WOMEN_SD_CM)):
        assert abs(h[sex == k].mean() - mean) < 0.6, (k, h[sex == k].mean())
        assert abs(h[sex == k].std() - sd) < 0.5, (k, h[sex == k].std())
    assert h.min() >= 145.0 - 0.1 and h.max() <= 205.0 + 0.1
    assert np.abs(betas[:, 1:].std(0) - 1.0).max() < 0.1  # builds: betas 2..K ~ N(0, 1)


def test_realistic_bodies_wear_outfits_of_the_catalogue(body):
    """Every realistic body is clothed: an outfit of the catalogue (over 300 bodies, every one of
    them), each garment's reflectivity inside the outfit's band."""
    people = draw_bodies(POPULATIONS["realistic"], body, 300, 0, np.random.default_rng(0))
    assert all(c is not None and c["outfit"] in OUTFITS for _, c in people)
    assert {c["outfit"] for _, c in people} == set(OUTFITS)
    for _, c in people:
        bands = OUTFITS[c["outfit"]].garments
        assert set(c["reflectivity"]) == set(bands)
        assert all(bands[g][0] <= r <= bands[g][1] for g, r in c["reflectivity"].items())


def test_paper_and_mean_draw_as_before(body):
    """``paper`` draws what it always drew (an independent reimplementation of its first release:
    N(1.72, 0.07) heights then N(0, 1) builds from one generator, outfits per (seed, body));
    ``mean``: body 1 zero, the others N(0, 1) from the sweep's generator."""
    k, seed = body.num_betas, 5
    own = np.random.default_rng([seed, 0xB0D1E5])
    heights = own.normal(1.72, 0.07, 13)
    expected = betas_for_heights(body, heights, own.normal(0.0, 1.0, (13, k)))
    people = draw_bodies(POPULATIONS["paper"], body, 13, seed, np.random.default_rng(seed))
    np.testing.assert_array_equal(np.stack([b for b, _ in people]), expected)
    assert all(c["outfit"] in PAPER_CLOTHING for _, c in people)
    rng = np.random.default_rng(seed)
    expected = np.stack([np.zeros(k), rng.normal(0.0, 1.0, k), rng.normal(0.0, 1.0, k)])
    people = draw_bodies(POPULATIONS["mean"], body, 3, seed, np.random.default_rng(seed))
    np.testing.assert_array_equal(np.stack([b for b, _ in people]), expected)
    assert all(c is None for _, c in people)


def test_sweep_distance_defaults_to_realistic():
    """Every preset without a dataset population sweeps the realistic population by default."""
    assert dataset_population("lidarhuman26m") == "paper"
    assert {dataset_population(s) for s in ("os1-64", "vlp-16", "hdl-64e", "my/sensor.yaml")} == {"realistic"}
    assert POPULATIONS["realistic"].motions == POPULATIONS["paper"].motions


def test_a_config_without_bodies_has_clothed_realistic_people(body):
    """No ``bodies``: realistic people, each in an outfit of the catalogue, their heights those of
    the population's draw (not the mean shape's), recorded as ``population: realistic``."""
    cfg = load_generation_config({**CONFIG, "repeats": 2})
    assert cfg.raw["bodies"]["population"] == "realistic" and "clothing" not in cfg.raw["bodies"]
    assert all(p["clothing"]["outfit"] in OUTFITS for p in _people(cfg))
    many = load_generation_config({**CONFIG, "bodies": {"count": 6}})
    betas = np.array([p["betas"] for p in _people(many)])
    h = rest_height(body, betas)
    mean_h = rest_height(body, np.zeros((1, body.num_betas)))[0]
    assert np.all(np.abs(h - mean_h) > 1e-3) and len(np.unique(np.round(h, 4))) == 6
    assert np.all((h > 1.45 - 1e-3) & (h < 2.05 + 1e-3))
    expected = draw_bodies(POPULATIONS["realistic"], body, 6, CONFIG["seed"], np.random.default_rng(0), clothing=())
    np.testing.assert_allclose(betas, np.stack([b for b, _ in expected]), atol=1e-6)  # the sweeps' draw, rounded


def test_population_mean_is_the_bodies_of_before():
    """``population: mean``: betas N(0, sigma) from the master seed with body 0 the mean shape
    (the formula before populations, reimplemented), unclothed, and the canonical dict without
    ``population`` (the config's hash as before); ``clothing: none`` recorded as before (absent)."""
    seed, count, sigma = 7, 4, 0.8
    cfg = load_generation_config({**CONFIG, "seed": seed, "bodies": {"population": "mean", "count": count, "sigma": sigma}})
    rng = np.random.default_rng([seed, 0xB0D1E5])
    old = rng.normal(0.0, sigma, size=(count, 10))
    old[0] = 0.0
    assert {p["body"]: p["betas"] for p in _people(cfg)} == dict(enumerate(np.round(old, 6).tolist()))
    assert all("clothing" not in p for p in _people(cfg))
    assert set(cfg.raw["bodies"]) == {"model", "count", "betas", "sigma"}
    none = load_generation_config({**CONFIG, "seed": seed, "bodies": {"population": "mean", "count": count, "sigma": sigma,
                                                                      "clothing": "none"}})
    assert none.raw == cfg.raw and none.config_hash == cfg.config_hash


def test_clothing_none_and_explicit_betas_with_a_population():
    """``clothing: none`` undresses a realistic population (and is recorded: another hash than
    unset); ``clothing: [...]`` replaces its outfits; explicit ``betas`` are used as written,
    dressed from the population."""
    plain = load_generation_config(CONFIG)
    bare = load_generation_config({**CONFIG, "bodies": {"clothing": "none"}})
    assert all("clothing" not in p for p in _people(bare)) and bare.raw["bodies"]["clothing"] == "none"
    assert bare.config_hash != plain.config_hash
    assert [p["betas"] for p in _people(bare)] == [p["betas"] for p in _people(plain)]
    coats = load_generation_config({**CONFIG, "repeats": 3, "bodies": {"clothing": ["dark_coat"]}})
    assert {p["clothing"]["outfit"] for p in _people(coats)} == {"dark_coat"}
    given = load_generation_config({**CONFIG, "bodies": {"population": "paper", "betas": [[0.5, -1.0]]}})
    assert [p["betas"] for p in _people(given)] == [[0.5, -1.0] + [0.0] * 8]
    assert all(p["clothing"]["outfit"] in PAPER_CLOTHING for p in _people(given))


def test_a_bad_population_is_one_line_naming_the_field():
    bad = copy.deepcopy(CONFIG)
    bad["bodies"] = {"population": "tall"}
    with pytest.raises(SimlidarError) as e:
        load_generation_config(bad)
    assert "\n" not in str(e.value) and "bodies.population" in str(e.value) and "'realistic'" in str(e.value)


def test_scan_draws_its_person_from_the_population(tmp_path):
    """`simlidar scan --person-distance`: a realistic person by default (another body than the
    mean shape's, so other points), `--population mean` the mean shape; a bad name is refused."""
    from simlidar.cli import main
    from simlidar.formats.points import read_points

    clouds = {}
    for pop in ("realistic", "mean"):
        extra = [] if pop == "realistic" else ["--population", "mean"]
        out = tmp_path / f"{pop}.h5"
        assert main(["scan", "--sensor", "vlp-16", "--scene", "open-field", "--person-distance", "10", "--seed", "3",
                     "--no-noise", *extra, "--out", str(out)]) == 0
        pts = read_points(out)
        on = pts["instance"] == 1
        clouds[pop] = np.stack([pts["x"][on], pts["y"][on], pts["z"][on]], 1)
    assert min(len(c) for c in clouds.values()) > 10
    assert clouds["realistic"].shape != clouds["mean"].shape or not np.array_equal(clouds["realistic"], clouds["mean"])
    with pytest.raises(SystemExit):
        main(["scan", "--person-distance", "10", "--population", "tall", "--out", str(tmp_path / "x.h5")])
