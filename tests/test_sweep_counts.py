"""Simulated points on a person: 1/d^2 fall-off, density ordering, agreement with the analytic
count, the pose cache's exactness, the CSV and the plot."""

import csv

import numpy as np
import pytest

from simlidar.cli import main
from simlidar.errors import SimlidarError
from simlidar.studies import CountSweep, SensorSetting, SweepSetup, run_settings
from simlidar.studies.counts import PoseCache

SETUP = SweepSetup(frames=1, orientations=4)


@pytest.fixture(scope="module")
def distance_results():
    return run_settings([SensorSetting("lidarhuman26m", columns=1024, noiseless=True)], [12.0, 18.0, 27.0], SETUP,
                        progress=False)


def test_counts_fall_as_inverse_square(distance_results):
    from simlidar.studies import fit_power_law

    d = np.array([r.distance_m for r in distance_results])
    mean = np.array([r.points.mean() for r in distance_results])
    assert np.all(np.diff(mean) < 0)
    k, _ = fit_power_law(d, mean)
    assert 1.6 <= k <= 2.4, k


def test_simulated_counts_agree_with_analytic(distance_results):
    """Upright (standing) body: simulated mean within 25 % of the beam-table x silhouette-width count."""
    for r in distance_results:
        ratio = r.points.mean() / r.analytic.mean()
        assert 0.75 <= ratio <= 1.25, (r.distance_m, ratio)
        assert r.parts_visible.max() <= 1.0 and r.parts_visible.min() > 0.0


def test_pose_cache_translation_is_exact():
    """Posing once and translating radially equals placing the person at the other distance."""
    from simlidar.sensor import load_sensor

    sweep = CountSweep(load_sensor("vlp-16", columns=256), SweepSetup(frames=1, orientations=2, motion="waving"))
    track = sweep.tracks[1]
    near, far = sweep.person(track, 12.0), sweep.person(track, 21.5)
    times = np.array([0.013, 0.05])
    cached = PoseCache(near).vertices(times) + 9.5 * track.direction
    assert np.abs(cached - far.posed(times)[0]).max() < 1e-5


def test_density_cli_writes_csv_and_plot(tmp_path):
    """More beams or more columns at the same distance: more points. CSV and PNG written."""
    rc = main(["sweep", "density", "--sensors", "os1-64,os1-128", "--columns", "512,1024", "--distance", "15",
               "--frames", "1", "--orientations", "2", "--noiseless", "--no-progress", "--out", str(tmp_path)])
    assert rc == 0
    rows = list(csv.DictReader(open(tmp_path / "sweep.csv")))
    need = {"sensor", "columns", "distance_m", "points_mean", "points_min", "points_max", "points_analytic",
            "parts_visible_mean"}
    assert need <= set(rows[0]) and len(rows) == 4
    mean = {(r["sensor"], int(r["columns"])): float(r["points_mean"]) for r in rows}
    assert mean[("os1-128", 512)] > mean[("os1-64", 512)]
    assert mean[("os1-128", 1024)] > mean[("os1-128", 512)]
    assert mean[("os1-64", 1024)] > mean[("os1-64", 512)]
    for r in rows:
        assert float(r["points_min"]) <= float(r["points_mean"]) <= float(r["points_max"])
    png = (tmp_path / "sweep.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000


def test_bad_input_fails_before_work(tmp_path, capsys):
    assert main(["sweep", "distance", "--sensor", "vlp-16", "--distances", "20:12:2", "--out", str(tmp_path)]) == 2
    assert "--distances" in capsys.readouterr().err
    with pytest.raises(SimlidarError, match="max range"):
        run_settings([SensorSetting("vlp-16")], [150.0], SETUP, progress=False)
    assert main(["sweep", "distance", "--sensor", "vlp-16", "--motion", "moonwalk", "--out", str(tmp_path)]) == 2
    assert "--motion" in capsys.readouterr().err
    assert not (tmp_path / "sweep.csv").exists()


@pytest.mark.slow
def test_distance_cli_with_checkpoint(tmp_path):
    """``lidarcap sweep distance --ckpt``: a (random-weight) LiDARCap checkpoint is scored on the
    sweep's clouds, metrics per row (simlidar sweep itself has no --ckpt: it never imports lidarcap)."""
    from lidarcap.checkpoint import save_checkpoint
    from lidarcap.model import LiDARCap, ModelConfig

    torch = pytest.importorskip("torch")
    torch.manual_seed(0)
    cfg = ModelConfig()
    ckpt = tmp_path / "random.pt"
    save_checkpoint(ckpt, {"model": LiDARCap(cfg).state_dict(), "config": cfg.to_dict(), "epoch": 0})
    from lidarcap.cli import main as lidarcap_main

    rc = lidarcap_main(["sweep", "distance", "--sensor", "lidarhuman26m", "--columns", "512", "--distances", "12,24",
                        "--frames", "4", "--orientations", "1", "--motion", "walking", "--ckpt", str(ckpt),
                        "--no-progress", "--out", str(tmp_path / "out")])
    assert rc == 0
    rows = list(csv.DictReader(open(tmp_path / "out" / "sweep.csv")))
    for r in rows:
        assert 0.0 < float(r["mpjpe_mm"]) < 2000.0 and 0.0 <= float(r["pck_0.5"]) <= 1.0
        assert float(r["pa_mpjpe_mm"]) <= float(r["mpjpe_mm"]) + 1e-6
