"""KITTI's object layout: ``velodyne/NNNNNN.bin`` (float32 x y z reflectance, Velodyne frame),
``label_2/NNNNNN.txt`` and ``calib/NNNNNN.txt``; labelled boxes are taken into the Velodyne frame
through the calibration.

A label line is ``type truncated occluded alpha x1 y1 x2 y2 h w l x y z rotation_y`` (a 16th
value, a detector's score, is allowed) in camera-0 rectified coordinates (x right, y down, z
forward): (x, y, z) is the box's bottom centre, ``rotation_y`` turns the box's length axis
(1, 0, 0) about the camera's y axis to (cos ry, 0, -sin ry). With ``rect_from_velo`` =
R0_rect @ Tr_velo_to_cam (4x4), the Velodyne-frame centre is inv(rect_from_velo) @ (x, y - h/2, z, 1)
and the yaw is the heading mapped through the inverse rotation, atan2 of its (y, x): about
-rotation_y - pi/2 for KITTI's near-axis-aligned calibrations. ``DontCare`` lines are skipped.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from simlidar.atomic import atomic_path, write_text_atomic
from simlidar.errors import fail
from simlidar.realscan.boxes import Box3D
from simlidar.realscan.frame import RealFrame
from simlidar.realscan.pointfile import read_bin

KITTI_SENSOR = "hdl-64e"
KITTI_MOUNT_HEIGHT_M = 1.73  # the Velodyne above the road (KITTI's setup)
LABEL_FIELDS = ("type", "truncated", "occluded", "alpha", "x1", "y1", "x2", "y2", "h", "w", "l", "x", "y", "z", "rotation_y")
_CALIB_KEYS = {"R0_rect": ("R0_rect", "R_rect"), "Tr_velo_to_cam": ("Tr_velo_to_cam", "Tr_velo_cam")}


def is_kitti_root(path: Path) -> bool:
    """True for a folder holding ``velodyne/``, ``label_2/`` and ``calib/``."""
    return path.is_dir() and all((path / d).is_dir() for d in ("velodyne", "label_2", "calib"))


def is_kitti_path(path: Path) -> bool:
    """True for a KITTI object root or one ``velodyne/*.bin`` inside such a root."""
    return is_kitti_root(path) or (path.suffix.lower() == ".bin" and path.parent.name == "velodyne" and is_kitti_root(path.parent.parent))


def read_calib(path: str | Path) -> np.ndarray:
    """(4,4) float64 ``rect_from_velo`` = R0_rect @ Tr_velo_to_cam of a KITTI calibration file."""
    path = Path(path)
    try:
        text = path.read_text(encoding="ascii", errors="replace")
    except OSError:
        raise fail(str(path), None, "a readable KITTI calibration file") from None
    values: dict[str, list[str]] = {}
    for line in text.splitlines():
        key, sep, rest = line.partition(":")
        if sep:
            values[key.strip()] = rest.split()
    mats = {}
    for name, aliases in _CALIB_KEYS.items():
        found = next((values[a] for a in aliases if a in values), None)
        need = 9 if name == "R0_rect" else 12
        if found is None:
            raise fail(str(path), name, f"a '{name}:' line of {need} numbers")
        try:
            m = np.array(found, dtype=np.float64)
        except ValueError:
            raise fail(str(path), name, f"{need} numbers") from None
        if m.size != need or not np.all(np.isfinite(m)):
            raise fail(str(path), name, f"{need} finite numbers, found {m.size}")
        mats[name] = m
    r0, tr = np.eye(4), np.eye(4)
    r0[:3, :3] = mats["R0_rect"].reshape(3, 3)
    tr[:3, :] = mats["Tr_velo_to_cam"].reshape(3, 4)
    return r0 @ tr


def label_box(fields: list[str], velo_from_rect: np.ndarray, source: str, where: str) -> Box3D:
    """The Velodyne-frame Box3D of one label line's fields (``LABEL_FIELDS``), through
    ``velo_from_rect`` (4x4, the inverse of R0_rect @ Tr_velo_to_cam)."""
    try:
        v = dict(zip(LABEL_FIELDS[1:], (float(x) for x in fields[1:15])))
    except ValueError:
        raise fail(source, where, f"numbers after the type ({' '.join(LABEL_FIELDS)})") from None
    h, w, l, ry = v["h"], v["w"], v["l"], v["rotation_y"]
    if min(h, w, l) <= 0:
        raise fail(source, f"{where} h w l", f"positive box dimensions, found {h:g} {w:g} {l:g}")
    centre = velo_from_rect @ np.array([v["x"], v["y"] - 0.5 * h, v["z"], 1.0])
    heading = velo_from_rect[:3, :3] @ np.array([np.cos(ry), 0.0, -np.sin(ry)])
    meta = {"truncated": v["truncated"], "occluded": int(v["occluded"]), "alpha": v["alpha"],
            "bbox_2d": [v["x1"], v["y1"], v["x2"], v["y2"]], "rotation_y": ry}  # fmt: skip
    return Box3D(tuple(float(c) for c in centre[:3]), (l, w, h), float(np.arctan2(heading[1], heading[0])), fields[0], meta)


def read_label(path: str | Path, rect_from_velo: np.ndarray) -> list[Box3D]:
    """The boxes of a ``label_2`` file in the Velodyne frame (``DontCare`` skipped)."""
    path = Path(path)
    try:
        lines = path.read_text(encoding="ascii", errors="replace").splitlines()
    except FileNotFoundError:
        raise fail(str(path), None, "a KITTI label file for this frame") from None
    velo_from_rect = np.linalg.inv(rect_from_velo)
    boxes = []
    for i, line in enumerate(lines, start=1):
        fields = line.split()
        if not fields or fields[0] == "DontCare":
            continue
        if len(fields) not in (15, 16):
            raise fail(str(path), f"line {i}", f"15 values ({' '.join(LABEL_FIELDS)}; 16 with a score), found {len(fields)}")
        boxes.append(label_box(fields, velo_from_rect, str(path), f"line {i}"))
    return boxes


def read_kitti_frame(root: Path, frame_id: str, index: int = 0) -> RealFrame:
    """Frame ``frame_id`` of a KITTI object root: its sweep and its labelled boxes (Velodyne frame)."""
    velo = root / "velodyne" / f"{frame_id}.bin"
    if not velo.is_file():
        raise fail(str(velo), None, "a KITTI velodyne .bin for this frame")
    pts = read_bin(velo, 4)
    calib = root / "calib" / f"{frame_id}.txt"
    if not calib.is_file():
        raise fail(str(calib), None, "a KITTI calibration file for this frame")
    boxes = read_label(root / "label_2" / f"{frame_id}.txt", read_calib(calib))
    return RealFrame(
        frame_id=frame_id, index=index, source=str(velo), points=np.stack([pts["x"], pts["y"], pts["z"]], axis=1),
        intensity=pts["intensity"].copy(), sensor=KITTI_SENSOR, mount_height_m=KITTI_MOUNT_HEIGHT_M, boxes=boxes,
    )  # fmt: skip


def read_kitti(path: str | Path) -> list[RealFrame]:
    """Every frame of a KITTI object root (sorted by name), or the one frame of a ``velodyne/*.bin``
    inside such a root."""
    path = Path(path)
    if path.is_file():
        root = path.parent.parent
        return [read_kitti_frame(root, path.stem)]
    ids = sorted(p.stem for p in (path / "velodyne").glob("*.bin"))
    if not ids:
        raise fail(str(path / "velodyne"), None, "KITTI velodyne .bin files")
    return [read_kitti_frame(path, f, i) for i, f in enumerate(ids)]


def label_line(box: Box3D, rect_from_velo: np.ndarray, kind: str = "Pedestrian") -> str:
    """The KITTI label line of a Velodyne-frame ``box`` (the inverse of ``label_box``): bottom
    centre and ``rotation_y`` in camera-0 rectified coordinates, full float precision (KITTI's own
    files round to 2 decimals), truncation, occlusion, alpha and the 2-D box zero."""
    l, w, h = (float(v) for v in box.size)
    c = rect_from_velo @ np.array([*box.centre, 1.0])
    d = rect_from_velo[:3, :3] @ np.array([np.cos(box.yaw), np.sin(box.yaw), 0.0])
    ry = float(np.arctan2(-d[2], d[0]))
    values = [0.0, 0, 0.0, 0.0, 0.0, 0.0, 0.0, h, w, l, c[0], c[1] + 0.5 * h, c[2], ry]
    return " ".join([kind] + [repr(float(v)) if isinstance(v, float) else str(v) for v in values])


def _numbers(a: np.ndarray) -> str:
    return " ".join(repr(float(v)) for v in np.ravel(a))


def write_kitti_frame(root: str | Path, frame_id: str, points: np.ndarray, intensity: np.ndarray, boxes: list[Box3D],
                      rect_from_velo: np.ndarray, kind: str = "Pedestrian") -> None:
    """Write one frame in KITTI's object layout under ``root``: ``velodyne/<id>.bin`` (float32 x y
    z reflectance), ``calib/<id>.txt`` (``R0_rect`` the identity, ``Tr_velo_to_cam`` =
    ``rect_from_velo``'s top 3x4 rows; P0-P3 and Tr_imu_to_velo as placeholders) and
    ``label_2/<id>.txt`` (``label_line`` per box, class ``kind``). For simulated sweeps read back
    by ``read_kitti`` (tests; KITTI-layout exports)."""
    root = Path(root)
    for d in ("velodyne", "calib", "label_2"):
        (root / d).mkdir(parents=True, exist_ok=True)
    rows = np.c_[np.asarray(points, np.float32), np.asarray(intensity, np.float32)].astype(np.float32)
    with atomic_path(root / "velodyne" / f"{frame_id}.bin", suffix=".bin") as tmp:
        tmp.write_bytes(rows.tobytes())
    m = np.asarray(rect_from_velo, dtype=np.float64)
    if not np.allclose(m[3], (0, 0, 0, 1)):
        raise ValueError("rect_from_velo must be a rigid 4x4 transform")
    placeholder = _numbers(np.c_[np.eye(3), np.zeros(3)])
    calib = [f"P{i}: {placeholder}" for i in range(4)]
    calib += [f"R0_rect: {_numbers(np.eye(3))}", f"Tr_velo_to_cam: {_numbers(m[:3])}", f"Tr_imu_to_velo: {placeholder}"]
    write_text_atomic(root / "calib" / f"{frame_id}.txt", "\n".join(calib) + "\n")
    write_text_atomic(root / "label_2" / f"{frame_id}.txt", "".join(label_line(b, m, kind) + "\n" for b in boxes))
