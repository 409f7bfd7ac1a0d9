"""``simlidar scan --camera`` (simlidar/cli/scan.py, simlidar/camera/scan.py; docs/TOOLS.md).

The CLI runs on the patio scene with a person 8 m away and a small calibration file of our own
(96 x 112 px, pitched 15 deg down from the LiDAR so that the person fills the view) at 2 spp.
Every check is computed here from the written files: the points projected with the calibration's
own matrices (pinhole + k1 written out), the drawn pixels recomputed, the instance PNG read back.
"""

from __future__ import annotations

import json
import math

import h5py
import numpy as np
import pytest
from PIL import Image

from simlidar.camera.render import renders_images
from simlidar.cli import main

F, W, H, CX, CY, K1 = 300.0, 96, 112, 47.5, 55.5, -0.04
PITCH = math.radians(15.0)  # the camera looks 15 deg below the LiDAR's +x
PERSON = (255, 0, 255)


needs_render = pytest.mark.skipif(not renders_images(), reason="Mitsuba's renderer needs Dr.Jit on LLVM >= 16 "
                                  "(Debian: libllvm19, DRJIT_LIBLLVM_PATH)")


def _camera_from_lidar(yaw_deg: float = 0.0) -> np.ndarray:
    # camera axes in the LiDAR frame: z (optical axis) forward and down, x right (-y lidar), y = z x x;
    # then turned by yaw_deg about the LiDAR's z (90: looking along the LiDAR's +y, left)
    c, s = math.cos(math.radians(yaw_deg)), math.sin(math.radians(yaw_deg))
    Rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    z = Rz @ np.array([math.cos(PITCH), 0.0, -math.sin(PITCH)])
    x = Rz @ np.array([0.0, -1.0, 0.0])
    y = np.cross(z, x)
    T = np.eye(4)
    T[:3, :3] = np.stack([x, y, z])  # rows: the camera axes -> p_cam = R p_lidar
    T[:3, 3] = [0.0, 0.05, 0.0]      # 5 cm offset, camera frame
    return T


def _write_calibration(path, yaw_deg: float = 0.0) -> None:
    def mat(a) -> str:
        a = np.asarray(a, dtype=float)
        return (f"!!opencv-matrix\n   rows: {a.shape[0]}\n   cols: {a.shape[1]}\n   dt: d\n"
                f"   data: [{', '.join(repr(float(v)) for v in a.ravel())}]")

    K = [[F, 0, CX], [0, F, CY], [0, 0, 1]]
    path.write_text(f"%YAML:1.0\n---\nimage_width: {W}\nimage_height: {H}\ncamera_name: tiny\n"
                    f"camera_matrix: {mat(K)}\ndistortion_coefficients: {mat([[K1, 0, 0, 0, 0]])}\n"
                    f"camera_from_lidar: {mat(_camera_from_lidar(yaw_deg))}\n")


def _pixels(points_cam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Integer pixel (col, row) of camera-frame points (pinhole + k1, OpenCV's centres) and in view."""
    x, y = points_cam[:, 0] / points_cam[:, 2], points_cam[:, 1] / points_cam[:, 2]
    radial = 1 + K1 * (x * x + y * y)
    u, v = F * x * radial + CX, F * y * radial + CY
    inside = (points_cam[:, 2] > 0) & (u >= -0.5) & (u < W - 0.5) & (v >= -0.5) & (v < H - 0.5)
    return np.stack([np.floor(u + 0.5), np.floor(v + 0.5)], 1).astype(np.int64), inside


def _squares(px: np.ndarray, radius: int) -> set[tuple[int, int]]:
    return {(r + dv, c + du) for c, r in px for du in range(-radius, radius + 1) for dv in range(-radius, radius + 1)
            if 0 <= c + du < W and 0 <= r + dv < H}


@pytest.fixture(scope="module")
def scan(tmp_path_factory):
    d = tmp_path_factory.mktemp("camscan")
    calib = d / "tiny.yaml"
    _write_calibration(calib)
    out = d / "sweep.h5"
    rc = main(["scan", "--sensor", "os1-64", "--scene", "patio", "--person-distance", "8", "--camera", str(calib),
               "--camera-spp", "2", "--out", str(out)])
    assert rc == 0
    return d, out


@needs_render
def test_files_and_the_overlay(scan, capsys):
    d, out = scan
    rgb_path, pts_path, folder = d / "sweep_tiny.png", d / "sweep_tiny_points.png", d / "sweep_tiny"
    for p in (out, rgb_path, pts_path, *(folder / s for s in ("rgb/000000.png", "depth/000000.exr",
                                                               "instance/000000.png", "part/000000.png",
                                                               "labels/000000.json"))):
        assert p.is_file(), p
    assert not [p for p in d.rglob("*") if ".tmp" in p.name]  # atomic writes leave nothing behind
    rgb = np.asarray(Image.open(rgb_path))
    drawn = np.asarray(Image.open(pts_path))
    assert rgb.shape == drawn.shape == (H, W, 3)
    assert np.array_equal(rgb, np.asarray(Image.open(folder / "rgb/000000.png")))

    with h5py.File(out) as f:
        xyz = np.stack([f["points"][k][()] for k in "xyz"], 1).astype(np.float64)
        inst = f["points/instance"][()]
        world_from_sensor = np.array(json.loads(f.attrs["world_from_sensor"]))
    labels = json.loads((folder / "labels/000000.json").read_text())
    T = _camera_from_lidar()
    # the camera's pose: the LiDAR's (static) through camera_from_lidar
    np.testing.assert_allclose(labels["world_from_camera"], world_from_sensor @ np.linalg.inv(T), atol=1e-9)
    assert labels["time_s"] == pytest.approx(0.05) and labels["render"]["spp"] == 2
    px, inside = _pixels(xyz @ T[:3, :3].T + T[:3, 3])  # a static sensor: camera frame straight from the sensor frame
    person = inst == 1
    assert person.sum() > 100 and (inside & person).sum() == person.sum()  # the whole person is in view
    expected = _squares(px[inside & ~person], 0) | _squares(px[inside & person], 1)
    changed = set(zip(*np.nonzero((drawn != rgb).any(axis=2))))
    assert changed <= expected                          # nothing but the points is drawn ...
    assert len(changed) >= 0.99 * len(expected)         # ... and (but for a colour equal to the pixel's) all of them
    assert (drawn[tuple(np.array(sorted(_squares(px[person], 0))).T)] == PERSON).all()  # person points on top, magenta
    assert 0 < (~person & inside).sum() < len(xyz)


@needs_render
def test_person_points_land_in_the_person_mask(scan):
    d, out = scan
    mask = np.asarray(Image.open(d / "sweep_tiny/instance/000000.png"))
    assert mask.dtype == np.uint16 and mask.shape == (H, W)
    with h5py.File(out) as f:
        xyz = np.stack([f["points"][k][()] for k in "xyz"], 1).astype(np.float64)
        inst = f["points/instance"][()]
    T = _camera_from_lidar()
    px, inside = _pixels(xyz[inst == 1] @ T[:3, :3].T + T[:3, 3])
    assert inside.all()
    padded = np.pad(mask == 1, 1)
    near = np.zeros_like(mask, dtype=bool)  # a mask pixel within 1 pixel (3x3 neighbourhood)
    for dv in (0, 1, 2):
        for du in (0, 1, 2):
            near |= padded[dv:dv + H, du:du + W]
    assert near[px[:, 1], px[:, 0]].all()
    assert (mask == 1).sum() > 500  # the person fills a good part of the 96 x 112 view
    labels = json.loads((d / "sweep_tiny/labels/000000.json").read_text())
    assert [p["instance_value"] for p in labels["people"]] == [1]
    assert sum(labels["people"][0]["joints_visible"]) >= 12


@needs_render
@pytest.mark.parametrize("yaw_deg", [0.0, 90.0])
def test_moving_platform_projects_world_points(tmp_path, yaw_deg):
    """A sensor at 10 m/s moves 1 m in the sweep. Looking ahead (yaw 0) the camera sees the person,
    fired near the mid time: its points land in its mask. Looking left (yaw 90) it sees points
    fired a quarter sweep from the mid time, 0.25 m of travel away (several pixels): the overlay
    must take each point at its own firing instant and the camera at the mid time."""
    from simlidar.platform import from_record

    calib = tmp_path / "tiny.yaml"
    _write_calibration(calib, yaw_deg)
    out = tmp_path / "drive.h5"
    assert main(["scan", "--sensor", "os1-64", "--person-distance", "8", "--camera", str(calib), "--camera-spp", "1",
                 "--platform", "{type: linear, speed_mps: 10}", "--out", str(out)]) == 0
    with h5py.File(out) as f:
        xyz = np.stack([f["points"][k][()] for k in "xyz"], 1).astype(np.float64)
        inst, t = f["points/instance"][()], f["points/time"][()].astype(np.float64)
        platform = from_record(json.loads(f.attrs["platform"]))
    labels = json.loads((tmp_path / "drive_tiny/labels/000000.json").read_text())
    T = _camera_from_lidar(yaw_deg)
    mid = platform.world_from_sensor(np.array([labels["time_s"]]))[0]
    np.testing.assert_allclose(labels["world_from_camera"], mid @ np.linalg.inv(T), atol=1e-9)
    P = platform.world_from_sensor(t)                   # each point at its own firing instant
    world = np.einsum("nij,nj->ni", P[:, :3, :3], xyz) + P[:, :3, 3]
    cam_from_world = np.linalg.inv(np.array(labels["world_from_camera"]))
    px, inside = _pixels(world @ cam_from_world[:3, :3].T + cam_from_world[:3, 3])
    person = inst == 1
    rgb = np.asarray(Image.open(tmp_path / "drive_tiny.png"))
    drawn = np.asarray(Image.open(tmp_path / "drive_tiny_points.png"))
    expected = _squares(px[inside & ~person], 0) | _squares(px[inside & person], 1)
    changed = set(zip(*np.nonzero((drawn != rgb).any(axis=2))))
    assert len(expected) > 300 and changed <= expected and len(changed) >= 0.99 * len(expected)
    if yaw_deg == 0.0:
        assert person.sum() > 40 and inside[person].all()
        mask = np.pad(np.asarray(Image.open(tmp_path / "drive_tiny/instance/000000.png")) == 1, 1)
        hit = np.zeros(person.sum(), bool)
        for dv in (0, 1, 2):
            for du in (0, 1, 2):
                hit |= mask[px[person, 1] + dv, px[person, 0] + du]
        assert hit.all()
        assert (drawn[px[person, 1], px[person, 0]] == PERSON).all()
    else:
        assert not inside[person].any()
        assert abs(np.median(t[inside]) - labels["time_s"]) > 0.015  # fired away from the mid time


def test_unknown_camera_and_bad_calibration_exit_2(tmp_path, capsys):
    out = tmp_path / "s.h5"
    assert main(["scan", "--camera", "no-such-camera", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert "no-such-camera" in err and "kitti-cam2" in err and len(err.splitlines()) == 1
    bad = tmp_path / "bad.yaml"
    bad.write_text("image_width: 64\nimage_height: 48\ncamera_matrix: {rows: 2, cols: 2, data: [1, 0, 0, 1]}\n")
    assert main(["scan", "--camera", str(bad), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert str(bad) in err and "camera_matrix" in err and len(err.splitlines()) == 1
    assert main(["scan", "--camera-spp", "4", "--out", str(out)]) == 2
    assert "--camera-spp" in capsys.readouterr().err
    assert not out.exists()  # nothing is simulated before the camera is known to be good


def test_readme_and_docs_commands_parse():
    """The README's camera command (after its marker) and docs/CAMERA.md's "Look" command are what
    the parser takes, and the image they made is commit-sized."""
    import shlex
    from pathlib import Path

    from simlidar.cli import build_parser

    root = Path(__file__).resolve().parents[1]
    readme = root.joinpath("README.md").read_text().splitlines()
    line = readme[readme.index("<!-- camera-command -->") + 2]
    args = build_parser().parse_args(shlex.split(line)[1:])
    assert args.command == "scan" and args.camera == "tum-fr1-rgb" and args.person_distance == 12
    assert line in root.joinpath("docs/CAMERA.md").read_text()
    png = root / "docs/camera_scan_points.png"
    assert png.stat().st_size < 300_000 and Image.open(png).size == (640, 480)
