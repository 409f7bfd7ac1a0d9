"""The RGB camera beside the LiDAR (simlidar/camera, docs/CAMERA.md).

Every check compares against an independent computation: the pinhole formula written out here,
OpenCV's projectPoints / undistortPointsIter / FileStorage, the raw KITTI matrices, and the
repository's Embree ray caster for visibility. Images are small (160 x 120) and low spp.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from simlidar.camera.model import (CAMERA_FROM_LIDAR_AXES, Camera, camera_from_world, distort_normalized, invert_rigid,
                                   pixel_grid, pixel_rays, project, project_lidar, undistort_pixels, world_from_camera)
from simlidar.camera.presets import list_cameras, load_camera, read_calibration
from simlidar.camera.render import renders_images
from simlidar.errors import SimlidarError

# the TUM fr1 RGB lens (strong: k1 0.26, k2 -0.95, k3 1.16) on a 160 x 120 sensor
SMALL_DISTORTED = Camera(fx=129.33, fy=129.12, cx=79.5, cy=63.7, width=160, height=120, k1=0.262383, k2=-0.953104,
                         p1=-0.005358, p2=0.002628, k3=1.163314, name="small-tum")
# a lens with barrel distortion and tangential terms
BARREL = Camera(fx=400.0, fy=390.0, cx=321.0, cy=238.0, width=640, height=480, k1=-0.28, k2=0.07, p1=0.0012,
                p2=-0.0008, k3=-0.005, name="barrel")


needs_render = pytest.mark.skipif(not renders_images(), reason="Mitsuba's renderer needs Dr.Jit on LLVM >= 16 "
                                  "(Debian: libllvm19, DRJIT_LIBLLVM_PATH); this LLVM aborts on fminimum")


# --- (b) distortion against OpenCV --------------------------------------------------------------------
@pytest.mark.parametrize("cam", [SMALL_DISTORTED, BARREL, load_camera("tum-fr1-rgb"), load_camera("kitti-cam2")],
                         ids=lambda c: c.name)
def test_projection_is_opencv_projectpoints(cam):
    cv2 = pytest.importorskip("cv2")
    rng = np.random.default_rng(1)
    rays = pixel_rays(cam).reshape(-1, 3)                 # points spread over the whole field of view
    pts = rays[rng.integers(0, len(rays), 4000)] * rng.uniform(0.5, 60.0, (4000, 1))
    uv, front = project(cam, pts)
    ref, _ = cv2.projectPoints(pts, np.zeros(3), np.zeros(3), cam.K, cam.dist_coeffs)
    assert front.all()
    assert np.abs(uv - ref[:, 0]).max() < 1e-6


@pytest.mark.parametrize("cam", [SMALL_DISTORTED, BARREL, load_camera("tum-fr1-rgb")], ids=lambda c: c.name)
def test_undistort_inverts_distort_over_the_image(cam):
    cv2 = pytest.importorskip("cv2")
    grid = pixel_grid(cam).reshape(-1, 2)
    xy = undistort_pixels(cam, grid, normalized=True)
    assert np.isfinite(xy).all()
    ref, _ = cv2.projectPoints(np.c_[xy, np.ones(len(xy))], np.zeros(3), np.zeros(3), cam.K, cam.dist_coeffs)
    assert np.abs(ref[:, 0] - grid).max() < 1e-3           # distort(undistort(p)) = p, by OpenCV's distortion
    ocv = cv2.undistortPointsIter(grid.reshape(-1, 1, 2), cam.K, cam.dist_coeffs, None, None,
                                  (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 500, 1e-15))[:, 0]
    assert np.abs((ocv - xy) * [cam.fx, cam.fy]).max() < 1e-3
    ideal = undistort_pixels(cam, grid)                    # ideal pinhole pixels, as undistortPoints(P=K)
    assert np.allclose(ideal, xy * [cam.fx, cam.fy] + [cam.cx, cam.cy])
    # and the other way round: undistort(distort(x)) = x for ideal points inside the field
    rng = np.random.default_rng(2)
    pick = xy[rng.integers(0, len(xy), 3000)]
    back = undistort_pixels(cam, distort_normalized(cam, pick), normalized=True)
    assert np.abs((back - pick) * [cam.fx, cam.fy]).max() < 1e-3


def test_no_distortion_is_the_pinhole_formula():
    cam = Camera(fx=500.0, fy=480.0, cx=300.0, cy=200.0, width=640, height=400)
    p = np.array([[1.0, -0.5, 4.0], [0.0, 0.0, 2.0], [0.3, 0.2, -1.0]])
    uv, front = project(cam, p)
    assert np.allclose(uv[:2], [[500 * 0.25 + 300, 480 * -0.125 + 200], [300, 200]])
    assert front.tolist() == [True, True, False]
    assert np.allclose(undistort_pixels(cam, uv[:2]), uv[:2])


# --- frames, presets, calibration files ---------------------------------------------------------------
def test_frames_and_the_lidar_axis():
    cam = Camera(fx=100.0, fy=100.0, cx=50.0, cy=40.0, width=101, height=81)
    assert np.allclose(cam.camera_from_lidar, CAMERA_FROM_LIDAR_AXES)
    # a point on the LiDAR's forward axis lands on the principal point; left of it (+y) left in the image, up (+z) up
    uv, z, vis = project_lidar(cam, [[10.0, 0.0, 0.0], [10.0, 1.0, 0.0], [10.0, 0.0, 1.0], [-5.0, 0.0, 0.0]])
    assert np.allclose(uv[0], [50, 40]) and uv[1, 0] < 50 and uv[2, 1] < 40
    assert np.allclose(z[:3], 10.0) and vis.tolist() == [True, True, True, False]
    yaw = np.pi / 3
    wfs = np.eye(4)
    wfs[:3, :3] = [[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0], [0, 0, 1]]
    wfs[:3, 3] = [3.0, -2.0, 1.5]
    assert np.allclose(camera_from_world(cam, wfs) @ world_from_camera(cam, wfs), np.eye(4))
    p_world = wfs @ [10.0, 0.0, 0.0, 1.0]                  # 10 m ahead of the rotated LiDAR
    assert np.allclose((camera_from_world(cam, wfs) @ p_world)[:3], [0, 0, 10])


def test_kitti_preset_reproduces_kittis_projection():
    cam = load_camera("kitti-cam2")
    # KITTI raw 2011_09_26, typed in again here: y = P_rect_02 @ R_rect_00 @ Tr_velo_to_cam @ x_velo
    P = np.array([[721.5377, 0, 609.5593, 44.85728], [0, 721.5377, 172.854, 0.2163791], [0, 0, 1, 0.002745884]])
    R0 = np.eye(4)
    R0[:3, :3] = np.array([9.999239e-01, 9.837760e-03, -7.445048e-03, -9.869795e-03, 9.999421e-01, -4.278459e-03,
                           7.402527e-03, 4.351614e-03, 9.999631e-01]).reshape(3, 3)
    Tr = np.eye(4)
    Tr[:3, :3] = np.array([7.533745e-03, -9.999714e-01, -6.166020e-04, 1.480249e-02, 7.280733e-04, -9.998902e-01,
                           9.998621e-01, 7.523790e-03, 1.480755e-02]).reshape(3, 3)
    Tr[:3, 3] = [-4.069766e-03, -7.631618e-02, -2.717806e-01]
    rng = np.random.default_rng(3)
    x = np.c_[rng.uniform(5, 60, 500), rng.uniform(-15, 15, 500), rng.uniform(-1.8, 2.0, 500)]
    y = (P @ R0 @ Tr @ np.c_[x, np.ones(len(x))].T).T
    uv, z, _ = project_lidar(cam, x)
    assert np.abs(uv - y[:, :2] / y[:, 2:]).max() < 1e-6
    assert np.allclose(z, y[:, 2])
    assert (cam.width, cam.height, cam.fps) == (1242, 375, 10.0) and not cam.has_distortion
    assert set(list_cameras()) >= {"kitti-cam2", "tum-fr1-rgb"}


def _write_opencv(cv2, path, K, d, size):
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    fs.write("calibration_time", "test")
    fs.write("image_width", size[0])
    fs.write("image_height", size[1])
    fs.write("camera_matrix", K)
    fs.write("distortion_coefficients", d)
    fs.release()


@pytest.mark.parametrize("ext", ["yaml", "json"])
def test_reads_opencv_calibration_files(tmp_path, ext):
    cv2 = pytest.importorskip("cv2")
    K = np.array([[612.5, 0.0, 318.25], [0.0, 611.0, 241.5], [0.0, 0.0, 1.0]])
    d = np.array([[0.11], [-0.23], [0.0012], [-0.0007], [0.05]])
    path = tmp_path / f"cam.{ext}"
    _write_opencv(cv2, path, K, d, (640, 480))            # OpenCV writes the file itself
    cam = read_calibration(path)
    assert (cam.width, cam.height) == (640, 480)
    assert np.allclose(cam.K, K) and np.allclose(cam.dist_coeffs, d.ravel())
    T = np.eye(4)
    T[:3, 3] = [0.1, 0.0, 0.0]
    assert np.allclose(read_calibration(path, camera_from_lidar=T).camera_from_lidar, T)


def test_reads_ros_camera_calibration_yaml(tmp_path):
    path = tmp_path / "ost.yaml"
    path.write_text("image_width: 1280\nimage_height: 800\ncamera_name: narrow_stereo\ncamera_matrix:\n  rows: 3\n"
                    "  cols: 3\n  data: [415.12614, 0., 665.52373, 0., 410.49986, 460.14929, 0., 0., 1.]\n"
                    "distortion_model: plumb_bob\ndistortion_coefficients:\n  rows: 1\n  cols: 5\n"
                    "  data: [-0.017697, -0.007270, 0.005751, -0.000139, 0.]\nrectification_matrix:\n  rows: 3\n"
                    "  cols: 3\n  data: [1., 0., 0., 0., 1., 0., 0., 0., 1.]\n")
    cam = read_calibration(path)
    assert cam.name == "narrow_stereo" and (cam.width, cam.height) == (1280, 800)
    assert (cam.fx, cam.fy, cam.cx, cam.cy) == (415.12614, 410.49986, 665.52373, 460.14929)
    assert cam.dist_coeffs.tolist() == [-0.017697, -0.007270, 0.005751, -0.000139, 0.0]
    info = tmp_path / "info.yaml"                          # a sensor_msgs/CameraInfo dump
    info.write_text("height: 480\nwidth: 640\ndistortion_model: plumb_bob\nD: [0.1, -0.2, 0.0, 0.0, 0.0]\n"
                    "K: [500.0, 0.0, 320.0, 0.0, 500.0, 240.0, 0.0, 0.0, 1.0]\n")
    assert read_calibration(info).k1 == 0.1 and load_camera(info).cx == 320.0


@pytest.mark.parametrize("text, field", [
    ("image_width: 640\nimage_height: 480\n", "camera_matrix"),
    ("image_width: 640\nimage_height: 480\ncamera_matrix: {rows: 2, cols: 2, data: [1, 0, 0, 1]}\n", "camera_matrix"),
    ("image_width: -4\nimage_height: 480\ncamera_matrix: [500, 0, 320, 0, 500, 240, 0, 0, 1]\n", "image_width"),
    ("image_width: 640\nimage_height: 480\ncamera_matrix: [500, 0, 320, 0, 500, 240, 0, 0, 1]\n"
     "distortion_model: equidistant\n", "distortion_model"),
    ("image_width: 640\nimage_height: 480\ncamera_matrix: [500, 0, 320, 0, 500, 240, 0, 0, 1]\n"
     "distortion_coefficients: [0.1, 0, 0, 0, 0, 0.3, 0, 0]\n", "distortion_coefficients"),
    ("image_width: 640\nimage_height: [480\n", "line"),
])
def test_bad_calibration_files_name_file_and_field(tmp_path, text, field):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(SimlidarError) as e:
        read_calibration(path)
    msg = str(e.value)
    assert msg.startswith(f"{path}: {field}") and "\n" not in msg
    with pytest.raises(SimlidarError, match="a camera preset"):
        load_camera("no-such-camera")
    with pytest.raises(SimlidarError, match="no such calibration file"):
        read_calibration(tmp_path / "missing.yaml")


# --- rendering ------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def body():
    from simlidar.body import load_body

    return load_body("open", dtype=torch.float64)


def _standing(body, x: float, y: float, instance_id: int, albedo: float = 0.5):
    """The open body in its rest T-pose, z-up, facing -x (the camera at the origin), feet on z = 0,
    pelvis above (x, y)."""
    from scipy.spatial.transform import Rotation

    from simlidar.camera.render import PosedPerson

    pose = np.zeros(72)
    pose[:3] = (Rotation.from_euler("z", -90, degrees=True) * Rotation.from_euler("x", 90, degrees=True)).as_rotvec()
    with torch.no_grad():
        out = body(pose[None])
    v, j = out.vertices[0].numpy(), out.joints[0].numpy()
    off = np.array([x - j[0, 0], y - j[0, 1], -v[:, 2].min()])
    return PosedPerson(v + off, body.faces_np, j + off, instance_id, vertex_parts=body.vertex_parts.numpy(), albedo=albedo)


def _camera_pose(height: float) -> np.ndarray:
    """world_from_camera of a camera ``height`` m above the origin looking along +x (LiDAR axes)."""
    wfs = np.eye(4)
    wfs[2, 3] = height
    return wfs @ invert_rigid(CAMERA_FROM_LIDAR_AXES)


def _ground():
    from simlidar.scene.model import SceneMesh

    return SceneMesh("ground", np.array([[-40.0, -40, 0], [40, -40, 0], [40, 40, 0], [-40, 40, 0]]),
                     np.array([[0, 1, 2], [0, 2, 3]]), "ground", 0, 0.3)


@needs_render
def test_person_height_in_pixels_is_the_pinhole_prediction(body):
    from simlidar.camera.render import render_frame

    cam = Camera(fx=250.0, fy=250.0, cx=79.5, cy=59.5, width=160, height=120)
    T = _camera_pose(0.9)
    person = _standing(body, 5.0, 0.0, 0)
    frame = render_frame(cam, T, [], [person], spp=4, seed=0)
    # the pinhole formula, written out: v = fy Y / Z + cy for the vertices in the camera frame
    pc = (person.vertices - T[:3, 3]) @ T[:3, :3]
    v = 250.0 * pc[:, 1] / pc[:, 2] + 59.5
    predicted = v.max() - v.min()
    assert 80 < predicted < 110
    rows = np.nonzero((frame.instance == 1).any(axis=1))[0]
    assert abs((rows.max() - rows.min() + 1) - predicted) < 0.02 * predicted
    sky = frame.rgb[0, 0].astype(int)                      # the constant sky: every pixel it covers is this colour
    differs = (np.abs(frame.rgb.astype(int) - sky).max(axis=2) > 10)
    rgb_rows = np.nonzero(differs.any(axis=1))[0]
    assert abs((rgb_rows.max() - rgb_rows.min() + 1) - predicted) < 0.02 * predicted
    # depth is along z, not along the ray: the pelvis pixel's depth is the body's front at ~5 m
    assert np.isinf(frame.depth[0, 0]) and frame.instance[0, 0] == 0
    u0, v0 = np.round(project(cam, (person.joints[:1] - T[:3, 3]) @ T[:3, :3])[0][0]).astype(int)
    assert 4.7 < frame.depth[v0, u0] < 5.0 and frame.part[v0, u0] > 0


@needs_render
def test_same_config_and_seed_give_identical_bytes(body):
    from simlidar.camera.render import CameraRenderer

    T = _camera_pose(1.0)
    a, b = _standing(body, 4.0, 0.2, 0, 0.6), _standing(body, 7.0, -0.5, 1, 0.8)
    r1 = CameraRenderer(SMALL_DISTORTED, [_ground()])
    f1 = r1.render(T, [a, b], spp=4, seed=7)
    r2 = CameraRenderer(SMALL_DISTORTED, [_ground()])
    f2 = r2.render(T, [a, b], spp=4, seed=7)
    for name in ("rgb", "depth", "instance", "part", "joints_uv", "joints_visible", "boxes", "visible_boxes"):
        assert getattr(f1, name).tobytes() == getattr(f2, name).tobytes(), name
    assert r1.render(T, [a, b], spp=4, seed=8).rgb.tobytes() != f1.rgb.tobytes()
    # moving the people through mi.traverse gives the bytes of a scene built for the new pose
    moved = [_standing(body, 4.5, 0.0, 0, 0.6), _standing(body, 6.0, -0.8, 1, 0.8)]
    assert r1.render(T, moved, spp=4, seed=7).rgb.tobytes() == CameraRenderer(SMALL_DISTORTED, [_ground()]).render(
        T, moved, spp=4, seed=7).rgb.tobytes()
    # fewer people: their shapes are rebuilt (the static ones kept)
    assert set(np.unique(r1.render(T, [b], spp=1, seed=0).instance)) == {0, 2}


@needs_render
def test_visible_surface_lands_in_its_persons_mask(body):
    cv2 = pytest.importorskip("cv2")
    from simlidar.camera.render import CameraRenderer
    from simlidar.raycast import make_raycaster

    cam = SMALL_DISTORTED
    T = _camera_pose(1.0)
    people = [_standing(body, 4.0, 0.25, 0, 0.6), _standing(body, 7.0, -0.35, 3, 0.8)]  # the far one partly behind
    frame = CameraRenderer(cam, [_ground()]).render(T, people, spp=4, seed=0)
    caster = make_raycaster("embree")                    # the repository's other ray caster, for visibility
    ground = _ground()
    caster.add_mesh("ground", ground.vertices, ground.faces)
    for k, p in enumerate(people):
        caster.add_mesh(f"p{k}", p.vertices, p.faces)
    c = T[:3, 3]
    cam_from_world = invert_rigid(T)
    for k, p in enumerate(people):
        vec = p.vertices - c
        dist = np.linalg.norm(vec, axis=1)
        hits = caster.cast(np.broadcast_to(c, vec.shape), vec / dist[:, None])
        seen = hits.t > dist - 1e-3                        # nothing nearer than the vertex itself
        # fingers (the hands, parts 22 and 23) are under half a pixel wide here (1 px is 3-5 cm at
        # 4-7 m): a pixel-centre ray may pass between them, so their vertices are not tested
        seen &= ~np.isin(p.vertex_parts, [22, 23])
        pc = p.vertices @ cam_from_world[:3, :3].T + cam_from_world[:3, 3]
        uv, _ = cv2.projectPoints(pc[seen], np.zeros(3), np.zeros(3), cam.K, cam.dist_coeffs)
        uv = uv[:, 0]
        inside = (uv[:, 0] > 0.5) & (uv[:, 0] < cam.width - 1.5) & (uv[:, 1] > 0.5) & (uv[:, 1] < cam.height - 1.5)
        assert inside.sum() > 300
        col, row = np.round(uv[inside]).astype(int).T
        near = np.zeros(len(col), bool)                    # the person's mask within one pixel
        for dr_ in (-1, 0, 1):
            for dc in (-1, 0, 1):
                near |= frame.instance[row + dr_, col + dc] == p.instance_id + 1
        assert near.all(), f"person {k}: {np.count_nonzero(~near)} of {len(near)} visible vertices outside its mask"
        pelvis_cam = p.joints[:1] @ cam_from_world[:3, :3].T + cam_from_world[:3, 3]
        pelvis, _ = cv2.projectPoints(pelvis_cam, np.zeros(3), np.zeros(3), cam.K, cam.dist_coeffs)
        x0, y0, x1, y1 = frame.boxes[k]
        assert x0 <= pelvis[0, 0, 0] <= x1 and y0 <= pelvis[0, 0, 1] <= y1
        assert np.allclose(frame.joints_uv[k, 0], pelvis[0, 0], atol=1e-3)
        vx0, vy0, vx1, vy1 = frame.visible_boxes[k]          # the visible box lies within the amodal one
        assert x0 - 1 <= vx0 and y0 - 1 <= vy0 and vx1 <= x1 + 1 and vy1 <= y1 + 1
    assert frame.joints_visible[0].all()                   # the near person, seen from the front in a T-pose
    assert not frame.joints_visible[1].all()               # the far one is partly behind the near one
    assert set(np.unique(frame.instance)) == {0, 1, 4}


@needs_render
def test_rgb_through_the_lens_matches_the_exact_labels(body):
    """The RGB is an ideal pinhole render resampled through the distortion; the labels are exact
    rays through the distorted pixels. Against the constant sky, the two silhouettes agree to a
    pixel, near the image's edge too, where the lens moves pixels most."""
    from scipy.ndimage import binary_dilation, binary_erosion

    from simlidar.camera.render import render_frame

    T = _camera_pose(1.0)
    people = [_standing(body, 4.0, 1.9, 0, 0.5), _standing(body, 6.0, -1.2, 1, 0.5)]
    frame = render_frame(SMALL_DISTORTED, T, [], people, spp=4, seed=1)
    labels = frame.instance > 0
    sky = frame.rgb[~labels].astype(int)
    assert (np.abs(sky - sky[0]).max(axis=1) <= 1).mean() > 0.97  # the sky is one colour (but for edge pixels)
    rgb = np.abs(frame.rgb.astype(int) - sky[0]).max(axis=2) > 10
    assert labels.sum() > 600 and frame.boxes[0, 0] < 15       # the first person stands near the left edge
    assert not (binary_erosion(labels) & ~rgb).any()          # inside the labels, the RGB shows a person
    # and nowhere else: a pixel's box filter (+-0.5 px) and the bilinear resampling (+-1 px) blend
    # an edge into pixels up to 1.5 px beyond it
    assert not (rgb & ~binary_dilation(labels, iterations=2)).any()
    for k, p in enumerate(people):                             # and each silhouette is where its labels are
        x0, y0, x1, y1 = np.round(frame.visible_boxes[k]).astype(int)
        window = np.zeros_like(labels)
        window[max(y0 - 2, 0):y1 + 2, max(x0 - 2, 0):x1 + 2] = True
        rr, cc = np.nonzero(rgb & window)
        lr, lc = np.nonzero(frame.instance == p.instance_id + 1)
        assert abs(rr.mean() - lr.mean()) < 0.5 and abs(cc.mean() - lc.mean()) < 0.5


# --- files and the overlay ------------------------------------------------------------------------------
def _synthetic_frame():
    from simlidar.camera.render import CameraFrame

    cam = Camera(fx=50.0, fy=50.0, cx=15.5, cy=11.5, width=32, height=24)
    rng = np.random.default_rng(4)
    depth = rng.uniform(1, 90, (24, 32)).astype(np.float32)
    depth[0, :5] = np.inf
    instance = np.zeros((24, 32), np.uint16)
    instance[5:10, 8:12] = 1
    instance[12:20, 20:22] = 40000
    joints = rng.uniform(0, 30, (2, 24, 2)).astype(np.float32)
    joints[1, 3] = np.nan
    return CameraFrame(rgb=rng.integers(0, 256, (24, 32, 3), dtype=np.uint8), depth=depth, instance=instance,
                       part=rng.integers(0, 25, (24, 32), dtype=np.uint8), joints_uv=joints,
                       joints_visible=rng.random((2, 24)) > 0.5,
                       boxes=np.array([[7.5, 4.5, 11.5, 9.5], [np.nan] * 4], np.float32),
                       visible_boxes=np.array([[7.5, 4.5, 11.5, 9.5], [19.5, 11.5, 21.5, 19.5]], np.float32),
                       instance_ids=np.array([0, 39999], np.int32), world_from_camera=np.eye(4), camera=cam, spp=8, seed=3)


def test_write_frame_round_trips(tmp_path):
    from PIL import Image

    from simlidar.atomic import leftover_temporaries
    from simlidar.camera.io import read_depth, write_frame

    frame = _synthetic_frame()
    paths = write_frame(tmp_path / "cam", 12, frame, time_s=1.2)
    assert paths["rgb"] == tmp_path / "cam" / "rgb" / "000012.png"
    assert np.array_equal(np.array(Image.open(paths["rgb"])), frame.rgb)
    inst = np.array(Image.open(paths["instance"]))
    assert inst.dtype == np.uint16 and np.array_equal(inst, frame.instance)
    assert np.array_equal(np.array(Image.open(paths["part"])), frame.part)
    assert np.array_equal(read_depth(paths["depth"]), frame.depth)       # float32 metres, inf kept
    labels = json.loads(paths["labels"].read_text())
    assert labels["camera"]["fx"] == 50.0 and labels["frame"] == 12 and labels["time_s"] == 1.2
    assert labels["people"][1]["box"] is None and labels["people"][1]["joints_uv"][3] == [None, None]
    assert labels["people"][1]["instance_value"] == 40000 and labels["people"][0]["pixels"] == 20
    assert labels["files"]["depth"] == "depth/000012.exr"
    assert leftover_temporaries(tmp_path) == []


def test_draw_points_overlays_lidar_points():
    from simlidar.camera.io import depth_colors, draw_points

    cam = Camera(fx=20.0, fy=20.0, cx=9.5, cy=7.5, width=20, height=16)
    pts = np.array([[10.0, 0.0, 0.0], [10.0, 2.0, 1.0], [-3.0, 0.0, 0.0], [10.0, -30.0, 0.0]])  # LiDAR frame
    uv, z, vis = project_lidar(cam, pts)
    rgb = np.full((16, 20, 3), 7, np.uint8)
    out = draw_points(rgb, np.where(vis[:, None], uv, np.nan), depth_colors(z, 0, 20), radius=0)
    assert rgb.max() == 7                                  # the input is not changed
    changed = np.nonzero((out != 7).any(axis=2))
    assert sorted(zip(*changed)) == sorted({(int(np.floor(v + 0.5)), int(np.floor(u + 0.5))) for u, v in uv[vis]})
    assert out[8, 10].tolist() == depth_colors([10.0], 0, 20)[0].tolist()
    big = draw_points(rgb, uv[:1], (255, 0, 0), radius=2)
    assert (big[..., 0] == 255).sum() == 25


@needs_render
def test_a_person_with_per_triangle_albedo_shows_each_triangles_brightness(body):
    """A clothed person's garments differ in reflectivity: ``face_albedo`` renders each triangle
    with its own (the upper body bright, the lower dark); the whole-body ``albedo`` is ignored."""
    from simlidar.camera.render import PosedPerson, render_frame

    cam = Camera(fx=250.0, fy=250.0, cx=79.5, cy=59.5, width=160, height=120)
    T = _camera_pose(0.9)
    base = _standing(body, 5.0, 0.0, 0)
    z = base.vertices[base.faces].mean(axis=1)[:, 2]
    split = float(np.median(z))
    two_tone = PosedPerson(base.vertices, base.faces, base.joints, 0, vertex_parts=base.vertex_parts, albedo=0.5,
                           face_albedo=np.where(z > split, 0.9, 0.05))
    one_tone = render_frame(cam, T, [], [base], spp=8, seed=0)
    frame = render_frame(cam, T, [], [two_tone], spp=8, seed=0)
    on = frame.instance == 1
    luma = frame.rgb.astype(np.float64).mean(axis=2)
    pc = (base.vertices - T[:3, 3]) @ T[:3, :3]
    v_split = 250.0 * np.median(pc[:, 1][np.abs(base.vertices[:, 2] - split) < 0.02] / pc[:, 2][np.abs(base.vertices[:, 2] - split) < 0.02]) + 59.5
    rows = np.arange(cam.height)[:, None] * np.ones((1, cam.width))
    upper, lower = luma[on & (rows < v_split - 3)].mean(), luma[on & (rows > v_split + 3)].mean()
    assert upper > 2.0 * lower
    base_luma = one_tone.rgb.astype(np.float64).mean(axis=2)
    assert lower < base_luma[on & (rows > v_split + 3)].mean() < upper  # albedo 0.5 lies between the two
    with pytest.raises(SimlidarError, match="face_albedo"):
        PosedPerson(base.vertices, base.faces, base.joints, 0, vertex_parts=base.vertex_parts, face_albedo=np.ones(3))
