"""`simlidar report DIR`: report.png and report.md hold the dataset's numbers, checked against
the sequence files independently."""

from __future__ import annotations

import json

import numpy as np
import pytest

from simlidar.cli import main
from simlidar.formats.sequence import SequenceFile

TINY = {
    "seed": 4, "duration_s": 0.3, "sensors": [{"preset": "lidarhuman26m", "columns": 1024}, {"preset": "vlp-32c", "columns": 900}],
    "scenes": ["open-field"], "motions": [{"name": "walking", "speed": 1.2}, {"name": "waving"}], "bodies": {"count": 2},
    "placements": [{"type": "line", "from": 12.0, "to": 20.0, "azimuth_deg": 0.0}],
    "simulation": {"store": "people"},
}  # fmt: skip


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    from simlidar.generate.config import load_generation_config
    from simlidar.generate.engine import run_generation

    out = tmp_path_factory.mktemp("report")
    run_generation(load_generation_config(TINY), out, quiet=True)
    return out


def test_report_files_hold_the_dataset_numbers(dataset, capsys):
    assert main(["report", str(dataset)]) == 0
    assert "report.png" in capsys.readouterr().out
    png, md = dataset / "report.png", (dataset / "report.md").read_text()
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20_000
    files = sorted((dataset / "sequences").glob("*.h5"))
    person_frames, actions, sensors, seen, part_frames = 0, {}, set(), 0, np.zeros(24, int)
    for path in files:
        with SequenceFile(path) as seq:
            n = seq.people("num_points")
            person_frames += n.size
            for m in json.loads(seq.attrs["motions"]):
                actions[m.split(":")[1]] = actions.get(m.split(":")[1], 0) + len(seq)
            sensors.add(seq.attrs["sensor_name"])
            for f in range(len(seq)):  # independent of the report's bincount: frame by frame
                pts = seq.frame(f, ["instance", "body_part"])
                for k in range(1, n.shape[1] + 1):
                    parts = np.unique(pts["body_part"][pts["instance"] == k])
                    seen += bool(len(parts))
                    part_frames[parts[parts >= 0]] += 1
    assert f"{len(files)} sequences" in md and f"{person_frames} person-frames" in md
    for action, count in actions.items():
        assert f"| {action} | {count} |" in md
    for s in sensors:
        assert f"| {s} |" in md
    vis = part_frames / seen
    for j, name in enumerate(("pelvis", "L_hip")):
        assert f"| {j} | {name} | {vis[j]:.2f} |" in md


def test_report_refuses_a_folder_without_sequences(tmp_path, capsys):
    assert main(["report", str(tmp_path)]) == 2
    assert "sequences" in capsys.readouterr().err
