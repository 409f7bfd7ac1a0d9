"""What a run records about its data (RUN/data_manifest.json and the checkpoints' "data")."""

import hashlib
import json

import pytest

from simlidar.body import load_body
from simlidar.errors import SimlidarError
from lidarcap.checkpoint import load_checkpoint
from lidarcap.model import ModelConfig
from lidarcap.synthetic import write_stick_body, write_synthetic_lidarcap
from lidarcap.train import TrainOptions, train


def _tiny_data(tmp_path, train_frames: int):
    """A stick body and a LiDARCap folder: one training sequence, one 16-frame test sequence."""
    body_path = write_stick_body(tmp_path / "stick.npz")
    body = load_body(body_path)
    data = tmp_path / "data"
    write_synthetic_lidarcap(data / "lidarcap_train.hdf5", body, frames_per_seq=(train_frames,), seed=1)
    write_synthetic_lidarcap(data / "lidarcap_test.hdf5", body, frames_per_seq=(16,), seed=2)
    return body_path, body, data


def test_a_run_records_the_data_it_saw_and_refuses_to_resume_on_other_data(tmp_path):
    body_path, body, data = _tiny_data(tmp_path, 16)
    manifest = {"config": {"name": "tiny"}, "config_hash": "0123456789abcdef", "shards": [{"file": "sequences/a.h5"}]}
    (data / "manifest.json").write_text(json.dumps(manifest))
    config = ModelConfig(body=str(body_path), width=0.05)
    run = tmp_path / "run"
    train(data, run, config, TrainOptions(epochs=1, batch_size=1))

    rec = json.loads((run / "data_manifest.json").read_text())
    assert rec["manifest_path"] == str((data / "manifest.json").resolve())
    assert rec["config_hash"] == "0123456789abcdef" and rec["dataset"] == "tiny" and rec["num_shards"] == 1
    assert rec["manifest"] == manifest  # a copy of the dataset's manifest
    for name in ("lidarcap_train.hdf5", "lidarcap_test.hdf5"):
        assert rec["files"][name]["sha256"] == hashlib.sha256((data / name).read_bytes()).hexdigest()
        assert rec["files"][name]["frames"] == 16
    ckpt = load_checkpoint(run / "last.pt")
    assert ckpt["data"] == {k: v for k, v in rec.items() if k != "manifest"}
    # ReduceLROnPlateau is stepped on the total training loss, as the official train.py
    row = ckpt["log"][0]
    assert ckpt["scheduler"]["best"] == pytest.approx(row["loss"]) and row["loss"] > row["loss_rotmats"]

    write_synthetic_lidarcap(data / "lidarcap_train.hdf5", body, frames_per_seq=(16,), seed=3)  # other data
    with pytest.raises(SimlidarError, match="data this run was trained on"):
        train(data, run, config, TrainOptions(epochs=2, batch_size=1, resume=True))


def test_a_run_plots_its_curves_beside_the_mean_pose(tmp_path):
    import numpy as np

    from lidarcap.cli import main
    from lidarcap.curves import read_log
    from lidarcap.evaluate import evaluate_file
    from lidarcap.checkpoint import model_from_checkpoint

    body_path, body, data = _tiny_data(tmp_path, 32)
    run = tmp_path / "run"
    train(data, run, ModelConfig(body=str(body_path), width=0.05, variant="pgru"), TrainOptions(epochs=2, batch_size=1))
    rows = read_log(run)
    assert (run / "curves.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    ckpt = load_checkpoint(run / "last.pt")
    want = evaluate_file(model_from_checkpoint(ckpt, "cpu"), body, data / "lidarcap_test.hdf5", ckpt["mean_rotmats"])
    assert [r["val_mean_pose_mpjpe_mm"] for r in rows] == pytest.approx([want["mean_pose"]["mpjpe_mm"]] * 2)
    assert rows[-1]["val_mpjpe_mm"] == pytest.approx(want["model"]["mpjpe_mm"])
    assert all(r["epoch_s"] > 0 for r in rows) and np.isfinite([r["loss"] for r in rows]).all()
    out = tmp_path / "both.png"
    assert main(["curves", str(run), str(run), "--labels", "a,b", "--out", str(out)]) == 0 and out.is_file()
    assert main(["curves", str(run), "--labels", "a,b", "--out", str(out)]) == 2  # one label per run
