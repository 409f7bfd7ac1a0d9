"""Distance and density sweeps end to end: settings -> ``SettingResult`` rows -> CSV and PNG.

``distance_sweep``: one sensor, many distances. ``density_sweep``: sensors x columns x range
noise at one or more distances. Both cast the static scene once per (sensor, columns) and reuse
it for every distance, noise level, pose, orientation and body.

``capture_factory`` (optional, every entry point): a callable returning a fresh collector with
``add(track, points_sensor, person, time_s, world_from_sensor)`` and ``score(fps) -> dict`` per
(setting, distance); its scores become extra CSV columns. simlidar ships none: LiDARCap's
(``lidarcap sweep ... --ckpt``) lives in ``lidarcap.sweep_eval``, so simlidar never imports lidarcap.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
from tqdm import tqdm

from simlidar.body import load_body
from simlidar.errors import fail
from simlidar.motion import list_actions
from simlidar.scene import load_scene
from simlidar.sensor import load_sensor, with_overrides
from simlidar.studies.counts import CountSweep, SettingResult, SweepSetup
from simlidar.studies.report import plot_sweep, write_csv


@dataclass(frozen=True)
class SensorSetting:
    """A preset (or sensor YAML) with optional ``columns``, range-noise sigma ``noise_m`` and
    ``beam`` model ("thin", "edge"; None keeps the preset's; a changed one is named in the
    sensor's name, e.g. "vlp-16 thin"); ``noiseless`` turns noise and drop off first."""

    name: str
    columns: int | None = None
    noise_m: float | None = None
    noiseless: bool = False
    beam: str | None = None

    def sensor(self):
        s = load_sensor(self.name, yaml_overrides={"beam": self.beam} if self.beam else None,
                        **({"columns": self.columns} if self.columns else {}))
        if self.beam is not None:
            s = with_overrides(s, name=f"{s.name} {self.beam}")
        s = s.noiseless() if self.noiseless else s
        if self.noise_m is not None:
            s = with_overrides(s, return_model={"noise_sigma_a_m": float(self.noise_m), "noise_sigma_b": 0.0})
        return s


def check_distances(distances_m: list[float], sensors, source: str = "--distances") -> None:
    """Fail before any work when a distance is not positive or beyond a sensor's range."""
    if not distances_m:
        raise fail("sweep", source, "at least one distance in metres")
    for d in distances_m:
        if not np.isfinite(d) or d <= 0:
            raise fail("sweep", source, f"positive distances in metres, got {d}")
        for s in sensors:
            if d >= s.return_model.max_range_m:
                raise fail("sweep", source, f"distances below sensor '{s.name}' max range {s.return_model.max_range_m:g} m, got {d:g}")


def run_settings(settings: list[SensorSetting], distances_m: list[float], setup: SweepSetup,
                 capture_factory: Callable[[], object] | None = None, progress: bool = True) -> list[SettingResult]:
    """Simulate every (setting, distance); settings that differ only in noise share one static cast."""
    sensors = [s.sensor() for s in settings]
    check_distances(distances_m, sensors)
    for m in setup.motions:
        if m not in list_actions():
            raise fail("sweep", "--motion", f"one of {', '.join(list_actions())}, got {m!r}")
    scene = load_scene(setup.scene)
    body = load_body(setup.body)
    total = len(settings) * len(distances_m) * setup.body_count * setup.orientations * setup.frames
    results: list[SettingResult] = []
    casts: dict[tuple, CountSweep] = {}
    with tqdm(total=total, desc="sweeps", unit="sweep", disable=not progress) as bar:
        for setting, sensor in zip(settings, sensors):
            key = (setting.name, sensor.columns)
            if key not in casts:
                casts[key] = CountSweep(sensor, setup, body=body, scene=scene)
            counter = casts[key].with_returns(sensor)
            rng = np.random.default_rng([setup.seed, len(results)])
            bar.set_postfix_str(f"{sensor.name} {sensor.columns} col")
            results.extend(counter.run(distances_m, rng, progress=bar, capture_factory=capture_factory))
    return results


def write_outputs(results: list[SettingResult], out_dir: str | Path, title: str) -> tuple[Path, Path]:
    """``out_dir/sweep.csv`` and ``out_dir/sweep.png``."""
    out = Path(out_dir)
    rows = [r.row() for r in results]
    return write_csv(rows, out / "sweep.csv"), plot_sweep(rows, out / "sweep.png", title)


def distance_sweep(sensor: str, distances_m: list[float], setup: SweepSetup, out_dir: str | Path,
                   columns: int | None = None, noiseless: bool = False,
                   capture_factory: Callable[[], object] | None = None, progress: bool = True,
                   beams: tuple[str | None, ...] = (None,)) -> list[SettingResult]:
    """Points on the person against distance for one sensor, per beam model of ``beams`` (None:
    the sensor's own); writes sweep.csv and sweep.png."""
    results = run_settings([SensorSetting(sensor, columns, None, noiseless, b) for b in beams], distances_m, setup,
                           capture_factory, progress)
    write_outputs(results, out_dir, f"{sensor}: {setup.motion or setup.population + ' actions'}, {setup.body_count} bodies ({setup.population}, clothing "
                                    f"{setup.clothing_label}) x {setup.orientations} orientations x {setup.frames} "
                                    f"frames, mount {setup.mount_height_m:g} m pitch {setup.pitch_deg:g} deg")
    return results


def density_sweep(sensors: list[str], columns: list[int] | None, noise_m: list[float] | None,
                  distances_m: list[float], setup: SweepSetup, out_dir: str | Path, noiseless: bool = False,
                  capture_factory: Callable[[], object] | None = None, progress: bool = True,
                  beams: tuple[str | None, ...] = (None,)) -> list[SettingResult]:
    """Sensors x beam models x columns x noise at the given distances; writes sweep.csv and sweep.png."""
    settings = [SensorSetting(s, c, n, noiseless, b) for s in sensors for b in beams for c in (columns or [None])
                for n in (noise_m if noise_m else [None])]
    results = run_settings(settings, distances_m, setup, capture_factory, progress)
    write_outputs(results, out_dir, f"density at {', '.join(f'{d:g}' for d in distances_m)} m: {setup.motion or setup.population + ' actions'}, "
                                    f"mount {setup.mount_height_m:g} m pitch {setup.pitch_deg:g} deg")
    return results
