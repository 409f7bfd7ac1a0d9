"""One fidelity run: real frames in, the matched simulation, the report out."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from simlidar.errors import fail
from simlidar.fidelity.compare import aggregate, person_record
from simlidar.fidelity.match import MatchSetup, match_people, real_people
from simlidar.fidelity.report import write_report
from simlidar.realscan import read_frames
from simlidar.sensor import load_sensor


def fidelity(frames: list, sensor, setup: MatchSetup, real_name: str, progress: bool = False) -> dict:
    """The comparison of every usable real person of ``frames`` with its matched simulation:
    ``{"real", "sensor", "setup", "people": [records], "aggregate": {...}}`` (plus the pooled
    intensities for the figure under ``_intensities``)."""
    people = real_people(frames, sensor, setup)
    if not people:
        raise fail(real_name, "boxes", f"at least one person box with {setup.min_points}+ points after the crop "
                   f"and occlusion <= {setup.max_occlusion} (found none in {len(frames)} frame(s))")
    matched = match_people(people, sensor, setup, progress=progress)
    records = [person_record(m) for m in matched]
    real_i = [m.real.intensity for m in matched if m.real.intensity is not None]
    sim_i = [s.intensity for m in matched for s in m.sims if s.intensity is not None]
    return {
        "real": real_name, "sensor": sensor.name, "setup": setup.model_dump(mode="json"), "people": records,
        "aggregate": aggregate(records, matched, setup.seed),
        "_intensities": (np.concatenate(real_i) if real_i else np.zeros(0), np.concatenate(sim_i) if sim_i else np.zeros(0)),
    }


def run_fidelity(real: str | Path, sensor_spec: str, out: str | Path, setup: MatchSetup, boxes: str | None = None,
                 progress: bool = True) -> dict:
    """Read ``real`` (any layout of ``simlidar.realscan.read_frames``), compare, write the report to ``out``."""
    frames = read_frames(real, boxes=boxes)
    sensor = load_sensor(sensor_spec)
    report = fidelity(frames, sensor, setup, str(real), progress=progress)
    write_report(report, Path(out))
    return report
