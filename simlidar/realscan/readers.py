"""``read_frames``: real sweeps with their annotated boxes, whatever the layout.

- a KITTI object root (``velodyne/``, ``label_2/``, ``calib/``), or one ``velodyne/*.bin`` in it:
  the labels, taken into the Velodyne frame (``simlidar.realscan.kitti``);
- a point file (``.bin`` 4 or 5 floats, ``.pcd``, ``.ply``, ``.npy``, ``.h5``) with a box file
  (JSON or CSV, ``simlidar.realscan.boxes``), or a nuScenes ``.pcd.bin`` with its mmdetection3d
  info ``.pkl`` (``simlidar.realscan.nuscenes``);
- a ROS 2 recording (``.mcap`` or a rosbag2 folder, ``PointCloud2``) with a box file whose
  ``frame`` is the message's index on the topic or its header stamp in ns.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from simlidar.errors import fail
from simlidar.realscan.boxes import Box3D, read_box_file
from simlidar.realscan.frame import RealFrame
from simlidar.realscan.kitti import is_kitti_path, read_kitti
from simlidar.realscan.nuscenes import NUSCENES_SENSOR, read_info_boxes
from simlidar.realscan.pointfile import read_point_file
from simlidar.realscan.ros import read_recording


def attach_boxes(frames: list[RealFrame], entries: list[tuple[str | None, Box3D]], source: str) -> list[RealFrame]:
    """``frames`` with the box file's boxes added to the frames they name (``RealFrame.keys``; no
    frame: the only frame). A box naming no frame read is a one-line error."""
    by_key = {k: i for i, f in enumerate(frames) for k in f.keys}
    extra: dict[int, list[Box3D]] = {}
    for n, (key, box) in enumerate(entries):
        if key is None:
            if len(frames) != 1:
                raise fail(source, f"box {n}", f"a 'frame' (the recording has {len(frames)} frames)")
            i = 0
        elif key in by_key:
            i = by_key[key]
        else:
            names = ", ".join(f.frame_id for f in frames[:5]) + (", ..." if len(frames) > 5 else "")
            raise fail(source, f"box {n} frame {key}", f"a frame read from the scan ({names}; or an index / stamp in ns)")
        extra.setdefault(i, []).append(box)
    return [f.with_boxes(f.boxes + extra.get(i, [])) for i, f in enumerate(frames)]


def _nuscenes(frame: RealFrame, pkl: Path) -> RealFrame:
    boxes = read_info_boxes(pkl)
    name = Path(frame.source).name
    if name not in boxes:
        raise fail(str(pkl), "lidar_path", f"an entry for {name} (found {len(boxes)} others)")
    return replace(frame, boxes=boxes[name], sensor=NUSCENES_SENSOR)


def read_frames(path: str | Path, *, boxes: str | Path | None = None, bin_columns: int | None = None,
                topic: str | None = None) -> list[RealFrame]:
    """Every sweep at ``path`` with its boxes (module docstring: the layouts). ``boxes``: the box
    file (JSON, CSV, or an mmdetection3d ``.pkl``) for a point file or a recording; ``bin_columns``:
    4 or 5 floats a point of a raw ``.bin`` (None: from its size); ``topic``: a recording's
    PointCloud2 topic (None: ``/points`` or the only one)."""
    path = Path(path)
    if not path.exists():
        raise fail(str(path), None, "no such scan file or folder")
    kitti = is_kitti_path(path)
    if kitti:
        if boxes is not None:
            raise fail("--boxes", str(boxes), "no box file for a KITTI layout (its label_2 holds the boxes)")
        return read_kitti(path)
    if path.is_dir() or path.suffix.lower() == ".mcap":
        if path.is_dir() and not (path / "metadata.yaml").is_file():
            raise fail(str(path), None, "a KITTI root (velodyne/, label_2/, calib/) or a rosbag2 folder (metadata.yaml)")
        frames = read_recording(path, topic=topic)
    else:
        frames = [read_point_file(path, bin_columns=bin_columns)]
    if boxes is None:
        return frames
    boxes = Path(boxes)
    if boxes.suffix.lower() == ".pkl":
        if len(frames) != 1:
            raise fail(str(boxes), None, "an info pickle goes with one point file")
        return [_nuscenes(frames[0], boxes)]
    return attach_boxes(frames, read_box_file(boxes), str(boxes))
