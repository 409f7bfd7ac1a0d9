"""The LiDARCap export's crops: `exact` keeps the person's points only (all boundary_label 1);
`realistic` keeps what a real pipeline's crop keeps (a box around the tracked person, ground
removed by a plane fit), and `boundary_label` marks exactly the person's points."""

from __future__ import annotations

import shutil

import h5py
import numpy as np
import pytest

from simlidar.cli.generate import export
from simlidar.formats.lidarcap import Crop
from simlidar.formats.sequence import SequenceFile
from simlidar.generate.config import load_generation_config
from simlidar.generate.engine import run_generation

CONFIG = {
    "name": "crop", "seed": 2, "duration_s": 0.3, "sensors": [{"preset": "lidarhuman26m", "columns": 1024}],
    "scenes": ["open-field"], "motions": ["waving"],
    "placements": [{"type": "standing", "distance": 13.0, "azimuth_deg": 0.0, "facing_deg": 0.0}],
    "simulation": {"store": "all", "noise": True},
}


@pytest.fixture(scope="module")
def crops(tmp_path_factory):
    base = tmp_path_factory.mktemp("crop")
    exact = base / "exact"
    cfg = load_generation_config(CONFIG)
    manifest = run_generation(cfg, exact, quiet=True)
    real = base / "realistic"
    shutil.copytree(exact, real)
    export(cfg, exact, manifest)
    rcfg = load_generation_config({**CONFIG, "export": {"crop": "realistic", "ground_threshold_m": 0.002}})
    export(rcfg, real, manifest)
    return exact, real, manifest


def test_exact_crop_is_the_person_only(crops):
    exact, _, _ = crops
    with h5py.File(exact / "lidarcap_train.hdf5") as f:
        assert "crop" not in f.attrs  # the default adds nothing: earlier exports' bytes
        np.testing.assert_array_equal(f["boundary_label"][()], 1.0)


def test_realistic_crop_keeps_the_person_and_what_a_real_crop_keeps(crops):
    exact, real, manifest = crops
    crop = Crop(0.3, 0.002)
    with h5py.File(exact / "lidarcap_train.hdf5") as fe, h5py.File(real / "lidarcap_train.hdf5") as fr:
        real_frames = fr["is_padding"][()] == 0
        labels, clouds, num_r, num_e = fr["boundary_label"][()], fr["point_clouds"][()], fr["points_num"][()], fe["points_num"][()]
        assert (num_r[real_frames] != num_e[real_frames]).any()
        assert 0.0 < labels[real_frames].mean() < 1.0  # some kept points are not the person's (ground near the feet)
    with SequenceFile(real / manifest["shards"][0]["file"]) as seq:
        joints = seq.people("joints_world")[:, 0].astype(np.float64)
        for f in np.flatnonzero(real_frames):
            pts = seq.frame(f)
            xyz = np.stack([pts["x"], pts["y"], pts["z"]], 1).astype(np.float64)
            person = {tuple(r) for r in xyz[pts["instance"] == 1]}
            T = seq.f["frames/world_from_sensor"][f]
            kept = crop.select(xyz @ T[:3, :3].T + T[:3, 3], joints[f])
            allowed = {tuple(r) for r in xyz[kept]}
            for p, lab in zip(map(tuple, clouds[f]), labels[f]):
                assert p in allowed  # every stored point survives the crop
                assert (p in person) == bool(lab)  # and boundary_label says whether it is the person's
            if kept.sum() < 512:  # the fill keeps every kept point when fewer than 512
                assert {tuple(r) for r in clouds[f]} == allowed


def test_ground_plane_is_removed_far_from_the_feet():
    rng = np.random.default_rng(0)
    ground = np.c_[rng.uniform(-1, 1, (400, 2)), rng.normal(0.0, 0.01, 400)]
    body = np.c_[rng.uniform(-0.2, 0.2, (300, 2)), rng.uniform(0.1, 1.7, 300)]
    joints = np.c_[rng.uniform(-0.2, 0.2, (24, 2)), np.linspace(0.08, 1.6, 24)]
    keep = Crop(0.3, 0.05).select(np.concatenate([ground, body]), joints)
    assert keep[400:].all() and keep[:400].sum() == 0  # 1 cm noise: nothing within 5 cm survives
    loose = Crop(0.3, 0.015).select(np.concatenate([ground, body]), joints)
    assert 0 < loose[:400].sum() < 400  # a tight threshold lets noisy ground near the feet through


def test_segmented_crop_drops_the_mixed_returns(crops, tmp_path):
    """`segmented`: the person's points less its mixed returns, each exported point one of them."""
    exact, _, manifest = crops
    seg = tmp_path / "segmented"
    shutil.copytree(exact, seg)
    export(load_generation_config({**CONFIG, "export": {"crop": "segmented"}}), seg, manifest)
    with h5py.File(exact / "lidarcap_train.hdf5") as fe, h5py.File(seg / "lidarcap_train.hdf5") as fs:
        assert fs.attrs["crop"] == '{"mode": "segmented"}'
        np.testing.assert_array_equal(fs["boundary_label"][()], 1.0)
        real_frames = fs["is_padding"][()] == 0
        num_s, num_e, clouds = fs["points_num"][()], fe["points_num"][()], fs["point_clouds"][()]
    with SequenceFile(seg / manifest["shards"][0]["file"]) as seq:
        mixed_total = 0
        for f in np.flatnonzero(real_frames):
            pts = seq.frame(f)
            person = pts["instance"] == 1
            pure = person & (pts["mixed"] == 0)
            mixed_total += int((person & ~pure).sum())
            assert num_s[f] == min(512, int(pure.sum())) and num_e[f] == min(512, int(person.sum()))
            xyz = np.stack([pts["x"], pts["y"], pts["z"]], 1)[pure].astype(np.float64)
            # every exported point is one of the frame's unmixed person points
            d = np.abs(clouds[f][:, None, :] - xyz[None]).max(-1).min(1)
            assert d.max() < 1e-6
        assert mixed_total > 0  # the beam-edge default makes mixed returns on a person: the test sees some
