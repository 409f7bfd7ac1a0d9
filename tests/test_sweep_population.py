"""Sweep populations (simlidar.body.population): the paper's body heights, the preset's default
population, and `lidarhuman26m` under the paper's Table 2 distance mix: 143.5 points per frame
+- 10 % (analytic here; simulated in the slow test)."""

from __future__ import annotations

import csv

import numpy as np
import pytest
import torch

from simlidar.body import load_body
from simlidar.body.clothing import OUTFITS
from simlidar.cli import main
from simlidar.studies.paper import PAPER_FRAMES, PAPER_POINTS, TABLE2_BINS, summary, table2_mean
from simlidar.body.population import PAPER_CLOTHING, POPULATIONS, betas_for_heights, draw_bodies

PAPER_MEAN = PAPER_POINTS / PAPER_FRAMES  # 143.5 points per frame


@pytest.fixture(scope="module")
def body():
    return load_body("open")


def test_paper_heights_follow_the_volunteers(body):
    """Heights set through beta_1 are the body's own (its posed T-pose extent, an independent
    forward pass) to 0.1 mm, and the paper population's are N(1.72, 0.07) m."""
    rng = np.random.default_rng(4)
    target = rng.normal(1.72, 0.07, 6)
    betas = betas_for_heights(body, target, rng.normal(0.0, 1.0, (6, body.num_betas)))
    with torch.no_grad():
        y = body(np.zeros((6, 72)), betas).vertices.double().numpy()[..., 1]
    np.testing.assert_allclose(y.max(1) - y.min(1), target, atol=1e-4)
    people = draw_bodies(POPULATIONS["paper"], body, 400, 0, np.random.default_rng(0), clothing=())
    b = np.stack([p[0] for p in people])
    with torch.no_grad():
        y = body(np.zeros((len(b), 72)), b).vertices.double().numpy()[..., 1]
    h = y.max(1) - y.min(1)
    assert abs(h.mean() - 1.72) < 0.01 and abs(h.std() - 0.07) < 0.01
    assert all(p[1] is None for p in people)  # clothing=() overrides: unclothed
    dressed = draw_bodies(POPULATIONS["paper"], body, 13, 0, np.random.default_rng(0))
    assert {p[1]["outfit"] for p in dressed} <= set(PAPER_CLOTHING)


def test_sweep_distance_uses_the_presets_population(tmp_path):
    """`simlidar sweep distance --sensor lidarhuman26m` sweeps the paper's clothed population by
    default, any other preset the realistic one (every outfit of the catalogue); the CSV records which."""
    common = ["--distances", "14", "--frames", "1", "--orientations", "1", "--bodies", "1", "--noiseless", "--no-progress"]
    for sensor, population, clothing in (("lidarhuman26m", "paper", ",".join(PAPER_CLOTHING)), ("os1-64", "realistic", ",".join(OUTFITS))):
        out = tmp_path / sensor
        assert main(["sweep", "distance", "--sensor", sensor, *common, "--out", str(out)]) == 0
        row = next(csv.DictReader(open(out / "sweep.csv")))
        assert (row["population"], row["clothing"]) == (population, clothing)
    out = tmp_path / "override"
    assert main(["sweep", "distance", "--sensor", "lidarhuman26m", "--population", "mean", "--clothing", "coat", *common,
                 "--out", str(out)]) == 0
    row = next(csv.DictReader(open(out / "sweep.csv")))
    assert (row["population"], row["clothing"]) == ("mean", "coat")


def test_lidarhuman26m_analytic_table2_mean_matches_the_paper(body):
    """The beam table x silhouette-width count (simlidar.studies.analytic, no ray casting of the
    person) of the paper population's tracks, averaged over Table 2's distances, with thin rays
    (the model the preset's assumption was derived with): 143.5 +- 10 %."""
    from simlidar.sensor import load_sensor
    from simlidar.studies import CountSweep, SweepSetup, expected_points, silhouette

    sweep = CountSweep(load_sensor("lidarhuman26m", beam={"model": "thin"}), SweepSetup(frames=1, population="paper"), body=body)
    assert len(sweep.tracks) == 13 * 4
    sils = []
    for track in sweep.tracks:  # each track's first pose, seen along its direction from the sensor
        person = sweep.person(track, 12.0)
        sils.append(silhouette(person.surface(np.zeros(1))[0], person.instance().faces, track.direction))
    per_bin = []
    for (lo, hi), share in TABLE2_BINS.items():
        d = np.arange(lo, hi + 1, dtype=np.float64)
        counts = [expected_points(sweep.sensor, d, sweep.mount[2] - s.bottom_m, sweep.mount[4], s.height_m, s.width_m).mean()
                  for s in sils]
        per_bin.append(share / 100.0 * np.mean(counts))
    mean = float(np.sum(per_bin))
    assert 0.9 * PAPER_MEAN <= mean <= 1.1 * PAPER_MEAN, mean


@pytest.mark.slow
def test_lidarhuman26m_sweep_defaults_give_the_papers_points_per_frame(tmp_path):
    """`simlidar sweep distance --sensor lidarhuman26m --beam both` with its defaults (one frame per
    track instead of ten) and `python -m simlidar.studies.paper`: thin rays (the model the preset's
    assumption was derived with) give 143.5 +- 10 % points per frame; the default beam-edge model
    gives more (docs/VALIDATION.md: 1.26 x, 1.15 x without mixed returns — the paper's points are
    background-erased), its analytic count within 25 %."""
    assert main(["sweep", "distance", "--sensor", "lidarhuman26m", "--beam", "both", "--frames", "1", "--no-progress",
                 "--out", str(tmp_path)]) == 0
    rows = list(csv.DictReader(open(tmp_path / "sweep.csv")))
    assert len(rows) == 18 and {r["population"] for r in rows} == {"paper"}
    thin = [r for r in rows if r["sensor"] == "lidarhuman26m thin"]
    edge = [r for r in rows if r["sensor"] == "lidarhuman26m"]
    for column in ("points_mean", "points_analytic"):
        assert 0.9 * PAPER_MEAN <= table2_mean(thin, column) <= 1.1 * PAPER_MEAN, (column, table2_mean(thin, column))
    sim, ana = table2_mean(edge), table2_mean(edge, "points_analytic")
    assert table2_mean(thin) < table2_mean(edge, "points_unmixed_mean") < sim < 1.4 * PAPER_MEAN
    assert 0.75 * sim <= ana <= 1.25 * sim
    assert "paper 143.5" in summary(tmp_path / "sweep.csv")
