"""Annotated 3-D boxes in the sensor frame, and the plain box file (JSON or CSV) that goes with a
point file or a ROS 2 recording.

Frame and units: the sensor frame (x forward, y left, z up), metres, radians. A box's ``centre``
is its geometric centre; ``size`` is (length, width, height); ``yaw`` turns the box about +z,
counter-clockwise seen from above, 0 = its length along +x.

Box file (``docs/REALSCANS.md``): a JSON list of ``{"centre": [x, y, z], "size": [l, w, h],
"yaw": rad, "class": "pedestrian", "frame": <frame id, index or stamp in ns>}`` (optional
``truncated``, ``occluded``, ``id``), or a CSV with a header naming at least
``frame,class,x,y,z,l,w,h,yaw`` (further numeric or text columns go into the box's ``meta``).
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from simlidar.errors import fail
from simlidar.limits import parse_json

PERSON_CLASSES = frozenset({"pedestrian", "person", "person_sitting", "human", "people"})
MAX_BOX_FILE_BYTES = 64 * 1024 * 1024
CSV_COLUMNS = ("frame", "class", "x", "y", "z", "l", "w", "h", "yaw")


@dataclass(frozen=True)
class Box3D:
    """One annotated box in the sensor frame (see the module docstring for the conventions).

    ``meta``: what the annotation adds, e.g. KITTI's ``truncated`` (0..1) and ``occluded``
    (0 fully visible, 1 partly, 2 largely, 3 unknown), nuScenes' ``num_lidar_pts``.
    """

    centre: tuple[float, float, float]
    size: tuple[float, float, float]
    yaw: float
    label: str
    meta: dict = field(default_factory=dict, compare=False)

    @property
    def is_person(self) -> bool:
        """True for a pedestrian / person class (``PERSON_CLASSES``; nuScenes' ``human.pedestrian.*`` too)."""
        name = self.label.lower()
        return name in PERSON_CLASSES or name.startswith("human.pedestrian")

    @property
    def bottom_z(self) -> float:
        """z of the box's bottom face in the sensor frame, m."""
        return float(self.centre[2] - 0.5 * self.size[2])

    def to_local(self, points: np.ndarray) -> np.ndarray:
        """(N,3) float64: ``points`` (N,3, sensor frame) in the box's frame (origin at the centre,
        x along the length, z up), m."""
        d = np.asarray(points, dtype=np.float64)[:, :3] - np.asarray(self.centre, dtype=np.float64)
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        return np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1], d[:, 2]], axis=1)

    def contains(self, points: np.ndarray, margin_m: float = 0.0) -> np.ndarray:
        """(N,) bool: which of ``points`` (N,3, sensor frame) lie inside the box grown by
        ``margin_m`` on every side (boundary included)."""
        half = 0.5 * np.asarray(self.size, dtype=np.float64) + float(margin_m)
        return np.all(np.abs(self.to_local(points)) <= half, axis=1)

    def corners(self) -> np.ndarray:
        """(8,3) float64 corners in the sensor frame: the bottom face's 4 (counter-clockwise from
        (+l/2, +w/2) seen from above), then the top face's 4 in the same order."""
        l, w, h = (0.5 * float(v) for v in self.size)
        xy = np.array([(l, w), (-l, w), (-l, -w), (l, -w)])
        local = np.concatenate([np.c_[xy, np.full(4, -h)], np.c_[xy, np.full(4, h)]])
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        return local @ rot.T + np.asarray(self.centre, dtype=np.float64)


def _number(value, source: str, where: str) -> float:
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise fail(source, where, f"a number, found {value!r}") from None
    if not np.isfinite(out):
        raise fail(source, where, f"a finite number, found {value!r}")
    return out


def _box(source: str, where: str, centre, size, yaw, label, meta: dict) -> Box3D:
    c = tuple(_number(v, source, f"{where} centre") for v in centre)
    s = tuple(_number(v, source, f"{where} size") for v in size)
    if len(c) != 3 or len(s) != 3:
        raise fail(source, where, "a centre [x, y, z] and a size [l, w, h] of 3 numbers each")
    if min(s) <= 0:
        raise fail(source, f"{where} size", f"positive length, width and height, found {list(s)}")
    if not isinstance(label, str) or not label:
        raise fail(source, f"{where} class", f"a class name, found {label!r}")
    return Box3D(c, s, _number(yaw, source, f"{where} yaw"), label, meta)


def _json_boxes(text: str, source: str) -> list[tuple[str | None, Box3D]]:
    doc = parse_json(text, source)  # bounded: simlidar.limits
    if isinstance(doc, dict) and "boxes" in doc:
        doc = doc["boxes"]
    if not isinstance(doc, list):
        raise fail(source, None, 'a JSON list of boxes {"centre": [x, y, z], "size": [l, w, h], "yaw": rad, "class": name, "frame": id}')
    out = []
    for i, entry in enumerate(doc):
        where = f"box {i}"
        if not isinstance(entry, dict):
            raise fail(source, where, "an object with centre, size, yaw, class")
        missing = [k for k in ("centre", "size", "yaw", "class") if k not in entry]
        if missing:
            raise fail(source, where, f"the keys centre, size, yaw, class (missing {', '.join(missing)})")
        if not isinstance(entry["centre"], list) or not isinstance(entry["size"], list):
            raise fail(source, where, "centre and size as lists of 3 numbers")
        meta = {k: v for k, v in entry.items() if k not in ("centre", "size", "yaw", "class", "frame")}
        frame = entry.get("frame")
        out.append((None if frame is None else str(frame), _box(source, where, entry["centre"], entry["size"], entry["yaw"], entry["class"], meta)))
    return out


def _csv_boxes(text: str, source: str) -> list[tuple[str | None, Box3D]]:
    rows = csv.DictReader(io.StringIO(text))
    names = [n.strip() for n in (rows.fieldnames or [])]
    missing = [k for k in CSV_COLUMNS if k not in names]
    if missing:
        raise fail(source, "header", f"the columns {','.join(CSV_COLUMNS)} (missing {', '.join(missing)})")
    out = []
    for i, raw in enumerate(rows, start=2):
        if None in raw or any(v is None for v in raw.values()):  # more values than columns, or fewer
            raise fail(source, f"line {i}", f"{len(names)} comma-separated values")
        row = {k.strip(): v.strip() for k, v in raw.items()}
        meta = {}
        for k in set(names) - set(CSV_COLUMNS):
            try:
                meta[k] = float(row[k])
            except ValueError:
                meta[k] = row[k]
        box = _box(source, f"line {i}", [row["x"], row["y"], row["z"]], [row["l"], row["w"], row["h"]], row["yaw"], row["class"], meta)
        out.append((row["frame"], box))
    return out


def read_box_file(path: str | Path) -> list[tuple[str | None, Box3D]]:
    """The boxes of a JSON (``.json``) or CSV (any other extension) box file, each with its frame
    key as written (None: a JSON box without ``frame``, meaning the only frame)."""
    path = Path(path)
    try:
        size = path.stat().st_size
        if size > MAX_BOX_FILE_BYTES:
            raise fail(str(path), None, f"a box file of at most {MAX_BOX_FILE_BYTES >> 20} MiB")
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise fail(str(path), None, "no such box file") from None
    except (OSError, UnicodeDecodeError) as e:
        raise fail(str(path), None, f"a readable UTF-8 box file ({e.__class__.__name__})") from None
    return _json_boxes(text, str(path)) if path.suffix.lower() == ".json" else _csv_boxes(text, str(path))
