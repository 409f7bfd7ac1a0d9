"""`simlidar export`: MCAP read back with mcap-ros2-support's decoder, rosbag2 with rosbags: one
message per frame and topic, every point field with its type, values and the simulated clock."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from simlidar.cli import main
from simlidar.formats.ros import POINTFIELD_TYPES, TOPICS
from simlidar.formats.sequence import SequenceFile
from simlidar.point_fields import POINT_FIELDS, RETURN_FIELDS

pytest.importorskip("rosbags")
pytest.importorskip("mcap_ros2")

TINY = {
    "seed": 5, "duration_s": 0.3, "sensors": [{"preset": "vlp-16", "columns": 600}], "scenes": ["street"],
    "motions": [{"name": "waving"}], "bodies": {"count": 1},
    "placements": [{"type": "line", "from": 10.0, "to": 12.0, "azimuth_deg": 0.0}],
    "simulation": {"store": "all"},
}  # fmt: skip
START = 1_700_000_000.25  # --start-time: a wall-clock-like origin for the simulated clock


@pytest.fixture(scope="module")
def sequence(tmp_path_factory):
    from simlidar.generate.config import load_generation_config
    from simlidar.generate.engine import run_generation

    out = tmp_path_factory.mktemp("ros")
    manifest = run_generation(load_generation_config(TINY), out, quiet=True)
    return out / manifest["shards"][0]["file"]


def _decode_cloud(msg) -> dict[str, np.ndarray]:
    """Fields of a decoded PointCloud2 by its own field table (offset, datatype)."""
    inv = {v: k for k, v in POINTFIELD_TYPES.items()}
    dtype = np.dtype({"names": [f.name for f in msg.fields], "formats": [np.dtype(inv[f.datatype]).newbyteorder("<") for f in msg.fields],
                      "offsets": [f.offset for f in msg.fields], "itemsize": msg.point_step})  # fmt: skip
    rec = np.frombuffer(bytes(msg.data), dtype=dtype, count=msg.width * msg.height)
    return {k: rec[k] for k in rec.dtype.names}


def _check(messages: dict[str, list], seq_path) -> None:
    """messages: topic -> [(log time ns, decoded message)] in order."""
    with SequenceFile(seq_path) as seq:
        n = len(seq)
        times = seq.f["frames/time_s"][()]
        poses = seq.f["frames/world_from_sensor"][()]
        joints = seq.people("joints_sensor")
        assert set(messages) == set(TOPICS) and all(len(v) == n for v in messages.values())
        for f in range(n):
            t_ns, cloud = messages["/points"][f]
            assert t_ns == round((START + times[f]) * 1e9)
            assert cloud.header.stamp.sec * 1_000_000_000 + cloud.header.stamp.nanosec == t_ns
            assert cloud.header.frame_id == "sensor" and cloud.height == 1 and not cloud.is_bigendian
            fields = {**POINT_FIELDS, **RETURN_FIELDS}  # the vlp-16's default beam-edge model adds the return fields
            names = [x.name for x in cloud.fields]
            assert names[: len(POINT_FIELDS)] == list(POINT_FIELDS) and sorted(names) == sorted(fields)
            assert [x.datatype for x in cloud.fields] == [POINTFIELD_TYPES[fields[k]] for k in names]
            ref = seq.frame(f)
            assert cloud.width == len(ref["x"]) > 100
            back = _decode_cloud(cloud)
            for k in fields:
                np.testing.assert_array_equal(back[k], ref[k], err_msg=k)
            _, tf = messages["/tf"][f]
            (tr,) = tf.transforms
            assert (tr.header.frame_id, tr.child_frame_id) == ("world", "sensor")
            t, q = tr.transform.translation, tr.transform.rotation
            np.testing.assert_allclose([t.x, t.y, t.z], poses[f, :3, 3], atol=1e-9)
            np.testing.assert_allclose(Rotation.from_quat([q.x, q.y, q.z, q.w]).as_matrix(), poses[f, :3, :3], atol=1e-9)
            _, arr = messages["/people/skeleton"][f]
            assert len(arr.markers) == 2 * joints.shape[1]
            bones, dots = arr.markers[0], arr.markers[1]
            assert (bones.ns, bones.type, len(bones.points)) == ("person_1", 5, 46)
            assert (dots.type, len(dots.points)) == (7, 24) and dots.header.frame_id == "sensor"
            np.testing.assert_allclose([[p.x, p.y, p.z] for p in dots.points], joints[f, 0], atol=1e-6)
            _, smpl = messages["/people/smpl"][f]
            doc = json.loads(smpl.data)
            np.testing.assert_allclose(doc["people"][0]["pose"], seq.people("pose_sensor")[f, 0])


def test_mcap_reads_back_with_the_ros2_decoder(sequence, tmp_path, capsys):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    out = tmp_path / "seq.mcap"
    assert main(["export", str(sequence), "--format", "mcap", "--out", str(out), "--start-time", str(START)]) == 0
    assert "wrote" in capsys.readouterr().out
    messages: dict[str, list] = {}
    with open(out, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros2"
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            assert schema.name == TOPICS[channel.topic] and schema.encoding == "ros2msg" and channel.message_encoding == "cdr"
            messages.setdefault(channel.topic, []).append((message.log_time, decoded))
    _check(messages, sequence)


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_rosbag2_reads_back_with_rosbags(sequence, tmp_path, storage):
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    out = tmp_path / "bag"
    assert main(["export", str(sequence), "--format", "rosbag2", "--out", str(out), "--start-time", str(START),
                 "--storage", storage]) == 0  # fmt: skip
    assert (out / "metadata.yaml").is_file() and not list(tmp_path.glob(".*"))
    ts = get_typestore(Stores.ROS2_HUMBLE)
    messages: dict[str, list] = {}
    with Reader(out) as reader:
        assert {c.topic: c.msgtype for c in reader.connections} == TOPICS
        for conn, t_ns, raw in reader.messages():
            messages.setdefault(conn.topic, []).append((t_ns, ts.deserialize_cdr(raw, conn.msgtype)))
    _check(messages, sequence)


def test_export_refuses_what_it_cannot_write(sequence, tmp_path, capsys):
    assert main(["export", str(sequence), "--format", "mcap", "--out", str(tmp_path / "x.bag")]) == 2
    (tmp_path / "bag").mkdir()
    assert main(["export", str(sequence), "--format", "rosbag2", "--out", str(tmp_path / "bag")]) == 2
    assert "exists" in capsys.readouterr().err


def test_moving_platform_publishes_the_sweep_end_pose_too(tmp_path):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    from simlidar.generate.config import load_generation_config
    from simlidar.generate.engine import run_generation

    cfg = {**TINY, "sensors": [{"preset": "vlp-16", "columns": 512, "platform": {"type": "linear", "speed_mps": 10.0}}]}
    manifest = run_generation(load_generation_config(cfg), tmp_path / "drive", quiet=True)
    seq_path = tmp_path / "drive" / manifest["shards"][0]["file"]
    out = tmp_path / "drive.mcap"
    assert main(["export", str(seq_path), "--format", "mcap", "--out", str(out)]) == 0
    with open(out, "rb") as fh:
        msgs = [(c.topic, m.log_time, d) for _, c, m, d in make_reader(fh, decoder_factories=[DecoderFactory()]).iter_decoded_messages()]
    with SequenceFile(seq_path) as seq:
        n, times = len(seq), seq.f["frames/time_s"][()]
        start, end = seq.f["frames/world_from_sensor"][()], seq.f["frames/world_from_sensor_end"][()]
    tfs = [(t, d.transforms[0].transform.translation) for topic, t, d in msgs if topic == "/tf"]
    assert sum(topic == "/points" for topic, _, _ in msgs) == n and len(tfs) == 2 * n
    for f in range(n):
        (t0, a), (t1, b) = tfs[2 * f], tfs[2 * f + 1]
        assert t0 == round(times[f] * 1e9) and t1 == round((times[f] + 0.1) * 1e9)  # vlp-16 at 10 Hz
        np.testing.assert_allclose([a.x, a.y, a.z], start[f, :3, 3], atol=1e-9)
        np.testing.assert_allclose([b.x, b.y, b.z], end[f, :3, 3], atol=1e-9)
