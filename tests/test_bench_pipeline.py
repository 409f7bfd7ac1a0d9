"""`simlidar bench pipeline` prints and records, in one run, the LiDARCap-ready and full-sweep
rates, the beam model / thin ratio and the moving / static ratio (docs/GENERATE.md)."""

from __future__ import annotations

import json

import pytest


def test_bench_pipeline_prints_and_records_the_headline_ratios(tmp_path, capsys):
    from simlidar.cli import main

    out = tmp_path / "bench.json"
    args = ["bench", "pipeline", "--sensor", "lidarhuman26m", "--columns", "512", "--people", "1", "--frames", "2",
            "--moving-speed", "10", "--json", str(out)]  # fmt: skip
    assert main(args) == 0
    text = capsys.readouterr().out
    report = json.loads(out.read_text())
    row, moving = report["rows"][0], report["moving"]
    assert row["pipeline_fps"] > 0 and row["lidarcap_ready_fps"] > 0 and row["beam"]["cost_ratio"] > 0
    assert moving["people"] == 1 and moving["speed_mps"] == 10.0 and moving["moving_fps"] > 0 and moving["static_fps"] > 0
    assert moving["ratio"] == pytest.approx(moving["moving_fps"] / moving["static_fps"])
    assert "moving sensor (linear, 10 m/s) with 1 people" in text and "x the static sensor's" in text
    summary = next(line for line in text.splitlines() if line.startswith("summary, 1 people:"))
    for what in ("LiDARCap-ready", "full sweeps", f"{row['beam']['model']} / thin", "moving / static"):
        assert what in summary


def test_stages_tool_prints_the_drive_by_frame_stage_by_stage(capsys):
    import simlidar.simulate.simulator as simulator
    from simlidar.bench import stages

    cast_moving = simulator.cast_moving
    assert stages.main(["--frames", "2", "--repeats", "1", "--cases", "drive-by"]) == 0
    text = capsys.readouterr().out
    assert "ms per frame" in text and "drive-by" in text
    for stage in ("scene: rays posed", "scene: cast", "scene: tables", "planning", "people cast", "returns", "points"):
        assert f"  {stage}" in text, stage
    assert simulator.cast_moving is cast_moving  # the timers are taken off again
