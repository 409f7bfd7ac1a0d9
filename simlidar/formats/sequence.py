"""Sequence files (HDF5): ragged points per frame in CSR layout plus per-frame ground truth.

Schema (``docs/FORMAT.md`` is the reference; bump ``FORMAT_VERSION`` when it changes):

    /points/<field>            (P,)       every per-point field of ``simlidar.point_fields.POINT_FIELDS``
    /frames/offsets            (F+1,)     int64; frame f's points are rows offsets[f]:offsets[f+1]
    /frames/time_s             (F,)       float64 sweep start time (s since sequence start)
    /frames/world_from_sensor  (F,4,4)    float64 sensor pose
    /people/<field>            (F,K,...)  per-frame ground truth per person (see ``PEOPLE_FIELDS``)
    /people/betas              (K,B)      float64
    /cameras/<name>/time_s     (N,)       float64 mid-exposure times (only with cameras; ``write_camera``)
    /cameras/<name>/lidar_frame (N,)      int32 the LiDAR frame whose sweep contains that time
    /cameras/<name>/world_from_camera (N,4,4) float64 (camera frame: OpenCV, x right, y down, z forward)
    attrs: format_version, config (JSON), sensor (YAML), scene, motions, body_model, seed, software

Writes stream into chunked, resizable datasets, ``FLUSH_FRAMES`` frames at a time (memory stays
flat), under a temporary name; the caller renames on success (``simlidar.atomic``); the points'
chunks are compressed on threads (``simlidar.formats.chunks``). Files are byte-identical for
identical input, whatever the thread count (no timestamps: ``track_times=False``, fixed chunking
and compression).
"""

from __future__ import annotations

import json
import os
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import h5py
import numpy as np

from simlidar.formats.chunks import ChunkStream
from simlidar.formats.hdf5_out import discard
from simlidar.limits import check_dataset, parse_json
from simlidar.parallel import threads
from simlidar.point_fields import POINT_FIELDS

FORMAT_VERSION = 1
POINT_CHUNK = 65536
FLUSH_FRAMES = 16  # frames buffered per write (memory stays flat; far fewer HDF5 calls)

# per-frame, per-person ground truth: name -> (trailing shape, dtype)
PEOPLE_FIELDS: dict[str, tuple[tuple[int, ...], str]] = {
    "pose": ((72,), "float64"),            # SMPL axis-angle, root in the world frame
    "trans": ((3,), "float64"),            # SMPL translation, world frame, m
    "pose_sensor": ((72,), "float64"),     # root converted into the sensor frame (docs/CONVENTIONS.md)
    "trans_sensor": ((3,), "float64"),     # translation converted into the sensor frame
    "joints_world": ((24, 3), "float32"),  # SMPL joints with the person's betas, world frame, m
    "joints_sensor": ((24, 3), "float32"), # the same joints in the sensor frame
    "num_points": ((), "int32"),           # returns labelled as this person in this frame
    "time_s": ((), "float64"),             # time the ground truth is taken at (mid-time of the person's columns)
}


class SequenceWriter:
    """Append frames to a new sequence file. Use as a context manager."""

    def __init__(self, path: str | os.PathLike, num_people: int, betas: np.ndarray, attrs: dict,
                 store_vertices: int = 0, moving: bool = False, platform_samples=None,
                 extra_point_fields: dict[str, str] | None = None):
        self.path = Path(path)
        self.f = h5py.File(self.path, "w", libver=("earliest", "v110"), track_order=False)
        self.num_people = num_people
        kw = dict(compression="gzip", compression_opts=1, shuffle=True, track_times=False)
        self._pool = ThreadPoolExecutor(threads(), thread_name_prefix="simlidar-deflate")
        self.points = {}
        g = self.f.create_group("points", track_order=False)
        for name, dt in {**POINT_FIELDS, **(extra_point_fields or {})}.items():  # extras: e.g. the deskewed x, y, z
            ds = g.create_dataset(name, shape=(0,), maxshape=(None,), dtype=dt, chunks=(POINT_CHUNK,), **kw)
            self.points[name] = ChunkStream(ds, self._pool)
        fr = self.f.create_group("frames")
        self.frames_time = fr.create_dataset("time_s", shape=(0,), maxshape=(None,), dtype="float64", chunks=(1024,), track_times=False)
        self.frames_pose = fr.create_dataset("world_from_sensor", shape=(0, 4, 4), maxshape=(None, 4, 4), dtype="float64",
                                             chunks=(256, 4, 4), track_times=False)
        self.frames_pose_end = None
        if moving:  # a moving platform: frames/world_from_sensor is the pose at sweep start, this at its end
            self.frames_pose_end = fr.create_dataset("world_from_sensor_end", shape=(0, 4, 4), maxshape=(None, 4, 4),
                                                     dtype="float64", chunks=(256, 4, 4), track_times=False)
        if platform_samples is not None:  # a trajectory platform's rows (attribute platform holds the rest)
            self.f.create_group("platform").create_dataset("samples", data=np.asarray(platform_samples, dtype=np.float64),
                                                           track_times=False)
        self.offsets = [0]
        self._pending: list[tuple] = []  # frames appended but not yet written (at most FLUSH_FRAMES)
        pg = self.f.create_group("people")
        pg.create_dataset("betas", data=np.asarray(betas, dtype=np.float64).reshape(num_people, -1), track_times=False)
        self.people = {}
        fields = dict(PEOPLE_FIELDS)
        if store_vertices:
            fields["vertices"] = ((store_vertices, 3), "float32")
        for name, (shape, dt) in fields.items():
            self.people[name] = pg.create_dataset(
                name, shape=(0, num_people, *shape), maxshape=(None, num_people, *shape), dtype=dt,
                chunks=(16, num_people, *shape), track_times=False, **({"compression": "gzip", "compression_opts": 1} if name == "vertices" else {}))
        for k, v in attrs.items():
            self.f.attrs[k] = v if isinstance(v, (int, float, str)) else json.dumps(v, sort_keys=True)
        self.f.attrs["format_version"] = FORMAT_VERSION

    def append(self, points: dict[str, np.ndarray], time_s: float, world_from_sensor: np.ndarray, people: dict[str, np.ndarray],
               world_from_sensor_end: np.ndarray | None = None) -> None:
        """Append one frame: ``points`` (field -> (n,)), ``people`` (field -> (K, ...)); the sensor pose
        at the sweep's start (and, for a moving platform, ``world_from_sensor_end`` at its end).
        Frames are buffered and written ``FLUSH_FRAMES`` at a time (one write per dataset)."""
        self._pending.append((points, time_s, world_from_sensor, people, world_from_sensor_end))
        self.offsets.append(self.offsets[-1] + len(points["x"]))
        if len(self._pending) >= FLUSH_FRAMES:
            self._flush()

    def _flush(self) -> None:
        if not self._pending:
            return
        pending, self._pending = self._pending, []
        f0 = len(self.offsets) - 1 - len(pending)  # the first pending frame
        for name, stream in self.points.items():
            stream.append(np.concatenate([p[0][name] for p in pending]))
        f1 = f0 + len(pending)
        self.frames_time.resize((f1,))
        self.frames_time[f0:] = [p[1] for p in pending]
        self.frames_pose.resize((f1, 4, 4))
        self.frames_pose[f0:] = np.stack([p[2] for p in pending])
        if self.frames_pose_end is not None:
            self.frames_pose_end.resize((f1, 4, 4))
            self.frames_pose_end[f0:] = np.stack([p[4] for p in pending])
        for name, ds in self.people.items():
            ds.resize((f1, *ds.shape[1:]))
            ds[f0:] = np.stack([np.asarray(p[3][name], dtype=ds.dtype).reshape(ds.shape[1:]) for p in pending])

    def write_camera(self, name: str, time_s: np.ndarray, lidar_frame: np.ndarray, world_from_camera: np.ndarray,
                     attrs: dict) -> None:
        """Record one camera's frames (group ``cameras/<name>``): mid-exposure times (N,) s, the
        LiDAR frame of each (N,), the camera's world pose per frame (N,4,4) and ``attrs`` (JSON
        for anything not a number or a string). The reader is ``simlidar.camera.sequence``."""
        cams = self.f.require_group("cameras")
        g = cams.create_group(name)
        cams.attrs["order"] = json.dumps([*json.loads(cams.attrs.get("order", "[]")), name])  # the config's order
        g.create_dataset("time_s", data=np.asarray(time_s, dtype=np.float64).reshape(-1), track_times=False)
        g.create_dataset("lidar_frame", data=np.asarray(lidar_frame, dtype=np.int32).reshape(-1), track_times=False)
        g.create_dataset("world_from_camera", data=np.asarray(world_from_camera, dtype=np.float64).reshape(-1, 4, 4),
                         track_times=False)
        for k, v in attrs.items():
            g.attrs[k] = v if isinstance(v, (int, float, str)) else json.dumps(v, sort_keys=True)

    def close(self) -> None:
        """Write the frames still buffered and the offsets, and close the file. A failed write
        (a full disk: h5py's OSError) aborts the file (``abort``) and is raised again."""
        if not self.f:
            return
        try:
            self._flush()
            for stream in self.points.values():
                stream.close()
            self._pool.shutdown()
            self.f["frames"].create_dataset("offsets", data=np.asarray(self.offsets, dtype=np.int64), track_times=False)
            self.f.close()
        except BaseException:
            self.abort()
            raise
        self.f = None

    def abort(self) -> None:
        """Stop without finishing the file: pending chunks dropped, the file closed (emptied first:
        ``simlidar.formats.hdf5_out.discard``); the caller removes it."""
        if not self.f:
            return
        self._pool.shutdown(cancel_futures=True)
        for stream in self.points.values():
            stream.drop()
        f, self.f = self.f, None
        discard(f, self.path)

    def __enter__(self) -> "SequenceWriter":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()


class SequenceFile:
    """Read a sequence file: ``len(seq)`` frames, ``seq.frame(f)`` -> dict of point arrays."""

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        self.f = h5py.File(self.path, "r")
        for name in ("frames/offsets", *(f"people/{k}" for k in self.f.get("people", {}))):
            check_dataset(str(self.path), self.f[name])  # what this class reads whole
        self.offsets = self.f["frames/offsets"][()]

    def __len__(self) -> int:
        return len(self.offsets) - 1

    @property
    def attrs(self) -> dict:
        return dict(self.f.attrs)

    def config(self) -> dict:
        return parse_json(self.f.attrs["config"], f"{self.path}: config")

    def frame(self, f: int, fields: list[str] | None = None) -> dict[str, np.ndarray]:
        a, b = int(self.offsets[f]), int(self.offsets[f + 1])
        return {k: self.f["points"][k][a:b] for k in (fields or self.f["points"].keys())}

    def people(self, name: str) -> np.ndarray:
        return self.f["people"][name][()]

    def close(self) -> None:
        self.f.close()

    def __enter__(self) -> "SequenceFile":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
