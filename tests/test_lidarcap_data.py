"""LiDARCap HDF5 windows, centring, augmentation, the LiDARHuman26M reader, and a CLI round trip."""

import json

import h5py
import numpy as np
import pytest
import torch
import trimesh

from simlidar.body import load_body
from simlidar.errors import SimlidarError
from lidarcap import lidarhuman26m
from lidarcap.cli import main
from lidarcap.data import LiDARCapWindows, augment, covering_windows, training_windows
from lidarcap.synthetic import write_stick_body, write_synthetic_lidarcap


@pytest.fixture(scope="module")
def body_path(tmp_path_factory):
    return write_stick_body(tmp_path_factory.mktemp("body") / "stick.npz")


def test_windows_never_cross_a_sequence_boundary():
    seq = np.array([0] * 35 + [1] * 10 + [2] * 16)
    assert training_windows(seq).tolist() == [0, 16, 45]
    cover = covering_windows(seq)
    assert sorted(set(cover.ravel().tolist())) == list(range(61))  # every frame
    assert all(len(set(seq[w])) == 1 for w in cover)


def test_points_centred_by_their_centroid_not_trans(tmp_path, body_path):
    body = load_body(body_path)
    path = write_synthetic_lidarcap(tmp_path / "lidarcap_train.hdf5", body, frames_per_seq=(20, 17))
    ds = LiDARCapWindows(path, body)
    assert len(ds) == 2
    item = ds[1]
    assert item["points"].shape == (16, 512, 3)
    assert torch.allclose(item["points"].mean(1), torch.zeros(16, 3), atol=1e-5)
    with h5py.File(path) as f:
        raw, pose = f["point_clouds"][20:36], f["pose"][20:36]
        stored = f["full_joints"][20:36]
    assert np.allclose(item["points"].numpy(), raw - raw.mean(1, keepdims=True), atol=1e-5)
    assert np.allclose(item["joints"].numpy(), stored, atol=1e-5)  # body targets = official convention
    assert np.allclose(item["pose"].numpy(), pose, atol=1e-6)


def test_augmentation_official_ranges():
    torch.manual_seed(0)
    pts = torch.randn(16, 512, 3)
    for trial in range(5):
        few = augment(pts, torch.full((16,), 40))  # under 50 points: nothing is dropped
        scale = float((few * pts).sum() / (pts * pts).sum())
        assert 0.9 - 1e-3 <= scale <= 1.1 + 1e-3
        assert float((few - scale * pts).abs().max()) <= 0.05 + 1e-3  # jitter clipped at 5 cm
        out = augment(pts, torch.full((16,), 512))
        near_first = ((out - out[0, 0]).abs() <= 0.1).all(-1).float().mean()
        assert float(near_first) <= 0.5 + 0.02  # at most half the points replaced by the first


def test_bad_file_is_a_clear_error(tmp_path, body_path):
    path = tmp_path / "lidarcap_train.hdf5"
    with h5py.File(path, "w") as f:
        f["pose"] = np.zeros((4, 72))
    with pytest.raises(SimlidarError, match="shape"):
        LiDARCapWindows(path, load_body(body_path))


def test_lidarhuman26m_reader_on_a_fake_tree(tmp_path, body_path):
    rng = np.random.default_rng(0)
    for seq in (7, 24):
        for i, n in enumerate([30, 700], start=1):
            seg = tmp_path / "labels/3d/segment" / str(seq)
            pose_dir = tmp_path / "labels/3d/pose" / str(seq)
            seg.mkdir(parents=True, exist_ok=True)
            pose_dir.mkdir(parents=True, exist_ok=True)
            trimesh.PointCloud(rng.normal(size=(n, 3)) + [12.0, 0, 0]).export(seg / f"{i:06d}.ply")
            d = {"pose": rng.normal(0, 0.1, 72).tolist(), "beta": [0.0] * 10, "trans": [12.0, 0.0, 0.0]}
            (pose_dir / f"{i:06d}.json").write_text(json.dumps(d))
    out = lidarhuman26m.convert(tmp_path, tmp_path / "lidarcap_test.hdf5", (7, 24), load_body(body_path))
    with h5py.File(out) as f:  # each 2-frame sequence padded to 16 with its last frame, as the official preprocessing
        assert f["point_clouds"].shape == (32, 512, 3) and f["boundary_label"].shape == (32, 512)
        assert f["points_num"][:].tolist() == [30] + [512] * 15 + [30] + [512] * 15
        assert f["seq_id"][:].tolist() == [7] * 16 + [24] * 16
        assert f["is_padding"][:].tolist() == ([0, 0] + [1] * 14) * 2
        assert f["full_joints"].shape == (32, 24, 3) and f.attrs["fps"] == 10.0
        small = f["point_clouds"][0]
        assert np.array_equal(f["pose"][15], f["pose"][1])
    assert len(np.unique(small, axis=0)) == 30  # all 30 points kept, the rest repeats
    assert lidarhuman26m.TRAIN_SEQUENCES == (5, 6, 8, 25, 26, 27, 28, *range(30, 41), 42)


@pytest.mark.slow
def test_train_eval_predict_round_trip(tmp_path, body_path, capsys):
    body = load_body(body_path)
    data = tmp_path / "data"
    write_synthetic_lidarcap(data / "lidarcap_train.hdf5", body, frames_per_seq=(16, 16), seed=1)
    write_synthetic_lidarcap(data / "lidarcap_test.hdf5", body, frames_per_seq=(20,), seed=2)
    run = tmp_path / "run"
    args = ["--data", str(data), "--out", str(run), "--batch-size", "2", "--body", str(body_path)]
    assert main(["train", *args, "--epochs", "1", "--augment"]) == 0
    assert (run / "last.pt").is_file() and (run / "best.pt").is_file()
    assert main(["train", *args, "--epochs", "2", "--resume"]) == 0  # resumes at epoch 2
    log = (run / "log.csv").read_text().splitlines()
    assert len(log) == 3 and log[0].startswith("epoch,lr,loss")
    assert main(["eval", "--ckpt", str(run / "last.pt"), "--data", str(data), "--json", str(tmp_path / "m.json")]) == 0
    res = json.loads((tmp_path / "m.json").read_text())
    for column in ("model", "mean_pose"):
        assert set(res[column]) >= {"mpjpe_mm", "pa_mpjpe_mm", "pve_mm", "pck_0.3", "pck_0.5", "accel_m_per_s2"}
        assert 0 <= res[column]["pck_0.5"] <= 1 and res[column]["mpjpe_mm"] > 0
    assert "MPJPE (mm)" in capsys.readouterr().out
    out = tmp_path / "pred.npz"
    assert main(["predict", "--ckpt", str(run / "last.pt"), "--input", str(data / "lidarcap_test.hdf5"), "--out", str(out)]) == 0
    pred = np.load(out)
    assert pred["pose"].shape == (20, 72) and pred["rotmats"].shape == (20, 24, 3, 3)
    assert main(["eval", "--ckpt", str(tmp_path / "missing.pt"), "--data", str(data)]) == 2
