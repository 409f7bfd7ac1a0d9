"""LiDARCap on real scans (lidarcap.real, lidarcap predict on a real scan, lidarcap eval-real):
the facing and height read from joints, the KITTI round trip against the simulation's own truth,
single frames flagged, empty boxes in one line, the tracker."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from simlidar.body import load_body
from simlidar.fidelity.match import MatchSetup
from simlidar.motion import make_action, place_motion
from simlidar.realscan import Box3D, RealFrame, read_frames
from simlidar.realscan.kitti import write_kitti_frame
from simlidar.scene import load_scene
from simlidar.sensor import load_sensor
from simlidar.simulate.people import Person
from simlidar.simulate.simulator import Simulator
from simlidar.studies.counts import on_the_spot
from simlidar.body.population import rest_height
from lidarcap.checkpoint import save_checkpoint
from lidarcap.eval_real import evaluate_real
from lidarcap.model import LiDARCap, ModelConfig
from lidarcap.real import angle_error_deg, crown_offset_m, facing_yaw, height_above_ground, person_crops, track_people

MOUNT_Z = 1.73
# KITTI's calibration of drive 2011_09_26 (R0_rect folded in): near axis-aligned, not exactly
RECT_FROM_VELO = np.array([[7.533745e-03, -9.999714e-01, -6.166020e-04, -4.069766e-03],
                           [1.480249e-02, 7.280733e-04, -9.998902e-01, -7.631618e-02],
                           [9.998621e-01, 7.523790e-03, 1.480755e-02, -2.717806e-01],
                           [0.0, 0.0, 0.0, 1.0]])  # fmt: skip


def _standing(body, distance: float, azimuth_deg: float, heading_deg: float, betas=None, motion: str = "standing"):
    """A person at ``distance`` m and ``azimuth_deg`` facing world yaw ``heading_deg`` (the
    placement's facing counts from facing the sensor: heading = azimuth + 180 + facing)."""
    facing = (heading_deg - azimuth_deg - 180.0 + 180.0) % 360.0 - 180.0
    path = {"type": "standing", "distance": distance, "azimuth_deg": azimuth_deg, "facing_deg": facing}
    placed = place_motion(on_the_spot(make_action(motion, duration_s=2.0, fps=30.0, seed=1)), path, sensor_xy=(0.0, 0.0), ground_z=0.0)
    return Person(body, placed, np.zeros(body.num_betas) if betas is None else betas)


def test_facing_and_height_from_the_joints_of_placed_people():
    """``facing_yaw`` of a placed body's joints is the heading it was placed with (to the few
    degrees a rest stance turns the torso), all around; the height read from the joints over the
    ground is the body's rest height (the crown offset measured on the mean body)."""
    body = load_body("open")
    crown = crown_offset_m(body)
    assert 0.08 < crown < 0.25
    for heading in (-170.0, -95.0, -20.0, 0.0, 45.0, 100.0, 178.0):
        person = _standing(body, 12.0, 10.0, heading)
        j = person.joints(np.array([0.5]))[0]
        assert angle_error_deg(facing_yaw(j), np.radians(heading)) < 8.0, heading
        h = height_above_ground(j, (0.0, 0.0, 0.0), crown)
        assert abs(h - rest_height(body, np.zeros((1, body.num_betas)))[0]) < 0.05


def _model(tmp_path, predict_trans: bool = True):
    torch.manual_seed(0)
    cfg = ModelConfig(variant="pgru", width=0.25, dropout=0.0, predict_trans=predict_trans)
    model = LiDARCap(cfg).eval()
    ckpt = tmp_path / "model.pt"
    save_checkpoint(ckpt, {"model": model.state_dict(), "config": cfg.to_dict(), "epoch": 0})
    return model, ckpt


def _simulated_frames(body):
    """Three simulated HDL-64E sweeps of one person each (open field, the sensor 1.73 m up), with
    the truth: per frame (heading rad, rest height m) and the box made from it (sensor frame)."""
    sensor = load_sensor("hdl-64e")
    scene = load_scene("open-field")
    sim = Simulator(sensor, scene, mount=(0.0, 0.0, MOUNT_Z, 0.0, 0.0, 0.0))
    static = sim.scan(0.0)
    frames, truth = [], []
    for i, (d, az, heading, beta1) in enumerate([(8.0, 15.0, 30.0, 0.5), (15.0, -10.0, -100.0, -0.8), (24.0, 3.0, 170.0, 0.0)]):
        betas = np.zeros(body.num_betas)
        betas[0] = beta1
        person = _standing(body, d, az, heading, betas, motion="walking")
        pts = sim.sweep([person.instance()], 0.2, np.random.default_rng(i), scan=static)
        pelvis = person.joints(np.array([0.2]))[0, 0]
        h = float(rest_height(body, betas[None])[0])
        box = Box3D((float(pelvis[0]), float(pelvis[1]), h / 2 - MOUNT_Z), (0.8, 0.7, h), float(np.radians(heading)), "Pedestrian", {})
        frames.append(RealFrame(frame_id=f"{i:06d}", index=i, source="simulation", points=np.asarray(pts.xyz, np.float32),
                                intensity=np.asarray(pts["intensity"], np.float32), sensor="hdl-64e", boxes=[box]))  # fmt: skip
        truth.append((np.radians(heading), h))
    return frames, truth


def test_eval_real_through_kitti_files_agrees_with_the_simulation_itself(tmp_path):
    """A simulated sweep written in KITTI's layout (labels from its ground truth, a real KITTI
    calibration) gives through the real-scan path the heading and height errors that scoring the
    simulation directly against its own truth gives: within 0.1 deg and 1 mm."""
    body = load_body("open")
    model, _ = _model(tmp_path)
    frames, truth = _simulated_frames(body)
    root = tmp_path / "kitti"
    for f in frames:
        write_kitti_frame(root, f.frame_id, f.points, f.intensity, f.boxes, RECT_FROM_VELO)
    setup = MatchSetup(draws=1, min_points=5)
    sensor = load_sensor("hdl-64e")
    via_files = evaluate_real(model, read_frames(root), sensor, setup, "open", "regressed", recording=False)["people"]
    # directly: the simulation's own frames, scored against the truth it was made from
    direct = evaluate_real(model, frames, sensor, setup, "open", "regressed", recording=False)["people"]
    assert len(via_files) == len(direct) == 3
    for a, b, (heading, h) in zip(via_files, direct, truth):
        own_heading_error = float(angle_error_deg(np.radians(b["predicted_facing_deg"]), heading))
        own_height_error = b["predicted_height_m"] - h
        assert abs(b["heading_error_deg"] - own_heading_error) < 1e-9 and abs(b["height_error_m"] - own_height_error) < 1e-9
        assert abs(a["heading_error_deg"] - own_heading_error) < 0.1
        assert abs(a["height_error_m"] - own_height_error) < 1e-3
        assert a["real_points"] == b["real_points"]


def test_a_single_frame_is_flagged_and_an_empty_box_is_one_line(tmp_path, capsys):
    """``lidarcap predict`` on a one-frame real scan says its window repeats the frame (and the .npz
    records it); a box without points is one line and left out; only empty boxes: a one-line
    error, exit 2."""
    from lidarcap.cli import main

    body = load_body("open")
    _, ckpt = _model(tmp_path)
    frames, _ = _simulated_frames(body)
    f = frames[0]
    empty = Box3D((40.0, 30.0, -0.8), (0.8, 0.7, 1.7), 0.0, "Pedestrian", {})
    root = tmp_path / "kitti"
    write_kitti_frame(root, f.frame_id, f.points, f.intensity, [f.boxes[0], empty], RECT_FROM_VELO)
    out = tmp_path / "pred.npz"
    assert main(["predict", "--ckpt", str(ckpt), "--input", str(root), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "a single frame, repeated to a 16-frame window" in text
    assert sum("box 1: 0 point(s) inside the box" in line for line in text.splitlines()) == 1
    with np.load(out) as z:
        assert z["repeated"].tolist() == [True] and z["track_frames"].tolist() == [1]
        assert z["joints"].shape == (1, 24, 3) and z["frame_id"].tolist() == [f.frame_id]
    lone = tmp_path / "lone"
    write_kitti_frame(lone, "000000", f.points, f.intensity, [empty], RECT_FROM_VELO)
    assert main(["predict", "--ckpt", str(ckpt), "--input", str(lone), "--out", str(tmp_path / "none.npz")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "at least one person box" in err[0]
    assert not (tmp_path / "none.npz").exists()


def test_a_recording_is_tracked_by_the_nearest_box():
    """Two people crossing a recording's frames 0.3 m a frame become two tracks of every frame; a
    person who leaves ends a track, and scans of independent frames give one-frame tracks."""
    rng = np.random.default_rng(0)
    frames = []
    for k in range(20):
        boxes, pts = [], []
        for start, step in (((10.0, -2.0), (0.0, 0.3)), ((14.0, 3.0), (0.0, -0.3))):
            if start[0] == 14.0 and k >= 12:
                continue  # the second person walks out of view
            c = (start[0] + step[0] * k, start[1] + step[1] * k, -0.9)
            boxes.append(Box3D(c, (0.8, 0.7, 1.7), 0.0, "Pedestrian", {}))
            pts.append(rng.uniform(-0.3, 0.3, (200, 3)) * (1, 1, 2.5) + c)
        frames.append(RealFrame(frame_id=str(k), index=k, source="recording", points=np.concatenate(pts).astype(np.float32), boxes=boxes))
    per_frame, skipped = person_crops(frames, min_points=5)
    assert not skipped
    tracks = track_people(per_frame, recording=True)
    lengths = sorted(len(t.crops) for t in tracks)
    assert lengths == [12, 20]
    for t in tracks:
        ys = [c.box.centre[1] for c in t.crops]
        assert np.allclose(np.abs(np.diff(ys)), 0.3)
        assert [int(c.frame_id) for c in t.crops] == list(range(len(t.crops)))
    assert len(track_people(per_frame, recording=False)) == 32


@pytest.mark.parametrize("kitti_heading_deg", [-120.0, 0.0, 75.0])
def test_kitti_label_round_trip_keeps_the_heading(tmp_path, kitti_heading_deg):
    """A box written as a KITTI label and read back: the same centre (1e-9 m) and yaw (0.1 deg)."""
    box = Box3D((11.0, -4.0, -0.85), (0.9, 0.6, 1.75), float(np.radians(kitti_heading_deg)), "Pedestrian", {})
    write_kitti_frame(tmp_path, "000000", np.zeros((1, 3)), np.zeros(1), [box], RECT_FROM_VELO)
    (back,) = read_frames(tmp_path)[0].boxes
    assert np.allclose(back.centre, box.centre, atol=1e-9) and np.allclose(back.size, box.size)
    assert angle_error_deg(back.yaw, box.yaw) < 0.1
