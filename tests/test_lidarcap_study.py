"""`lidarcap study`: a tiny grid end to end (two single-sensor sets and their mix, two test
sensors, one distance): every cell of the matrix is present, the mean-pose baseline is in every
row, the plots and the summary are written, and a re-run only reads what is done."""

from __future__ import annotations

import csv

import pytest
import yaml

from lidarcap.cli import main
from lidarcap.study import load_study

TINY = {
    "name": "tiny", "seeds": [0],
    "train": {"vlp-32c": {"sensors": ["vlp-32c"], "repeats": 2}, "os1-64": {"sensors": ["os1-64"], "repeats": 2},
              "mix": {"sensors": ["vlp-32c", "os1-64"]}},
    "test_sensors": ["vlp-32c", "os1-64"], "distances": [14.0],
    "data": {"scenes": ["open-field"], "motions": ["waving"], "bodies": 1, "duration_s": 1.6,
             "placements": [{"type": "standing", "distance": [12.0, 16.0]}]},
    "test": {"motions": ["waving"], "frames": 16, "bodies": 1},
    "model": {"recipe": "cpu", "width": 0.05, "epochs": 1, "batch_size": 2},
}


@pytest.mark.slow
def test_tiny_study_fills_every_cell(tmp_path, capsys):
    cfg = tmp_path / "tiny.yaml"
    cfg.write_text(yaml.safe_dump(TINY))
    out = tmp_path / "study"
    assert main(["study", str(cfg), "--out", str(out)]) == 0
    rows = list(csv.DictReader((out / "study.csv").open()))
    cells = {(r["train"], r["test_sensor"], r["distance_m"], r["seed"]) for r in rows}
    assert cells == {(t, s, "14.0", "0") for t in TINY["train"] for s in TINY["test_sensors"]}
    assert all(float(r["mean_pose_mpjpe_mm"]) > 0 and float(r["mpjpe_mm"]) > 0 for r in rows)
    assert {r["in_sensor"] for r in rows if r["train"] == "vlp-32c"} == {"True", "False"}
    assert (out / "study_mpjpe_mm.png").stat().st_size > 10_000 and (out / "study_pck_05.png").is_file()
    text = (out / "study.md").read_text()
    assert "cross-sensor gap" in text and "mean pose" in text
    assert "Device: cpu" in text and "training samples/s" in text
    before = (out / "study.csv").read_bytes()
    assert main(["study", str(cfg), "--out", str(out)]) == 0  # every step cached: same table
    assert (out / "study.csv").read_bytes() == before


def test_study_configs_are_valid_and_bad_ones_refused(tmp_path, capsys):
    from pathlib import Path

    for name in ("study-cpu.yaml", "study-gpu.yaml", "study-gpu-cut.yaml"):
        load_study(Path(__file__).parents[1] / "configs" / name)
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump({**TINY, "model": {"widht": 0.1}}))
    assert main(["study", str(bad), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "model.widht" in err and "did you mean width" in err and err.count("\n") == 1
    assert not (tmp_path / "o").exists()
