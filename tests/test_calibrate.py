"""simlidar calibrate: the search recovers known sensor parameters from "real" people simulated
with them (the same population and poses, other draws of noise and drop), and writes a sensor
file that loads."""

from __future__ import annotations

import numpy as np
import pytest

from scipy.stats import ks_2samp

from simlidar.fidelity.calibrate import Calibration, apply_factors, calibrate, respond, sensor_yaml
from simlidar.fidelity.match import MatchSetup, match_people
from simlidar.realscan.boxes import Box3D
from simlidar.realscan.crop import crop_box
from simlidar.realscan.frame import RealFrame

MOUNT_M = 1.73
AZIMUTHS_HEADINGS = ((10.0, 30.0), (-20.0, 120.0), (35.0, 250.0), (-5.0, 0.0), (60.0, 80.0), (-40.0, 190.0),
                     (15.0, 300.0), (-70.0, 45.0))  # deg
NEAR = (6.0, 9.0, 12.0, 16.0, 19.0, 22.0, 25.0, 28.0)  # m: the width (divergence) shows; the threshold cuts partial edge returns


def _boxes_people(distances):
    """Empty frames with one person box each (the ground from the mount height), as (frame, crop)."""
    out = []
    for k, (d, (az, heading)) in enumerate(zip(distances, AZIMUTHS_HEADINGS)):
        a = np.radians(az)
        box = Box3D((d * np.cos(a), d * np.sin(a), 0.85 - MOUNT_M), (0.7, 0.7, 1.7), float(np.radians(heading)),
                    "Pedestrian", {"occluded": 0})
        frame = RealFrame(frame_id=f"f{k % 2}", index=k, source="boxes", points=np.zeros((0, 3), np.float32),
                          mount_height_m=MOUNT_M, boxes=[box])
        out.append((frame, crop_box(frame, 0)))
    return out


def _real_people(sensor, setup: MatchSetup, distances=NEAR):
    """The "real" people: ``setup.draws`` sweeps of each place with ``sensor`` (frame j holds every
    place's sweep j), cropped as a real one."""
    boxes = _boxes_people(distances)
    out = []
    for (frame, _), m in zip(boxes, match_people(boxes, sensor, setup)):
        out += [(RealFrame(frame_id=f"f{j}", index=frame.index, source="simulated", points=frame.points,
                           mount_height_m=MOUNT_M, boxes=frame.boxes), s) for j, s in enumerate(m.sims)]
    return out


SETUP = MatchSetup(draws=6, population="mean", motions=["standing"], seed=11)
REAL = MatchSetup(draws=3, population="mean", motions=["standing"], seed=5)


@pytest.mark.slow
@pytest.mark.parametrize("parameter, truth, threshold_from, tolerance", [
    ("divergence_h", 1.7, "counts", 0.10),
    # the counts tell the threshold weakly (x2.66 for x2.4 here); the weakest returns' energy pins it (x2.52)
    ("weak_drop_intensity", 2.4, "energy", 0.10),
    ("weak_drop_intensity", 2.4, "counts", 0.20),
])
def test_calibration_recovers_a_known_parameter(parameter, truth, threshold_from, tolerance):
    from simlidar.fidelity.calibrate import loss
    from simlidar.sensor import load_sensor

    sensor = load_sensor("vlp-16")
    real = _real_people(apply_factors(sensor, {parameter: truth}), REAL)
    cal = Calibration(real, sensor, SETUP, free=(parameter,), threshold_from=threshold_from)
    rows = np.arange(len(real))
    fitted = cal.fit(rows)
    assert abs(fitted[parameter] / truth - 1.0) < tolerance, fitted
    assert loss(cal.real, cal.at(fitted).sim, rows) < loss(cal.real, cal.at({}).sim, rows)


def test_calibrated_sensor_file_loads_with_the_fitted_values(tmp_path):
    """The fitted file loads with the fitted values; the "real" people read their intensities
    through a compressive response (gamma 0.6, scale 1.3): both recovered."""
    from simlidar.sensor import load_sensor
    from simlidar.sensor.config import with_overrides

    sensor = load_sensor("vlp-16")
    truth = with_overrides(sensor, return_model={"intensity_gamma": 0.6, "intensity_scale": 1.3})
    real = [p for p in _real_people(truth, MatchSetup(draws=2, population="mean", motions=["standing"], seed=5))
            if p[1].box.centre[0] < 10][:4]
    result = calibrate(real, sensor, MatchSetup(draws=2, population="mean", motions=["standing"], seed=1))
    assert abs(result["values"]["intensity_gamma"] - 0.6) <= 0.05 and result["values"]["intensity_scale"] == pytest.approx(1.3, rel=0.1)
    assert result["intensity_ks"]["fitted"] < result["intensity_ks"]["default"]
    assert len(result["folds"]) == 2 and result["people"] == 4 and result["held_out"]["loss_fitted"] is not None
    # the pooled held-out KS: each frame's people through the fold that did not see them, as one KS
    setup = MatchSetup(draws=2, population="mean", motions=["standing"], seed=1)
    cal, real_i, sim_i = Calibration(real, sensor, setup), [], []
    for fold in result["folds"]:
        rows = [k for k, (f, _) in enumerate(real) if f.frame_id == fold["held_out_frame"]]
        real_i += [real[k][1].intensity for k in rows]
        sim_i += [respond(sensor, cal.at(fold["factors"]).intensities[k], (fold["intensity_gamma"], fold["intensity_scale_factor"]))
                  for k in rows]
    pooled = ks_2samp(np.concatenate(real_i), np.concatenate(sim_i)).statistic
    assert result["held_out"]["intensity_ks_pooled_fitted"] == pytest.approx(pooled, abs=1e-12)
    path = tmp_path / "fitted.yaml"
    path.write_text(sensor_yaml(result, "vlp-16", "test people"))
    fitted = load_sensor(str(path))
    np.testing.assert_allclose(np.array(fitted.beam.divergence_rad) * 1e3, result["values"]["divergence_mrad"], rtol=1e-3)
    assert fitted.return_model.weak_drop_intensity == pytest.approx(result["values"]["weak_drop_intensity"], rel=1e-5)
    assert fitted.columns == sensor.columns and fitted.beam.model == sensor.beam.model
    assert fitted.return_model.intensity_gamma == pytest.approx(result["values"]["intensity_gamma"], rel=1e-5)


def test_an_unknown_free_parameter_is_one_line(tmp_path, capsys):
    from simlidar.cli import main

    assert main(["calibrate", str(tmp_path), "--sensor", "hdl-64e", "--out", str(tmp_path / "x.yaml"), "--free", "gain"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--free" in err[0] and "divergence_h" in err[0]
