"""A generated camera in the tools: `simlidar export --format mcap` carries each image as a
sensor_msgs/Image with its CameraInfo and the camera's static transform (read back with the mcap
reader and rosbags' CDR, compared with the image files and the recorded camera), and `simlidar
view` logs the images with the LiDAR points projected into them (read back with rerun's dataframe
API)."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from simlidar.camera.render import renders_images
from simlidar.cli import main

# 160 x 160 at f = 400 px, pitched 6 deg below the LiDAR's axis: a person standing 12 m away is
# ~55 px tall (its legs several pixels wide: the masks sample pixel centres)
CAMERA = {"name": "front", "intrinsics": {"fx": 400.0, "fy": 400.0, "cx": 79.5, "cy": 79.5, "width": 160, "height": 160},
          "distortion": [-0.05, 0.01, 0.0, 0.0, 0.0], "pose": {"xyz_m": [0.0, 0.0, 0.0], "rpy_deg": [0.0, 6.0, 0.0]},
          "spp": 2}
W, H = 160, 160
TINY = {
    "seed": 5, "duration_s": 0.2, "sensors": [{"preset": "lidarhuman26m", "columns": 1024, "cameras": [CAMERA]}],
    "scenes": ["patio"], "motions": ["standing"], "bodies": {"count": 1, "population": "mean"}, "people_per_scene": 1,
    "placements": [{"type": "standing", "distance": 12.0}], "simulation": {"noise": False},
}  # fmt: skip


pytestmark = pytest.mark.skipif(not renders_images(), reason="Mitsuba's renderer needs libLLVM >= 16 (docs/CAMERA.md)")


@pytest.fixture(scope="module")
def camera_dataset(tmp_path_factory):
    from simlidar.generate.config import load_generation_config
    from simlidar.generate.engine import run_generation

    out = tmp_path_factory.mktemp("cam")
    run_generation(load_generation_config(TINY), out, quiet=True)
    seq = sorted((out / "sequences").glob("*.h5"))[0]
    return out, seq


def test_mcap_carries_images_camera_info_and_the_camera_transform(camera_dataset, tmp_path):
    pytest.importorskip("mcap_ros2")
    from mcap.reader import make_reader
    from rosbags.typesys import Stores, get_typestore
    from scipy.spatial.transform import Rotation

    from simlidar.camera.sequence import camera_frames

    _, seq = camera_dataset
    (cam,) = camera_frames(seq)
    out = tmp_path / "cam.mcap"
    assert main(["export", str(seq), "--format", "mcap", "--out", str(out)]) == 0
    ts = get_typestore(Stores.ROS2_HUMBLE)
    images, infos, statics = [], [], []
    with open(out, "rb") as fh:
        for schema, channel, message in make_reader(fh).iter_messages():
            if channel.topic == "/camera/front/image_raw":
                images.append((message.log_time, ts.deserialize_cdr(message.data, schema.name)))
            elif channel.topic == "/camera/front/camera_info":
                infos.append(ts.deserialize_cdr(message.data, schema.name))
            elif channel.topic == "/tf_static":
                statics.append(ts.deserialize_cdr(message.data, schema.name))
    assert len(images) == len(infos) == len(cam) >= 2
    for k, (log_ns, msg) in enumerate(images):
        assert (msg.height, msg.width, msg.encoding, msg.step) == (H, W, "rgb8", 3 * W)
        assert msg.header.frame_id == "front_optical"
        assert log_ns == round(cam.time_s[k] * 1e9)
        with Image.open(cam.images["rgb"][k]) as im:
            np.testing.assert_array_equal(np.asarray(msg.data).reshape(H, W, 3), np.asarray(im.convert("RGB")))
    info = infos[0]
    np.testing.assert_array_equal(np.asarray(info.k).reshape(3, 3), [[400.0, 0.0, 79.5], [0.0, 400.0, 79.5], [0.0, 0.0, 1.0]])
    assert info.distortion_model == "plumb_bob" and list(info.d) == pytest.approx([-0.05, 0.01, 0.0, 0.0, 0.0])
    (tf,) = statics[0].transforms
    assert (tf.header.frame_id, tf.child_frame_id) == ("sensor", "front_optical")
    lidar_from_camera = np.linalg.inv(cam.camera.camera_from_lidar)
    q = tf.transform.rotation
    np.testing.assert_allclose(Rotation.from_quat([q.x, q.y, q.z, q.w]).as_matrix(), lidar_from_camera[:3, :3], atol=1e-9)
    t = tf.transform.translation
    np.testing.assert_allclose([t.x, t.y, t.z], lidar_from_camera[:3, 3], atol=1e-12)


def test_view_shows_each_image_with_the_person_points_on_the_person(camera_dataset, tmp_path):
    pytest.importorskip("rerun")
    pytest.importorskip("datafusion")
    from test_viewer_rerun import column, read_rrd

    from simlidar.camera.sequence import camera_frames
    from simlidar.viz.colors import person_color

    _, seq = camera_dataset
    (cam,) = camera_frames(seq)
    rrd = tmp_path / "cam.rrd"
    assert main(["view", str(seq), "--out", str(rrd)]) == 0
    table = read_rrd(rrd, "/world/cameras/**")
    frames = column(table, "frame")
    points = column(table, "/world/cameras/front/points:Points2D:positions")
    colours = column(table, "/world/cameras/front/points:Points2D:colors")
    shown = 0
    for k in range(len(cam)):
        row = frames.index(int(cam.lidar_frame[k]))
        uv = np.asarray(points[row], np.float64)
        with Image.open(cam.images["instance"][k]) as im:
            mask = np.asarray(im) == 1
        # every projected point lies in the image; the person's (drawn in its colour) on its mask
        assert len(uv) > 0 and (uv >= -0.5).all() and (uv[:, 0] < W - 0.5).all() and (uv[:, 1] < H - 0.5).all()
        px = np.clip(np.rint(uv).astype(int), 0, [W - 1, H - 1])
        on_mask = mask[px[:, 1], px[:, 0]]
        rgba = np.asarray(colours[row], np.uint32)
        r, g, b = person_color(1)
        is_person = rgba == ((r << 24) | (g << 16) | (b << 8) | 255)
        near = np.zeros_like(mask)
        for dy in (-1, 0, 1):  # one pixel of slack at the outline
            for dx in (-1, 0, 1):
                near |= np.roll(np.roll(mask, dy, 0), dx, 1)
        assert is_person.sum() >= 50 and mask.sum() > 300
        assert near[px[is_person, 1], px[is_person, 0]].all()
        assert on_mask[is_person].mean() > 0.8
        shown += 1
    assert shown == len(cam)


# seed 12: the second person of each shard draws the other placement (checked below)
TWO = {**TINY, "seed": 12, "people_per_scene": 2, "bodies": {"count": 1, "population": "realistic"},
       "placements": [{"type": "standing", "distance": 13.0, "azimuth_deg": -4.0},
                      {"type": "standing", "distance": 20.0, "azimuth_deg": 5.0}]}


def test_two_people_at_two_distances_each_point_on_its_own_mask_and_pelvis_in_its_box(tmp_path):
    """The calibration check of the issue: every LiDAR point of each person (firing within the
    sweep the image belongs to) projects onto that person's instance mask (one pixel of slack),
    and each projected pelvis lies inside that person's box, for two people 13 and 20 m away."""
    from simlidar.generate.config import load_generation_config
    from simlidar.generate.engine import run_generation

    cfg = load_generation_config(TWO)
    assert [sorted(p["placement"].section.distance for p in s.people) for s in cfg.shards] == [[13.0, 20.0]] * 2
    run_generation(cfg, tmp_path, quiet=True)
    for seq in sorted((tmp_path / "sequences").glob("*.h5")):
        _two_people_on_their_masks(seq)


def _two_people_on_their_masks(seq) -> None:
    import json

    from simlidar.camera import in_image, invert_rigid, project
    from simlidar.camera.sequence import camera_frames
    from simlidar.formats.sequence import SequenceFile

    (cam,) = camera_frames(seq)
    with SequenceFile(seq) as s:
        poses = s.f["frames/world_from_sensor"][()]
        joints = s.people("joints_world")
        near_first = np.linalg.norm(joints[0, 0, 0] - poses[0, :3, 3]) < np.linalg.norm(joints[0, 1, 0] - poses[0, :3, 3])
        for k in range(len(cam)):
            f = int(cam.lidar_frame[k])
            pts = s.frame(f)
            xyz = np.stack([pts["x"], pts["y"], pts["z"]], 1).astype(np.float64) @ poses[f, :3, :3].T + poses[f, :3, 3]
            C = invert_rigid(cam.world_from_camera[k])
            with Image.open(cam.images["instance"][k]) as im:
                instance = np.asarray(im)
            labels = json.loads(cam.images["labels"][k].read_text())
            sizes = []
            for person in (1, 2):
                sel = pts["instance"] == person
                uv, front = project(cam.camera, xyz[sel] @ C[:3, :3].T + C[:3, 3])
                assert front.all() and in_image(cam.camera, uv).all() and sel.sum() >= 30
                mask = instance == person
                near = np.zeros_like(mask)
                for dy in (-1, 0, 1):
                    for dx in (-1, 0, 1):
                        near |= np.roll(np.roll(mask, dy, 0), dx, 1)
                px = np.rint(uv).astype(int)
                assert near[px[:, 1], px[:, 0]].all(), f"person {person}: a LiDAR point off its mask"
                box = labels["people"][person - 1]["box"]
                pelvis, _ = project(cam.camera, (joints[f, person - 1, 0] @ C[:3, :3].T + C[:3, 3])[None])
                pu, pv = pelvis[0]
                assert box[0] <= pu <= box[2] and box[1] <= pv <= box[3], f"person {person}: pelvis outside its box"
                sizes.append(mask.sum())
            assert (sizes[0] > 1.5 * sizes[1]) if near_first else (sizes[1] > 1.5 * sizes[0])  # the nearer is larger
