"""One real sweep with its annotated boxes, as every real-scan reader returns it."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from simlidar.errors import fail
from simlidar.realscan.boxes import Box3D


@dataclass(frozen=True, eq=False)
class RealFrame:
    """A real sweep in the sensor frame (x forward, y left, z up; metres).

    ``frame_id``: the frame's name (KITTI: ``000114``; a point file: its stem; a recording: the
    message's index); ``index``: its position among the frames read; ``source``: the file (and
    topic) it came from; ``points`` (N,3) float32; ``intensity`` (N,) float32 as stored (KITTI
    reflectance 0..1, nuScenes 0..255), ``ring`` (N,) int16 (0 = lowest beam) and ``point_time_s``
    (N,) float32 seconds since the sweep's stamp, each None when the file has none; ``stamp_ns``:
    the sweep's time stamp in ns, when known; ``sensor``: the preset that matches the device, when
    known (KITTI: ``hdl-64e``); ``mount_height_m``: the sensor's height above the ground, when known
    (KITTI: 1.73); ``boxes``: the annotated boxes, in the same sensor frame.
    """

    frame_id: str
    index: int
    source: str
    points: np.ndarray
    intensity: np.ndarray | None = None
    ring: np.ndarray | None = None
    point_time_s: np.ndarray | None = None
    stamp_ns: int | None = None
    sensor: str | None = None
    mount_height_m: float | None = None
    boxes: list[Box3D] = field(default_factory=list)

    def __len__(self) -> int:
        return int(self.points.shape[0])

    @property
    def keys(self) -> set[str]:
        """The names a box file may give this frame: its id, its index, its stamp in ns."""
        out = {self.frame_id, str(self.index)}
        if self.stamp_ns is not None:
            out.add(str(self.stamp_ns))
        return out

    def with_boxes(self, boxes: list[Box3D]) -> RealFrame:
        """The same sweep with ``boxes`` instead of its own."""
        return replace(self, boxes=list(boxes))


INTENSITY_NAMES = ("intensity", "reflectance", "reflectivity", "remission", "i")
RING_NAMES = ("ring", "channel")
TIME_NAMES = ("time", "t", "timestamp")


def frame_from_fields(fields: dict[str, np.ndarray], source: str, frame_id: str, index: int = 0,
                      stamp_ns: int | None = None) -> RealFrame:
    """A RealFrame of a point file's or message's named fields: ``x, y, z``; the intensity, ring and
    per-point time under their usual names (``INTENSITY_NAMES``, ``RING_NAMES``, ``TIME_NAMES``; an
    integer ``t`` is Ouster's nanoseconds). A missing coordinate is a one-line error."""
    missing = [k for k in "xyz" if k not in fields]
    if missing:
        raise fail(source, "fields", f"x, y and z (missing {', '.join(missing)}; found {', '.join(fields)})")

    def first(names):
        return next((fields[k] for k in names if k in fields), None)

    points = np.stack([np.asarray(fields[k], dtype=np.float32) for k in "xyz"], axis=1)
    intensity, ring, t = first(INTENSITY_NAMES), first(RING_NAMES), first(TIME_NAMES)
    if t is not None:
        t = np.asarray(t)
        t = (t * 1e-9 if np.issubdtype(t.dtype, np.integer) else t).astype(np.float32)
    return RealFrame(
        frame_id=frame_id, index=index, source=source, points=points,
        intensity=None if intensity is None else np.asarray(intensity, dtype=np.float32),
        ring=None if ring is None else np.asarray(ring).astype(np.int16), point_time_s=t, stamp_ns=stamp_ns,
    )  # fmt: skip
