"""The camera frames a sequence file records (docs/FORMAT.md, "Cameras"): one reader for every tool.

    from simlidar.camera.sequence import camera_frames
    for cam in camera_frames("DIR/sequences/00000_....h5"):
        cam.name, cam.camera                  # the Camera (intrinsics, distortion, camera_from_lidar, fps, exposure)
        cam.time_s[k], cam.lidar_frame[k]     # mid-exposure time (s since the sequence start), its LiDAR frame
        cam.world_from_camera[k]              # (4,4) camera (OpenCV: x right, y down, z forward) -> world
        cam.images["rgb"][k]                  # Path of frame k's RGB image (also depth, instance, part, labels)

A generation with cameras (``sensors[i].cameras``, docs/GENERATE.md) writes the images of
sequence ``DIR/sequences/<stem>.h5`` under ``DIR/cameras/<stem>/<camera name>/`` in
``simlidar.camera.io.write_frame``'s layout, and records in the sequence file a group
``cameras/<name>`` per camera: datasets ``time_s`` (N,) float64, ``lidar_frame`` (N,) int32,
``world_from_camera`` (N,4,4) float64, and attributes ``camera`` (JSON, ``Camera.record()``),
``folder`` (the image folder, relative to the sequence file's folder), ``files`` (JSON: kind ->
the file name pattern of frame k, a Python format string), ``spp``, ``exposure_start`` (a note).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np

from simlidar.camera.model import Camera
from simlidar.limits import parse_json

# the per-frame files of simlidar.camera.io.write_frame, by kind (frame k -> pattern.format(k))
FILES = {"rgb": "rgb/{:06d}.png", "depth": "depth/{:06d}.exr", "instance": "instance/{:06d}.png",
         "part": "part/{:06d}.png", "labels": "labels/{:06d}.json"}
GROUP = "cameras"


def image_folder(sequence_stem: str, camera_name: str) -> str:
    """The images of a sequence's camera, relative to the dataset folder: ``cameras/<stem>/<name>``."""
    return f"{GROUP}/{sequence_stem}/{camera_name}"


def camera_from_record(record: dict) -> Camera:
    """The ``Camera`` of a ``Camera.record()`` dict."""
    d = [float(x) for x in record.get("dist_coeffs", [0.0] * 5)]
    return Camera(fx=float(record["fx"]), fy=float(record["fy"]), cx=float(record["cx"]), cy=float(record["cy"]),
                  width=int(record["width"]), height=int(record["height"]), k1=d[0], k2=d[1], p1=d[2], p2=d[3], k3=d[4],
                  camera_from_lidar=np.asarray(record["camera_from_lidar"], dtype=np.float64), fps=float(record["fps"]),
                  exposure_s=float(record["exposure_s"]), name=str(record["name"]))


@dataclass(frozen=True, eq=False)
class CameraStream:
    """One camera of a sequence: its ``name``, ``camera``, ``spp``, per frame k the mid-exposure
    time ``time_s[k]`` (s since the sequence start; exposure from ``time_s - exposure_s / 2``),
    the LiDAR frame ``lidar_frame[k]`` whose sweep contains it, the pose ``world_from_camera[k]``
    (4,4), and ``images[kind][k]`` the paths of its files (kinds: rgb, depth, instance, part,
    labels; ``folder`` is where they lie)."""

    name: str
    camera: Camera
    spp: int
    time_s: np.ndarray
    lidar_frame: np.ndarray
    world_from_camera: np.ndarray
    folder: Path
    images: dict[str, tuple[Path, ...]]

    def __len__(self) -> int:
        return len(self.time_s)

    def nearest(self, time_s: float) -> int:
        """The frame whose mid-exposure time is nearest ``time_s`` (s; the earlier on a tie)."""
        return int(np.argmin(np.abs(self.time_s - float(time_s))))


def camera_frames(sequence_path: str | os.PathLike) -> list[CameraStream]:
    """Every camera a sequence file records, in the order of its sensor entry's ``cameras`` (an
    empty list for a sequence without cameras). Image paths are resolved from the file's folder."""
    path = Path(sequence_path)
    out = []
    with h5py.File(path, "r") as f:
        if GROUP not in f:
            return []
        order = parse_json(f[GROUP].attrs.get("order", "[]"), f"{path}: cameras.order") or sorted(f[GROUP].keys())
        for name in order:
            g = f[GROUP][name]
            camera = camera_from_record(parse_json(g.attrs["camera"], f"{path}: {name}.camera"))
            folder = (path.parent / str(g.attrs["folder"])).resolve()
            files = parse_json(g.attrs["files"], f"{path}: {name}.files")
            n = len(g["time_s"])
            out.append(CameraStream(name=name, camera=camera, spp=int(g.attrs["spp"]), time_s=g["time_s"][()],
                                    lidar_frame=g["lidar_frame"][()], world_from_camera=g["world_from_camera"][()],
                                    folder=folder,
                                    images={kind: tuple(folder / pattern.format(k) for k in range(n))
                                            for kind, pattern in files.items()}))
    return out
