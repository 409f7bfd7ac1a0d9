"""simlidar fidelity: the matched simulation of real people, checked on "real" scans that are
simulated sweeps of known people (so the truth is known): every matched person point lies in the
real box, and the comparison of the simulator with itself finds no gap."""

from __future__ import annotations

import json

import numpy as np
import pytest

from simlidar.fidelity.match import MatchSetup
from simlidar.fidelity.run import fidelity
from simlidar.realscan.boxes import Box3D
from simlidar.realscan.frame import RealFrame

MOUNT_M = 1.73


def _known_person_frame(distance_m: float, azimuth_deg: float, heading_deg: float, seed: int, sensor, scene, body):
    """A sweep of one standing person of the realistic population, as a RealFrame with the box an
    annotator would draw: the posed (clothed) body's extent along and across its heading, ground to head."""
    from simlidar.body.clothing import dress
    from simlidar.motion import make_action, place_motion
    from simlidar.simulate.people import Person
    from simlidar.simulate.simulator import Simulator
    from simlidar.studies.counts import on_the_spot
    from simlidar.body.population import POPULATIONS, draw_bodies

    (betas, outfit), = draw_bodies(POPULATIONS["realistic"], body, 1, 1000 + seed, np.random.default_rng(seed))
    mount = (0.0, 0.0, scene.ground_z + MOUNT_M, 0.0, 0.0, 0.0)
    sim = Simulator(sensor, scene, mount=mount)
    facing = heading_deg - (azimuth_deg + 180.0)
    placed = place_motion(on_the_spot(make_action("standing", duration_s=2.0, fps=30.0, seed=seed)),
                          {"type": "standing", "distance": distance_m, "azimuth_deg": azimuth_deg, "facing_deg": facing},
                          ground_z=scene.ground_z)
    person = Person(body, placed, betas, clothing=dress(body, betas, outfit))
    pts = sim.sweep([person.instance()], 0.0, np.random.default_rng(seed))
    xyz = np.asarray(pts.xyz, dtype=np.float64)
    on = np.asarray(pts["instance"]) == 1
    verts = person.surface(np.array([float(pts.person_time_s[0])]))[0] - np.array(mount)[:3]  # sensor frame (level mount)
    yaw = np.radians(heading_deg)
    c, s = np.cos(yaw), np.sin(yaw)
    local = np.c_[c * verts[:, 0] + s * verts[:, 1], -s * verts[:, 0] + c * verts[:, 1]]
    lo, hi = local.min(0), local.max(0)
    mid = 0.5 * (lo + hi)
    top = verts[:, 2].max()
    centre = (c * mid[0] - s * mid[1], s * mid[0] + c * mid[1], 0.5 * (top - MOUNT_M))
    box = Box3D(centre, (float(hi[0] - lo[0]) + 0.05, float(hi[1] - lo[1]) + 0.05, float(top + MOUNT_M)), float(yaw),
                "Pedestrian", {"occluded": 0})
    return RealFrame(frame_id=f"f{seed}", index=seed, source="simulated", points=xyz.astype(np.float32),
                     intensity=np.asarray(pts["intensity"], dtype=np.float32), mount_height_m=MOUNT_M, boxes=[box]), int(on.sum())


@pytest.fixture(scope="module")
def known_people():
    from simlidar.body import load_body
    from simlidar.scene import load_scene
    from simlidar.sensor import load_sensor

    sensor = load_sensor("vlp-16")
    scene, body = load_scene("open-field"), load_body("open")
    cases = [(9.0, 25.0, 40.0), (13.0, -35.0, 200.0), (18.0, 80.0, 300.0)]
    frames = [_known_person_frame(d, az, h, i, sensor, scene, body) for i, (d, az, h) in enumerate(cases)]
    return sensor, [f for f, _ in frames], [n for _, n in frames]


def test_matched_people_stand_in_the_real_boxes_and_match_the_truth(known_people, tmp_path):
    sensor, frames, truth = known_people
    setup = MatchSetup(draws=6, motions=["standing"], seed=3)
    report = fidelity(frames, sensor, setup, "known people")
    a = report["aggregate"]
    assert a["people"] == 3
    # every simulated point on the person lies inside its real box (grown by the crop's margin); mixed
    # returns (person and ground in one beam) lie between the two, and are counted apart
    assert a["sim_person_points_inside_box"] == 1.0
    for rec, n in zip(report["people"], truth):
        assert rec["sim_on_person"] > 0
        assert abs(rec["mount_height_m"] - MOUNT_M) < 0.02  # the ground fit finds the mount
        # the real crop holds the person's points (ground removed, nothing else there)
        assert 0.85 * n <= rec["real_points"] <= n
    # the simulator against itself: no gap beyond the spread of bodies and poses
    assert 0.75 < a["geomean_real_over_sim"]["value"] < 1.33
    assert abs(a["falloff_difference"]["value"]) < 0.35
    assert 0.75 < a["points_per_ring_real_over_sim"]["value"] < 1.33
    lo, hi = a["geomean_real_over_sim"]["interval"]["68"]
    assert lo <= a["geomean_real_over_sim"]["value"] <= hi


def test_report_files_and_json_fields(known_people, tmp_path):
    from simlidar.fidelity.report import write_report

    sensor, frames, _ = known_people
    report = fidelity(frames[:2], sensor, MatchSetup(draws=3, motions=["standing"]), "known people")
    paths = write_report(report, tmp_path)
    assert [p.name for p in paths] == ["fidelity.json", "fidelity.md", "fidelity.png"] and all(p.stat().st_size for p in paths)
    data = json.loads(paths[0].read_text())
    rec = data["people"][0]
    for key in ("frame", "index", "distance_m", "real_points", "sim_points_median", "sim_points_interval", "real_percentile"):
        assert key in rec
    for key in ("geomean_real_over_sim", "falloff_real", "falloff_sim"):
        assert set(data["aggregate"][key]) == {"value", "interval"}
    assert "| geometric mean real / simulated points |" in paths[1].read_text()


def test_no_usable_person_is_one_line(known_people, capsys):
    from simlidar.errors import SimlidarError

    sensor, frames, _ = known_people
    empty = [f.with_boxes([Box3D((5.0, 40.0, 0.0), (0.8, 0.6, 1.7), 0.0, "Pedestrian", {"occluded": 0})]) for f in frames[:1]]
    with pytest.raises(SimlidarError, match="at least one person box"):
        fidelity(empty, sensor, MatchSetup(draws=2), "empty")
