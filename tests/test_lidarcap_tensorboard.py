"""`lidarcap train` writes TensorBoard scalars equal to log.csv (read back with tensorboard's
EventAccumulator); the "not installed" note shows only when the writer cannot be imported;
`lidarcap predict --view` records the predicted skeleton beside the ground truth."""

from __future__ import annotations

import csv
import sys

import numpy as np
import pytest

from lidarcap.cli import main as lidarcap_main

pytest.importorskip("tensorboard")


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """Two epochs of a tiny model on synthetic data (stick body), through the CLI."""
    from simlidar.body import load_body
    from lidarcap.synthetic import write_stick_body, write_synthetic_lidarcap

    tmp = tmp_path_factory.mktemp("tb")
    body_path = write_stick_body(tmp / "stick.npz")
    body = load_body(body_path)
    data = tmp / "data"
    write_synthetic_lidarcap(data / "lidarcap_train.hdf5", body, frames_per_seq=(16,), seed=1)
    write_synthetic_lidarcap(data / "lidarcap_test.hdf5", body, frames_per_seq=(16,), seed=2)
    out = tmp / "run"
    argv = ["train", "--data", str(data), "--out", str(out), "--epochs", "2", "--batch-size", "1",
            "--width", "0.05", "--body", str(body_path)]  # fmt: skip
    return {"data": data, "out": out, "body": body_path, "argv": argv}


def test_event_file_scalars_match_log_csv(run, capsys):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    assert lidarcap_main(run["argv"]) == 0
    assert "tensorboard is not installed" not in capsys.readouterr().err
    events = list((run["out"] / "tb").glob("events.out.tfevents.*"))
    assert len(events) == 1
    acc = EventAccumulator(str(run["out"] / "tb"))
    acc.Reload()
    rows = list(csv.DictReader(open(run["out"] / "log.csv")))
    assert len(rows) == 2
    tags = set(acc.Tags()["scalars"])
    expected = {k for k in rows[0] if k != "epoch"}
    assert {"loss", "lr", "val_mpjpe_mm", "loss_rotmats"} <= tags == expected
    for tag in tags:
        scalars = acc.Scalars(tag)
        assert [s.step for s in scalars] == [int(r["epoch"]) for r in rows]
        np.testing.assert_allclose([s.value for s in scalars], [float(r[tag]) for r in rows], rtol=1e-6, err_msg=tag)


def test_not_installed_note_only_when_the_writer_cannot_import(run, tmp_path, monkeypatch, capsys):
    from lidarcap import cli

    assert not cli._no_tensorboard()
    monkeypatch.setitem(sys.modules, "torch.utils.tensorboard", None)  # the import fails as without tensorboard
    assert cli._no_tensorboard()
    argv = [a if a != str(run["out"]) else str(tmp_path / "run") for a in run["argv"]]
    argv[argv.index("--epochs") + 1] = "1"
    assert lidarcap_main(argv) == 0
    assert "tensorboard is not installed" in capsys.readouterr().err
    assert (tmp_path / "run" / "log.csv").is_file() and not (tmp_path / "run" / "tb").exists()


def test_predict_view_shows_prediction_beside_ground_truth(run, tmp_path):
    pytest.importorskip("rerun")
    pytest.importorskip("datafusion")
    import h5py
    import rerun as rr

    if not (run["out"] / "last.pt").is_file():
        assert lidarcap_main(run["argv"]) == 0
    test_file = run["data"] / "lidarcap_test.hdf5"
    pred = tmp_path / "pred.npz"
    assert lidarcap_main(["predict", "--ckpt", str(run["out"] / "last.pt"), "--input", str(test_file), "--out", str(pred), "--view"]) == 0
    rrd = pred.with_suffix(".rrd")
    with rr.server.Server(host="127.0.0.1", datasets={"rec": [str(rrd)]}) as server:
        client = server.client()
        table = client.get_dataset("rec").filter_contents("/world/**").reader(index="frame").to_arrow_table()
    with h5py.File(test_file, "r") as f:
        gt = f["full_joints"][()] + f["trans"][()][:, None]
    got_gt = np.asarray(table.column("/world/people/1/joints:Points3D:positions").to_pylist())
    got_pred = np.asarray(table.column("/world/prediction/joints:Points3D:positions").to_pylist())
    np.testing.assert_allclose(got_gt, gt, atol=1e-5)
    assert got_pred.shape == gt.shape
    np.testing.assert_allclose(got_pred[:, 0], gt[:, 0], atol=1e-5)  # root-aligned to the true pelvis (no trans head)
    assert np.abs(got_pred - gt).max() > 1e-3  # and a pose of its own
