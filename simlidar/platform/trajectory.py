"""``{type: trajectory, file}``: the sensor follows a recorded path.

The file is a CSV of ``t, x, y, z, roll, pitch, yaw`` per row (seconds since the sequence start,
world metres, degrees; an optional header line; ``#`` comments). Each row is the world-from-sensor
pose with R = Rz(yaw) Ry(pitch) Rx(roll) (as the scene mount, ``simlidar.sensor.world_from_sensor``).
Positions are interpolated linearly in time, orientations by spherical linear interpolation
(``scipy.spatial.transform.Slerp``). Times must increase strictly; asking for a time outside
[t_first, t_last] is an error (the config check refuses a sequence longer than its trajectory).
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import Field
from scipy.spatial.transform import Rotation, Slerp

from simlidar.errors import SimlidarError, fail
from simlidar.platform.base import PLATFORMS, Platform, pose_matrices
from simlidar.schema import ConfigPath, Schema

COLUMNS = ("t", "x", "y", "z", "roll", "pitch", "yaw")


def read_trajectory(path: str | Path) -> np.ndarray:
    """(M,7) float64 rows (t s, x y z m, roll pitch yaw deg) of a trajectory CSV, validated."""
    p = Path(path)
    if not p.is_file():
        raise fail(str(p), None, "a trajectory CSV (t, x, y, z, roll, pitch, yaw), found no file")
    rows = []
    for i, line in enumerate(p.read_text().splitlines(), start=1):
        text = line.split("#", 1)[0].strip()
        if not text:
            continue
        cells = [c.strip() for c in text.split(",")]
        if not rows and cells[0].lower() == "t":  # the header line
            continue
        try:
            vals = [float(c) for c in cells]
        except ValueError:
            raise fail(str(p), f"line {i}", f"7 numbers t, x, y, z, roll, pitch, yaw, found {text!r}") from None
        if len(vals) != 7 or not np.all(np.isfinite(vals)):
            raise fail(str(p), f"line {i}", f"7 finite numbers t, x, y, z, roll, pitch, yaw, found {text!r}")
        rows.append(vals)
    arr = np.asarray(rows, dtype=np.float64).reshape(-1, 7)
    if len(arr) < 2:
        raise fail(str(p), None, f"at least 2 trajectory rows, found {len(arr)}")
    if np.any(np.diff(arr[:, 0]) <= 0):
        raise fail(str(p), "t", "strictly increasing times")
    return arr


class TrajectorySection(Schema):
    """A recorded path: CSV rows t, x, y, z, roll, pitch, yaw (s, world m, deg), linear + slerp."""

    type: Literal["trajectory"]
    file: ConfigPath = Field(min_length=1, description="trajectory CSV, relative to the config file")


@PLATFORMS.register
class TrajectoryPlatform(Platform):
    """Poses interpolated from ``samples`` (M,7): t [s], x, y, z [m], roll, pitch, yaw [deg]."""

    type = "trajectory"
    Section = TrajectorySection

    def __init__(self, samples: np.ndarray, file: str = ""):
        self.samples = np.asarray(samples, dtype=np.float64).reshape(-1, 7)
        self.file = str(file)
        self.t = self.samples[:, 0]
        rot = Rotation.from_euler("ZYX", np.radians(self.samples[:, [6, 5, 4]]))  # Rz(yaw) Ry(pitch) Rx(roll)
        self._slerp = Slerp(self.t, rot)

    @classmethod
    def from_file(cls, path: str | Path) -> TrajectoryPlatform:
        return cls(read_trajectory(path), file=str(path))

    @property
    def span_s(self) -> tuple[float, float]:
        return float(self.t[0]), float(self.t[-1])

    def world_from_sensor(self, times_s: np.ndarray) -> np.ndarray:
        t = np.asarray(times_s, dtype=np.float64).reshape(-1)
        lo, hi = self.span_s
        if t.size and (t.min() < lo - 1e-9 or t.max() > hi + 1e-9):
            raise fail(self.file or "trajectory", "t", f"times within [{lo:g}, {hi:g}] s, asked for "
                                                      f"[{t.min():g}, {t.max():g}] s")
        tc = np.clip(t, lo, hi)
        pos = np.stack([np.interp(tc, self.t, self.samples[:, k]) for k in (1, 2, 3)], axis=1)
        return pose_matrices(self._slerp(tc).as_matrix(), pos)

    def window(self, t0: float, t1: float) -> TrajectoryPlatform:
        """The same path cut to the samples that bracket [t0, t1] (identical poses inside it)."""
        lo = max(0, int(np.searchsorted(self.t, t0, side="right")) - 1)
        hi = min(len(self.t), int(np.searchsorted(self.t, t1, side="left")) + 1)
        return TrajectoryPlatform(self.samples[lo:max(hi, lo + 2)], self.file)

    def record(self) -> dict:
        return {"type": "trajectory", "file": self.file, "columns": list(COLUMNS), "samples": self.samples.tolist()}

    @classmethod
    def check(cls, section: TrajectorySection, end_s: float, people: int) -> None:
        """The file must read and cover every sweep of the sequence: [0, ``end_s``]."""
        try:
            rows = read_trajectory(section.file)
        except SimlidarError as e:
            raise SimlidarError(f"file: {e}") from None
        if rows[0, 0] > 0.0 or rows[-1, 0] < end_s:
            raise fail("file", None, f"a trajectory covering t = 0 .. {end_s:g} s (every sweep of the sequence), "
                                     f"found {rows[0, 0]:g} .. {rows[-1, 0]:g} s")

    @classmethod
    def build(cls, section: TrajectorySection, mount: np.ndarray, people=None, span_s=(0.0, 1.0)) -> TrajectoryPlatform:
        return cls.from_file(section.file)

    @classmethod
    def from_record(cls, record: dict) -> TrajectoryPlatform:
        return cls(np.asarray(record["samples"]), record.get("file", ""))
