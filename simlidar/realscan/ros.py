"""ROS 2 recordings: ``sensor_msgs/msg/PointCloud2`` messages from a standalone ``.mcap`` (read
with ``mcap``) or a rosbag2 folder (read with rosbags), deserialised by rosbags' CDR.

Each message becomes a RealFrame: its fields by the message's own PointField table (offsets,
datatypes, byte order, ``point_step``), frame id = its index on the topic, ``stamp_ns`` = its
header stamp (``simlidar export`` writes the sweep's start there; the per-point ``time`` is
seconds since it). Points are in the message's frame, taken as the sensor frame.
"""

from __future__ import annotations

from pathlib import Path
from typing import Iterator

import numpy as np

from simlidar.errors import fail
from simlidar.formats.ros import typestore
from simlidar.realscan.frame import RealFrame, frame_from_fields

CLOUD_TYPE = "sensor_msgs/msg/PointCloud2"
# sensor_msgs/PointField datatype -> numpy type
_POINTFIELD = {1: "i1", 2: "u1", 3: "i2", 4: "u2", 5: "i4", 6: "u4", 7: "f4", 8: "f8"}


def cloud_fields(msg, source: str) -> dict[str, np.ndarray]:
    """The fields of a deserialised PointCloud2 (``height x width`` points), by its PointField table."""
    order = ">" if msg.is_bigendian else "<"
    try:
        formats = [np.dtype(order + _POINTFIELD[f.datatype]) if f.count == 1 else np.dtype((order + _POINTFIELD[f.datatype], (f.count,)))
                   for f in msg.fields]  # fmt: skip
    except KeyError:
        raise fail(source, "PointField datatype", f"1..8 (int8 .. float64), found {[f.datatype for f in msg.fields]}") from None
    dtype = np.dtype({"names": [f.name for f in msg.fields], "formats": formats,
                      "offsets": [f.offset for f in msg.fields], "itemsize": msg.point_step})  # fmt: skip
    count = int(msg.width) * int(msg.height)
    data = np.asarray(msg.data, dtype=np.uint8)
    if count * msg.point_step > data.size:
        raise fail(source, f"{count} points declared", f"{count * msg.point_step} data bytes, found {data.size}")
    rec = np.frombuffer(data.tobytes(), dtype=dtype, count=count)
    return {k: rec[k] for k in rec.dtype.names}


def _stamp_ns(msg) -> int:
    return int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)


def _pick_topic(topics: dict[str, str], topic: str | None, source: str) -> str:
    clouds = sorted(t for t, typ in topics.items() if typ == CLOUD_TYPE)
    if topic is not None:
        if topic not in clouds:
            raise fail(source, f"topic {topic}", f"a {CLOUD_TYPE} topic (found: {', '.join(clouds) or 'none'})")
        return topic
    if "/points" in clouds or len(clouds) == 1:
        return "/points" if "/points" in clouds else clouds[0]
    raise fail(source, "topic", f"one {CLOUD_TYPE} topic, or --topic naming one (found: {', '.join(clouds) or 'none'})")


def _mcap_messages(path: Path, topic: str | None) -> Iterator[tuple[str, bytes]]:
    # lazy: mcap loads only for an MCAP recording
    from mcap.exceptions import McapError
    from mcap.reader import make_reader

    try:
        with open(path, "rb") as fh:
            reader = make_reader(fh)
            summary = reader.get_summary()
            channels = summary.channels.values() if summary else []
            schemas = summary.schemas if summary else {}
            topics = {c.topic: schemas[c.schema_id].name for c in channels if c.schema_id in schemas}
            chosen = _pick_topic(topics, topic, str(path))
            for _, channel, message in reader.iter_messages(topics=[chosen]):
                yield f"{path}:{channel.topic}", message.data
    except McapError as e:
        raise fail(str(path), None, f"a readable MCAP file ({e})") from None


def _bag_messages(path: Path, topic: str | None) -> Iterator[tuple[str, bytes]]:
    # lazy: rosbags loads only for a rosbag2 recording
    from rosbags.rosbag2 import Reader, ReaderError

    try:
        with Reader(path) as reader:
            chosen = _pick_topic({c.topic: c.msgtype for c in reader.connections}, topic, str(path))
            conns = [c for c in reader.connections if c.topic == chosen]
            for _, _, raw in reader.messages(connections=conns):
                yield f"{path}:{chosen}", raw
    except ReaderError as e:
        raise fail(str(path), None, f"a readable rosbag2 folder ({e.__class__.__name__}: {e})") from None


def read_recording(path: str | Path, *, topic: str | None = None) -> list[RealFrame]:
    """Every PointCloud2 of one topic (``topic``; None: ``/points``, or the only cloud topic) of a
    ``.mcap`` file or a rosbag2 folder, in recording order."""
    path = Path(path)
    ts = typestore()
    messages = _bag_messages(path, topic) if path.is_dir() else _mcap_messages(path, topic)
    frames = []
    for i, (source, raw) in enumerate(messages):
        msg = ts.deserialize_cdr(raw, CLOUD_TYPE)
        frames.append(frame_from_fields(cloud_fields(msg, source), source, str(i), index=i, stamp_ns=_stamp_ns(msg)))
    return frames
