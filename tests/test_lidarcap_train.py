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


def test_a_run_records_the_data_it_saw_and_refuses_to_resume_on_other_data(tmp_path):
    body_path = write_stick_body(tmp_path / "stick.npz")
    body = load_body(body_path)
    data = tmp_path / "data"
    write_synthetic_lidarcap(data / "lidarcap_train.hdf5", body, frames_per_seq=(16,), seed=1)
    write_synthetic_lidarcap(data / "lidarcap_test.hdf5", body, frames_per_seq=(16,), seed=2)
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
