"""Sequences as ROS 2 recordings: a standalone MCAP file or a rosbag2 folder (``simlidar export``).

Messages are the ROS 2 Humble definitions from rosbags' type store, serialised to CDR by rosbags;
the containers are written by the ``mcap`` library (``.mcap``, profile ``ros2``, schemas in
``ros2msg`` text, so Foxglove and ``ros2 bag`` read them) and by rosbags (a rosbag2 folder,
``metadata.yaml`` version 8 + sqlite3 ``.db3`` or ``.mcap`` storage). Topics, one message of each per frame:

    /points        sensor_msgs/msg/PointCloud2     every point field (docs/FORMAT.md), frame_id "sensor",
                                                   stamp = the sweep's start; the per-point ``time`` is
                                                   seconds since that stamp
    /tf            tf2_msgs/msg/TFMessage          "world" -> "sensor": frames/world_from_sensor (a moving
                                                   platform: also frames/world_from_sensor_end, stamped at
                                                   the sweep's end, so two per frame)
    /people/skeleton visualization_msgs/msg/MarkerArray  per person k: ns "person_k", a LINE_LIST of the 23
                                                   SMPL bones (id 0) and a SPHERE_LIST of the 24 joints
                                                   (id 1), frame_id "sensor" (people/joints_sensor),
                                                   stamp = people/time_s (when the labels are taken)
    /people/smpl   std_msgs/msg/String             JSON: per person id, betas, pose (72, axis-angle) and
                                                   trans in the sensor frame, num_points, time

A sequence generated with cameras (``simlidar.camera.sequence``) adds, per camera NAME:

    /camera/NAME/image_raw    sensor_msgs/msg/Image       the RGB image, rgb8, frame_id "NAME_optical"
                                                          (OpenCV: x right, y down, z forward), stamp =
                                                          the mid-exposure time
    /camera/NAME/camera_info  sensor_msgs/msg/CameraInfo  intrinsics, "plumb_bob" distortion (k1 k2 p1 p2
                                                          k3), R = identity, P = [K | 0]; same stamp
    /tf_static                tf2_msgs/msg/TFMessage      once: "sensor" -> "NAME_optical" (the camera's
                                                          camera_from_lidar, inverted)

Times: the simulated clock, ``start_time_s`` + ``frames/time_s`` (log time = header stamp of the
cloud), nanoseconds. Sensor frame x forward, y left, z up; world z-up; metres.

:func:`export_bytes` bounds a recording's size before it is written (``simlidar export`` refuses
one the free space cannot hold unless ``--no-space-check``): both formats carry the same CDR
messages, counted uncompressed (MCAP's zstd chunks only make the file smaller).
"""

from __future__ import annotations

import errno
import json
import os
import shutil
import sqlite3
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

import numpy as np
from PIL import Image
from scipy.spatial.transform import Rotation

from simlidar.atomic import WRITE_ERRNOS, atomic_path
from simlidar.body import SMPL_PARENTS
from simlidar.camera.sequence import camera_frames
from simlidar.errors import fail
from simlidar.formats.sequence import SequenceFile
from simlidar.limits import parse_yaml
from simlidar.point_fields import POINT_FIELDS

FORMATS = ("mcap", "rosbag2")
TOPICS = {
    "/points": "sensor_msgs/msg/PointCloud2",
    "/tf": "tf2_msgs/msg/TFMessage",
    "/people/skeleton": "visualization_msgs/msg/MarkerArray",
    "/people/smpl": "std_msgs/msg/String",
}
BONES = np.array([(p, c) for c, p in enumerate(SMPL_PARENTS) if p >= 0], np.int64)  # (23, 2)
# numpy dtype -> sensor_msgs/PointField datatype
POINTFIELD_TYPES = {"int8": 1, "uint8": 2, "int16": 3, "uint16": 4, "int32": 5, "uint32": 6, "float32": 7, "float64": 8}
FRAME_BYTES = 2048  # a frame's /tf messages (two on a moving platform) and its cloud's header and field list
PERSON_FRAME_BYTES = 6144  # a person's two skeleton markers (47 + 24 points and their fields) and SMPL JSON (85 numbers)
MESSAGE_BYTES = 256  # a message's framing and index entries (MCAP record and chunk index; a SQLite row and its index)
CAMERA_INFO_BYTES = 1024  # a camera_info message
RECORDING_BYTES = 1 << 16  # schemas, metadata.yaml, the containers' headers and summaries
_PEOPLE_RGB = [(0.12, 0.47, 0.71), (1.0, 0.5, 0.05), (0.17, 0.63, 0.17), (0.84, 0.15, 0.16), (0.58, 0.4, 0.74)]


@dataclass
class ExportOptions:
    """``start_time_s``: the clock value of the sequence's first sweep (s); frame ids of the sensor
    and the world; ``storage`` of a rosbag2 folder (``sqlite3`` or ``mcap``)."""

    start_time_s: float = 0.0
    sensor_frame: str = "sensor"
    world_frame: str = "world"
    storage: str = "sqlite3"


def typestore():
    """rosbags' ROS 2 Humble type store (message classes, definitions, CDR)."""
    try:
        # lazy: rosbags loads only for the ROS 2 export
        from rosbags.typesys import Stores, get_typestore
    except ImportError as e:
        raise fail("simlidar export", None, f"the rosbags package (pip install 'rosbags>=0.10,<0.12'): {e}") from None
    return get_typestore(Stores.ROS2_HUMBLE)


def _ns(t_s: float) -> int:
    return int(round(t_s * 1e9))


def _stamp(ts, t_s: float):
    ns = _ns(t_s)
    return ts.types["builtin_interfaces/msg/Time"](sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def _header(ts, t_s: float, frame_id: str):
    return ts.types["std_msgs/msg/Header"](stamp=_stamp(ts, t_s), frame_id=frame_id)


def pointcloud2(ts, points: dict[str, np.ndarray], t_s: float, frame_id: str):
    """A PointCloud2 of one frame's points: every field, packed little-endian in the given order."""
    names = list(points)
    dtype = np.dtype([(k, np.asarray(points[k]).dtype.newbyteorder("<")) for k in names])
    for k in names:
        if dtype[k].name not in POINTFIELD_TYPES:
            raise fail("points", k, f"a PointField type ({', '.join(POINTFIELD_TYPES)}), got {dtype[k].name}")
    rec = np.empty(len(points[names[0]]), dtype)
    for k in names:
        rec[k] = points[k]
    PF = ts.types["sensor_msgs/msg/PointField"]
    fields = [PF(name=k, offset=dtype.fields[k][1], datatype=POINTFIELD_TYPES[dtype[k].name], count=1) for k in names]
    return ts.types["sensor_msgs/msg/PointCloud2"](
        header=_header(ts, t_s, frame_id), height=1, width=len(rec), fields=fields, is_bigendian=False,
        point_step=dtype.itemsize, row_step=dtype.itemsize * len(rec), data=rec.view(np.uint8).reshape(-1), is_dense=True,
    )  # fmt: skip


def tf_message(ts, world_from_sensor: np.ndarray, t_s: float, parent: str, child: str):
    """A TFMessage holding ``parent`` -> ``child`` = ``world_from_sensor`` (4x4)."""
    t = ts.types
    qx, qy, qz, qw = Rotation.from_matrix(world_from_sensor[:3, :3]).as_quat()
    x, y, z = (float(v) for v in world_from_sensor[:3, 3])
    tr = t["geometry_msgs/msg/Transform"](translation=t["geometry_msgs/msg/Vector3"](x=x, y=y, z=z),
                                          rotation=t["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw))  # fmt: skip
    return t["tf2_msgs/msg/TFMessage"](transforms=[t["geometry_msgs/msg/TransformStamped"](
        header=_header(ts, t_s, parent), child_frame_id=child, transform=tr)])  # fmt: skip


def _marker(ts, kind: int, ns: str, mid: int, pts: np.ndarray, rgb, scale: float, t_s: float, frame_id: str, life_s: float):
    t = ts.types
    P = t["geometry_msgs/msg/Point"]
    life = _ns(life_s)
    return t["visualization_msgs/msg/Marker"](
        header=_header(ts, t_s, frame_id), ns=ns, id=mid, type=kind, action=0,
        pose=t["geometry_msgs/msg/Pose"](position=P(x=0.0, y=0.0, z=0.0),
                                         orientation=t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0)),
        scale=t["geometry_msgs/msg/Vector3"](x=scale, y=scale, z=scale),
        color=t["std_msgs/msg/ColorRGBA"](r=rgb[0], g=rgb[1], b=rgb[2], a=1.0),
        lifetime=t["builtin_interfaces/msg/Duration"](sec=life // 1_000_000_000, nanosec=life % 1_000_000_000),
        frame_locked=False, points=[P(x=float(a), y=float(b), z=float(c)) for a, b, c in pts], colors=[],
        texture_resource="", texture=t["sensor_msgs/msg/CompressedImage"](header=_header(ts, 0.0, ""), format="",
                                                                          data=np.zeros(0, np.uint8)),
        uv_coordinates=[], text="", mesh_resource="",
        mesh_file=t["visualization_msgs/msg/MeshFile"](filename="", data=np.zeros(0, np.uint8)), mesh_use_embedded_materials=False,
    )  # fmt: skip


def skeleton_markers(ts, joints: np.ndarray, times_s: np.ndarray, frame_id: str, life_s: float):
    """A MarkerArray of K skeletons (K, 24, 3): per person k (1-based) ns ``person_k``, id 0 = the
    23 bones as a LINE_LIST (parent, child pairs), id 1 = the 24 joints as a SPHERE_LIST."""
    markers = []
    for k, (j, t_s) in enumerate(zip(joints, times_s), start=1):
        rgb = _PEOPLE_RGB[(k - 1) % len(_PEOPLE_RGB)]
        markers.append(_marker(ts, 5, f"person_{k}", 0, j[BONES].reshape(-1, 3), rgb, 0.03, t_s, frame_id, life_s))
        markers.append(_marker(ts, 7, f"person_{k}", 1, j, rgb, 0.06, t_s, frame_id, life_s))
    return ts.types["visualization_msgs/msg/MarkerArray"](markers=markers)


def _sweep_period(attrs: dict, times: np.ndarray) -> float:
    """One sweep, s: 1 / the sensor's rate_hz (resolved sensor YAML), else the frame interval."""
    try:
        return 1.0 / float((parse_yaml(attrs.get("sensor", ""), "sensor") or {})["rate_hz"])
    except (KeyError, TypeError, ValueError, ZeroDivisionError):  # a SimlidarError is a ValueError
        return float(np.median(np.diff(times))) if len(times) > 1 else 0.1


def sequence_topics(seq_path: str | Path) -> dict[str, str]:
    """Topic -> message type of a sequence's recording: ``TOPICS`` plus its cameras' topics."""
    cams = camera_frames(seq_path)
    out = dict(TOPICS)
    if cams:
        out["/tf_static"] = "tf2_msgs/msg/TFMessage"
    for cam in cams:
        out[f"/camera/{cam.name}/image_raw"] = "sensor_msgs/msg/Image"
        out[f"/camera/{cam.name}/camera_info"] = "sensor_msgs/msg/CameraInfo"
    return out


def image_message(ts, rgb: np.ndarray, t_s: float, frame_id: str):
    """A sensor_msgs/Image of an (H,W,3) uint8 RGB image (encoding rgb8)."""
    h, w = rgb.shape[:2]
    return ts.types["sensor_msgs/msg/Image"](header=_header(ts, t_s, frame_id), height=h, width=w, encoding="rgb8",
                                             is_bigendian=0, step=3 * w, data=np.ascontiguousarray(rgb, np.uint8).reshape(-1))


def camera_info(ts, camera, t_s: float, frame_id: str):
    """A sensor_msgs/CameraInfo of a ``simlidar.camera.Camera``: K, plumb_bob D (OpenCV's k1 k2 p1 p2
    k3), R = I, P = [K | 0] (images are not rectified)."""
    t = ts.types
    K = np.asarray(camera.K, dtype=np.float64)
    P = np.hstack([K, np.zeros((3, 1))])
    roi = t["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0, width=0, do_rectify=False)
    return t["sensor_msgs/msg/CameraInfo"](
        header=_header(ts, t_s, frame_id), height=int(camera.height), width=int(camera.width), distortion_model="plumb_bob",
        d=np.asarray(camera.dist_coeffs, dtype=np.float64).reshape(-1), k=K.reshape(-1), r=np.eye(3).reshape(-1),
        p=P.reshape(-1), binning_x=0, binning_y=0, roi=roi)  # fmt: skip


def _camera_messages(ts, seq_path, times, opts: ExportOptions) -> dict[int, list[tuple[str, int, object]]]:
    """The cameras' messages by the LiDAR frame whose sweep holds them (-1: the /tf_static, first)."""
    out: dict[int, list] = {}
    for cam in camera_frames(seq_path):
        frame_id = f"{cam.name}_optical"
        out.setdefault(-1, []).append(("/tf_static", _ns(times[0] if len(times) else 0.0), tf_message(
            ts, np.linalg.inv(cam.camera.camera_from_lidar), times[0] if len(times) else 0.0, opts.sensor_frame, frame_id)))
        for k in range(len(cam)):
            t_s = float(cam.time_s[k]) + opts.start_time_s
            with Image.open(cam.images["rgb"][k]) as im:
                rgb = np.asarray(im.convert("RGB"))
            msgs = [(f"/camera/{cam.name}/image_raw", _ns(t_s), image_message(ts, rgb, t_s, frame_id)),
                    (f"/camera/{cam.name}/camera_info", _ns(t_s), camera_info(ts, cam.camera, t_s, frame_id))]
            out.setdefault(int(cam.lidar_frame[k]), []).extend(msgs)
    return out


def sequence_messages(seq_path: str | Path, opts: ExportOptions = ExportOptions()) -> Iterator[tuple[str, int, object]]:
    """(topic, log time ns, message) of every frame of a sequence file, in frame order (a camera's
    messages after its LiDAR frame's)."""
    ts = typestore()
    with SequenceFile(seq_path) as seq:
        poses = seq.f["frames/world_from_sensor"][()]
        times = seq.f["frames/time_s"][()] + opts.start_time_s
        joints, ptime = seq.people("joints_sensor"), seq.people("time_s") + opts.start_time_s
        betas, pose_s, trans_s, npts = seq.people("betas"), seq.people("pose_sensor"), seq.people("trans_sensor"), seq.people("num_points")
        life = _sweep_period(seq.attrs, times)
        stored = list(seq.f["points"].keys())
        order = [k for k in POINT_FIELDS if k in stored] + sorted(set(stored) - set(POINT_FIELDS))  # x, y, z first
        ends = seq.f["frames/world_from_sensor_end"][()] if "world_from_sensor_end" in seq.f["frames"] else None
        cameras = _camera_messages(ts, seq_path, times, opts)
        yield from cameras.get(-1, [])
        for f in range(len(seq)):
            t_ns = _ns(times[f])
            yield "/tf", t_ns, tf_message(ts, poses[f], times[f], opts.world_frame, opts.sensor_frame)
            if ends is not None:  # a moving platform: the pose at the sweep's end too, for deskewing by tf
                t_end = times[f] + life
                yield "/tf", _ns(t_end), tf_message(ts, ends[f], t_end, opts.world_frame, opts.sensor_frame)
            yield "/points", t_ns, pointcloud2(ts, seq.frame(f, order), times[f], opts.sensor_frame)
            yield "/people/skeleton", t_ns, skeleton_markers(ts, joints[f], ptime[f], opts.sensor_frame, life)
            people = [{"id": k + 1, "betas": betas[k].tolist(), "pose": pose_s[f, k].tolist(), "trans": trans_s[f, k].tolist(),
                       "num_points": int(npts[f, k]), "time_s": float(ptime[f, k])} for k in range(joints.shape[1])]  # fmt: skip
            doc = {"frame": f, "frame_id": opts.sensor_frame, "convention": "SMPL, sensor frame, metres, radians", "people": people}
            yield "/people/smpl", t_ns, ts.types["std_msgs/msg/String"](data=json.dumps(doc))
            yield from cameras.get(f, [])


def write_mcap(seq_path: str | Path, out: str | Path, opts: ExportOptions = ExportOptions()) -> dict[str, int]:
    """Write a sequence as one ``.mcap`` file (ros2 profile); returns messages per topic."""
    # lazy: mcap loads only for the MCAP export
    from mcap.well_known import MessageEncoding, SchemaEncoding
    from mcap.writer import CompressionType, Writer

    ts = typestore()
    topics = sequence_topics(seq_path)
    counts = {t: 0 for t in topics}
    with atomic_path(out, suffix=".mcap") as tmp, open(tmp, "wb") as fh:
        w = Writer(fh, compression=CompressionType.ZSTD)
        w.start(profile="ros2", library="simlidar")
        channels = {}
        for topic, typename in topics.items():
            text, _ = ts.generate_msgdef(typename, ros_version=2)
            schema = w.register_schema(name=typename, encoding=SchemaEncoding.ROS2, data=text.encode())
            channels[topic] = w.register_channel(topic=topic, message_encoding=MessageEncoding.CDR, schema_id=schema)
        for topic, t_ns, msg in sequence_messages(seq_path, opts):
            data = ts.serialize_cdr(msg, topics[topic])
            w.add_message(channel_id=channels[topic], log_time=t_ns, publish_time=t_ns, data=bytes(data), sequence=counts[topic])
            counts[topic] += 1
        w.finish()
    return counts


def write_rosbag2(seq_path: str | Path, out: str | Path, opts: ExportOptions = ExportOptions()) -> dict[str, int]:
    """Write a sequence as a rosbag2 folder ``out`` (which must not exist yet); returns messages per topic."""
    # lazy: rosbags loads only for the ROS 2 export
    from rosbags.rosbag2 import StoragePlugin, Writer

    ts = typestore()
    out = Path(out)
    if out.exists():
        raise fail(str(out), None, "a new rosbag2 folder (it exists; remove it or pick another --out)")
    if opts.storage not in ("sqlite3", "mcap"):
        raise fail("--storage", opts.storage, "sqlite3 or mcap")
    plugin = StoragePlugin.MCAP if opts.storage == "mcap" else StoragePlugin.SQLITE3
    out.parent.mkdir(parents=True, exist_ok=True)
    partial = out.parent / f".{out.name}.partial"  # the bag is built inside, under its final name
    shutil.rmtree(partial, ignore_errors=True)
    partial.mkdir()
    tmp = partial / out.name
    topics = sequence_topics(seq_path)
    counts = {t: 0 for t in topics}
    try:
        with Writer(tmp, version=8, storage_plugin=plugin) as w:
            conns = {topic: w.add_connection(topic, typename, typestore=ts) for topic, typename in topics.items()}
            for topic, t_ns, msg in sequence_messages(seq_path, opts):
                w.write(conns[topic], t_ns, ts.serialize_cdr(msg, topics[topic]))
                counts[topic] += 1
        os.replace(tmp, out)  # the bag appears complete or not at all
    except (OSError, sqlite3.Error) as e:  # a failed write names the bag, not its partial folder
        raise _bag_write_error(e, out) from e
    finally:
        shutil.rmtree(partial, ignore_errors=True)
    return counts


def _bag_write_error(e: Exception, out: Path) -> Exception:
    """The ``OSError`` naming the bag ``out`` for a failed write ``e``: an ``OSError`` of
    ``simlidar.atomic.WRITE_ERRNOS``, or the SQLite error of a full, read-only or failing disk
    ("database or disk is full"); ``e`` itself otherwise."""
    code = e.errno if isinstance(e, OSError) and e.errno in WRITE_ERRNOS else None
    if not isinstance(e, OSError):
        text = str(e).lower()
        marks = (("full", errno.ENOSPC), ("readonly", errno.EROFS), ("read-only", errno.EROFS), ("disk i/o", errno.EIO))
        code = next((c for m, c in marks if m in text), None)
    return e if code is None else OSError(code, os.strerror(code), str(out))


def export_bytes(seq_path: str | Path) -> int:
    """An upper bound of the bytes ``seq_path``'s recording takes, in either format: every stored
    point at its PointCloud2 size (the stored fields' bytes), each frame's other messages, each
    camera image as rgb8 (``FRAME_BYTES`` and the constants beside it)."""
    with SequenceFile(seq_path) as seq:
        point_step = sum(ds.dtype.itemsize for ds in seq.f["points"].values())
        points, frames = int(seq.offsets[-1]), len(seq)
        people = seq.f["people/joints_sensor"].shape[1] if "people/joints_sensor" in seq.f else 0
    total = points * point_step + frames * (FRAME_BYTES + people * PERSON_FRAME_BYTES + 5 * MESSAGE_BYTES)
    for cam in camera_frames(seq_path):
        total += len(cam) * (3 * cam.camera.width * cam.camera.height + CAMERA_INFO_BYTES + 2 * MESSAGE_BYTES)
    return total + RECORDING_BYTES


def export_sequence(seq_path: str | Path, out: str | Path, fmt: str, opts: ExportOptions = ExportOptions()) -> dict[str, int]:
    """Export one sequence file as ``fmt`` (``mcap`` or ``rosbag2``) to ``out``."""
    if fmt == "mcap":
        return write_mcap(seq_path, out, opts)
    if fmt == "rosbag2":
        return write_rosbag2(seq_path, out, opts)
    raise fail("--format", fmt, f"one of {', '.join(FORMATS)}")
