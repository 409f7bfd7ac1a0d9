"""Files of camera frames (docs/CAMERA.md) and an overlay of LiDAR points on an image.

``write_frame(folder, index, frame)`` writes, every file atomically (``simlidar.atomic``)::

    folder/rgb/000042.png        8-bit sRGB, H x W x 3
    folder/depth/000042.exr      float32 metres along the camera's z axis (OpenEXR, one channel Y),
                                 inf where no surface; read with read_depth (Mitsuba's Bitmap)
    folder/instance/000042.png   16-bit grey: 0 background / static, person k -> k + 1
    folder/part/000042.png       8-bit grey: SMPL part index + 1 of the person seen, 0 elsewhere
    folder/labels/000042.json    joints (uv, visibility), boxes, intrinsics and extrinsic

Depth is EXR, not a 16-bit PNG in millimetres, because that format ends at 65.535 m and this
simulator's people and scenes reach further; EXR keeps float32 metres and ``inf``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image

from simlidar.atomic import atomic_path, write_text_atomic
from simlidar.raycast.mitsuba_backend import choose_variant

LABELS_FORMAT = "simlidar-camera-frame/1"


def _png(path: Path, array: np.ndarray) -> None:
    a = np.ascontiguousarray(array)
    if a.dtype == np.uint16 and a.ndim != 2:
        raise ValueError(f"{path}: a 16-bit image must be single-channel")
    img = Image.fromarray(a)  # uint16 (H,W) -> 16-bit grey (I;16), uint8 (H,W) -> L, (H,W,3) -> RGB
    with atomic_path(path, suffix=".png") as tmp:
        img.save(tmp, format="PNG")


def write_depth(path: str | Path, depth: np.ndarray) -> Path:
    """Write a (H,W) float32 depth image (metres, inf allowed) as a one-channel OpenEXR file, atomically."""
    # lazy: Mitsuba loads only when it renders or casts
    import mitsuba as mi

    choose_variant()
    path = Path(path)
    bitmap = mi.Bitmap(np.ascontiguousarray(depth, dtype=np.float32))
    with atomic_path(path, suffix=".exr") as tmp:
        bitmap.write(str(tmp))
    return path


def read_depth(path: str | Path) -> np.ndarray:
    """(H,W) float32 depth image (metres) written by ``write_depth``."""
    # lazy: Mitsuba loads only when it renders or casts
    import mitsuba as mi

    choose_variant()
    a = np.array(mi.Bitmap(str(path)), dtype=np.float32)
    return a[..., 0] if a.ndim == 3 else a


def _json_safe(a: np.ndarray) -> Any:
    """A nested list with NaN as null (JSON has no NaN)."""
    a = np.asarray(a, dtype=np.float64)
    if a.ndim == 0:
        return None if not math.isfinite(float(a)) else float(a)
    return [_json_safe(x) for x in a]


def frame_labels(frame, index: int, files: dict[str, str] | None = None, time_s: float | None = None) -> dict:
    """The JSON-able labels of a ``CameraFrame`` (what ``write_frame`` writes)."""
    people = []
    for k, pid in enumerate(frame.instance_ids.tolist()):
        box = frame.boxes[k]
        vbox = frame.visible_boxes[k]
        people.append({
            "instance_id": int(pid), "instance_value": int(pid) + 1,
            "pixels": int(np.count_nonzero(frame.instance == pid + 1)),
            "joints_uv": _json_safe(frame.joints_uv[k]),
            "joints_visible": [bool(v) for v in frame.joints_visible[k]],
            "box": _json_safe(box) if np.all(np.isfinite(box)) else None,
            "visible_box": _json_safe(vbox) if np.all(np.isfinite(vbox)) else None,
        })
    return {
        "format": LABELS_FORMAT, "frame": int(index), "time_s": time_s,
        "camera": frame.camera.record(), "world_from_camera": frame.world_from_camera.tolist(),
        "render": {"spp": frame.spp, "seed": frame.seed},
        "conventions": {
            "pixels": "OpenCV: the centre of pixel (row j, column i) is (u, v) = (i, j); boxes are x0, y0, x1, y1",
            "camera_frame": "x right, y down, z forward (OpenCV); world z-up; LiDAR x forward, y left, z up; metres",
            "joints": "24 SMPL joints in SMPL order; uv distorted pixels, null behind the camera",
            "joints_visible": "in the image and the first surface on the camera-joint ray is the person's own skin "
                              "over the joint (its part, parent or child) or lies beyond the joint",
            "box": "amodal: projected mesh vertices in front of the camera, clipped to the image; null if out of view",
            "visible_box": "extent of the instance mask (pixel edges); null if no pixel shows the person",
            "depth": "float32 metres along the camera z axis, OpenEXR, inf where no surface",
            "instance": "uint16 PNG: 0 background/static, person instance_id k -> k + 1",
            "part": "uint8 PNG: SMPL part index + 1 of the person surface seen, 0 elsewhere",
        },
        "files": files or {},
        "people": people,
    }


def write_frame(folder: str | Path, index: int, frame, *, time_s: float | None = None) -> dict[str, Path]:
    """Write one ``CameraFrame`` under ``folder`` (module docstring); returns the paths by kind."""
    folder = Path(folder)
    stem = f"{int(index):06d}"
    rel = {"rgb": f"rgb/{stem}.png", "depth": f"depth/{stem}.exr", "instance": f"instance/{stem}.png",
           "part": f"part/{stem}.png", "labels": f"labels/{stem}.json"}
    paths = {k: folder / v for k, v in rel.items()}
    _png(paths["rgb"], frame.rgb)
    write_depth(paths["depth"], frame.depth)
    _png(paths["instance"], frame.instance.astype(np.uint16))
    _png(paths["part"], frame.part.astype(np.uint8))
    labels = frame_labels(frame, index, {k: v for k, v in rel.items() if k != "labels"}, time_s)
    write_text_atomic(paths["labels"], json.dumps(labels, indent=1, allow_nan=False) + "\n")
    return paths


def depth_colors(depth: np.ndarray, near: float | None = None, far: float | None = None) -> np.ndarray:
    """(N,3) uint8 colours of depths (m): red (near) through yellow, green and cyan to blue (far);
    ``near``/``far`` default to the depths' range."""
    d = np.asarray(depth, dtype=np.float64).reshape(-1)
    lo = float(np.nanmin(d)) if near is None else float(near)
    hi = float(np.nanmax(d)) if far is None else float(far)
    x = np.clip((d - lo) / max(hi - lo, 1e-12), 0.0, 1.0)
    hue = 4.0 * x                                           # 0 red, 1 yellow, 2 green, 3 cyan, 4 blue
    r = np.clip(2.0 - hue, 0, 1)
    g = np.clip(np.minimum(hue, 4.0 - hue), 0, 1)
    b = np.clip(hue - 2.0, 0, 1)
    return np.round(np.stack([r, g, b], 1) * 255).astype(np.uint8)


def draw_points(rgb: np.ndarray, uv: np.ndarray, colors, radius: int = 1) -> np.ndarray:
    """A copy of ``rgb`` (H,W,3) uint8 with a (2 radius + 1)-pixel square of ``colors`` ((3,) or
    (N,3) uint8) at each pixel ``uv`` (N,2) (OpenCV centres; NaN or outside the image: skipped).
    Where squares overlap, the later point wins (deterministic). Numpy only."""
    img = np.array(rgb, dtype=np.uint8, copy=True)
    if img.ndim != 3 or img.shape[2] != 3:
        raise ValueError(f"draw_points: rgb must be (H,W,3), got {img.shape}")
    h, w = img.shape[:2]
    uv = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
    col = np.asarray(colors)
    col = np.broadcast_to(col.reshape(-1, 3) if col.ndim > 1 else col.reshape(1, 3), (len(uv), 3)).astype(np.uint8)
    ok = np.all(np.isfinite(uv), axis=1)
    idx = np.nonzero(ok)[0]
    cu = np.floor(uv[idx, 0] + 0.5).astype(np.int64)
    cv = np.floor(uv[idx, 1] + 0.5).astype(np.int64)
    r = int(radius)
    du, dv = np.meshgrid(np.arange(-r, r + 1), np.arange(-r, r + 1))
    pu = (cu[:, None] + du.ravel()[None]).ravel()
    pv = (cv[:, None] + dv.ravel()[None]).ravel()
    who = np.repeat(idx, du.size)
    inside = (pu >= 0) & (pu < w) & (pv >= 0) & (pv < h)
    pu, pv, who = pu[inside], pv[inside], who[inside]
    lin = pv * w + pu
    order = np.argsort(who, kind="stable")[::-1]            # the last point first ...
    lin, who = lin[order], who[order]
    _, first = np.unique(lin, return_index=True)            # ... so each pixel keeps the last point
    img.reshape(-1, 3)[lin[first]] = col[who[first]]
    return img
