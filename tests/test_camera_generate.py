"""Cameras in a generation config (``sensors[i].cameras``, docs/GENERATE.md "Cameras"): the images
and the sequence's camera record, LiDAR points re-projected into the person's instance mask,
identical image bytes with one and two workers, one-line errors for bad entries, the LiDARCap
export's ``image_path``, and validate / --resume over the images.

One small dataset (two 0.2 s shards, a 160 x 120 camera at 4 spp) is generated once per module.
"""

from __future__ import annotations

import copy
import json
import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest
import yaml

from simlidar.camera.render import renders_images
from simlidar.cli import main


needs_render = pytest.mark.skipif(not renders_images(), reason="Mitsuba's renderer needs Dr.Jit on LLVM >= 16 "
                                  "(Debian: libllvm19, DRJIT_LIBLLVM_PATH)")

POSE = {"xyz_m": [0.05, 0.1, -0.1], "rpy_deg": [0.0, 3.0, 0.0]}  # a little beside and below the LiDAR, 3 deg down
CAMERA = {"name": "cam", "intrinsics": {"fx": 300.0, "fy": 300.0, "cx": 79.5, "cy": 59.5, "width": 160, "height": 120},
          "pose": POSE, "spp": 4}
# the sweep starts 5 deg left of the person (azimuth 0): the person is scanned 2-5 ms into each sweep,
# inside the camera's exposure (it starts with the sweep: fps = the LiDAR's rate)
CONFIG = {
    "name": "cam", "seed": 3, "duration_s": 0.2,
    "sensors": [{"preset": "os1-64", "columns": 1024, "start_azimuth_deg": 5.0, "cameras": [CAMERA]}],
    "scenes": ["patio"], "motions": ["walking", "waving"], "bodies": {"population": "mean"},
    "placements": [{"type": "standing", "distance": 12.0, "azimuth_deg": 0.0, "facing_deg": 30.0}],
    "simulation": {"store": "people", "scope": "people"},
}


@pytest.fixture(scope="module")
def dataset(tmp_path_factory) -> Path:
    """The dataset of CONFIG (``simlidar generate``, one worker, with the LiDARCap export)."""
    if not renders_images():
        pytest.skip("Mitsuba's renderer needs Dr.Jit on LLVM >= 16")
    root = tmp_path_factory.mktemp("camgen")
    (root / "cam.yaml").write_text(yaml.safe_dump(CONFIG))
    assert main(["generate", str(root / "cam.yaml"), "--out", str(root / "out")]) == 0
    return root / "out"


def _sequences(out: Path) -> list[Path]:
    return sorted((out / "sequences").glob("*.h5"))


def _images(out: Path) -> dict[str, bytes]:
    return {p.relative_to(out).as_posix(): p.read_bytes() for p in sorted((out / "cameras").rglob("*")) if p.is_file()}


@needs_render
def test_images_and_the_camera_record(dataset):
    from simlidar.camera.model import CAMERA_FROM_LIDAR_AXES
    from simlidar.camera.sequence import FILES, camera_frames
    from simlidar.generate.config import load_generation_config

    manifest = json.loads((dataset / "manifest.json").read_text())
    setup = load_generation_config(CONFIG).shards[0].cameras[0]
    for seq, entry in zip(_sequences(dataset), manifest["shards"]):
        (cam,) = camera_frames(seq)
        assert cam.name == "cam" and cam.camera == setup.camera and cam.spp == 4 and len(cam) == 2
        assert cam.camera.fps == 10.0 and cam.camera.exposure_s == 0.01          # fps: the LiDAR's rate
        np.testing.assert_allclose(cam.time_s, [0.005, 0.105])                    # k / fps + exposure / 2
        assert cam.lidar_frame.tolist() == [0, 1]
        assert cam.folder == (dataset / "cameras" / seq.stem / "cam").resolve()
        for kind in FILES:
            assert all(p.is_file() for p in cam.images[kind]), kind
        # the pose: the camera's centre at xyz_m in the LiDAR frame, its optical axis pitched 3 deg down
        lidar_from_camera = np.linalg.inv(cam.camera.camera_from_lidar)
        np.testing.assert_allclose(lidar_from_camera[:3, 3], POSE["xyz_m"], atol=1e-12)
        a = np.radians(3.0)
        np.testing.assert_allclose(lidar_from_camera[:3, 2], [np.cos(a), 0.0, -np.sin(a)], atol=1e-12)
        np.testing.assert_allclose(lidar_from_camera[:3, :3] @ CAMERA_FROM_LIDAR_AXES[:3, :3],
                                   [[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]], atol=1e-12)
        with h5py.File(seq, "r") as f:
            g = f["cameras/cam"]
            assert json.loads(g.attrs["camera"]) == setup.camera.record()
            assert g.attrs["folder"] == f"../cameras/{seq.stem}/cam" and g["lidar_frame"].dtype == np.int32
            W = f["frames/world_from_sensor"][()]
            np.testing.assert_allclose(g["world_from_camera"][()], W[cam.lidar_frame] @ lidar_from_camera, atol=1e-12)
        labels = json.loads(cam.images["labels"][1].read_text())
        assert labels["time_s"] == cam.time_s[1] and labels["camera"] == setup.camera.record()
        assert labels["people"][0]["instance_value"] == 1 and labels["people"][0]["pixels"] > 100
        (c,) = entry["cameras"]
        assert c == {**c, "name": "cam", "folder": f"cameras/{seq.stem}/cam", "frames": 2, "files": 2 * len(FILES)}


@needs_render
def test_lidar_points_fall_in_the_person_mask(dataset):
    """Every point on the person whose firing time lies within the exposure, mapped to the world
    by its sweep's pose and projected through the recorded world_from_camera, lands on the
    person's instance mask, within 2 pixels (pixel rounding at the silhouette and the beam edge
    model's returns just off the body); most land on it exactly. A projected point's depth
    agrees with the depth image where the mask surrounds it."""
    from PIL import Image
    from scipy.ndimage import binary_erosion, distance_transform_edt

    from simlidar.camera.io import read_depth
    from simlidar.camera.model import invert_rigid, project
    from simlidar.camera.sequence import camera_frames
    from simlidar.formats.sequence import SequenceFile

    checked = 0
    for seq in _sequences(dataset):
        (cam,) = camera_frames(seq)
        with SequenceFile(seq) as s:
            for k in range(len(cam)):
                f = int(cam.lidar_frame[k])
                pts = s.frame(f)
                t = s.f["frames/time_s"][f] + pts["time"].astype(np.float64)
                sel = (pts["instance"] == 1) & (np.abs(t - cam.time_s[k]) <= cam.camera.exposure_s / 2)
                assert sel.sum() >= 30
                W = s.f["frames/world_from_sensor"][f]
                xyz = np.stack([pts["x"], pts["y"], pts["z"]], 1)[sel].astype(np.float64)
                C = invert_rigid(cam.world_from_camera[k])
                pc = (xyz @ W[:3, :3].T + W[:3, 3]) @ C[:3, :3].T + C[:3, 3]
                uv, front = project(cam.camera, pc)
                assert front.all()
                mask = np.array(Image.open(cam.images["instance"][k])) == 1
                px = np.round(uv).astype(int)
                assert np.all((px >= 0) & (px < [cam.camera.width, cam.camera.height]))
                off = distance_transform_edt(~mask)[px[:, 1], px[:, 0]]
                assert off.max() <= 2.0, off.max()
                assert np.mean(off == 0) >= 0.75
                inner = binary_erosion(mask, iterations=1)[px[:, 1], px[:, 0]]
                depth = read_depth(cam.images["depth"][k])[px[inner, 1], px[inner, 0]]
                assert np.all(np.abs(depth - pc[inner, 2]) < 0.15)                # range noise, a pixel's neighbour
                checked += int(sel.sum())
    assert checked >= 100


@needs_render
def test_same_image_bytes_with_one_and_two_workers(dataset, tmp_path):
    from simlidar.generate.config import load_generation_config
    from simlidar.generate.engine import run_generation

    cfg = load_generation_config(yaml.safe_load((dataset.parent / "cam.yaml").read_text()), source="cam.yaml")
    run_generation(cfg, tmp_path / "w2", workers=2, quiet=True)
    a, b = _images(dataset), _images(tmp_path / "w2")
    assert len(a) == 2 * 2 * 5 and a == b
    assert {p.name: p.read_bytes() for p in _sequences(dataset)} == {p.name: p.read_bytes() for p in _sequences(tmp_path / "w2")}
    ma = json.loads((dataset / "manifest.json").read_text())
    mb = json.loads((tmp_path / "w2" / "manifest.json").read_text())
    assert ma["shards"] == mb["shards"]


@needs_render
def test_lidarcap_export_carries_an_image_path(dataset):
    from simlidar.formats.lidarcap import KEYS

    with h5py.File(dataset / "lidarcap_train.hdf5", "r") as f:
        assert set(KEYS) | {"is_padding", "image_path"} == set(f.keys())
        paths = [p.decode() for p in f["image_path"][()]]
        assert len(paths) == f["pose"].shape[0] and "not an official" in f.attrs["image_path"]
    assert all(p.startswith("cameras/") and p.endswith(".png") and (dataset / p).is_file() for p in paths)
    assert {p.split("/")[1] for p in paths} <= {s.stem for s in _sequences(dataset)}   # one motion is held out


@needs_render
def test_validate_and_resume_cover_the_images(dataset, tmp_path, capsys):
    out = tmp_path / "copy"
    shutil.copytree(dataset, out)
    before = _images(out)
    assert main(["validate", str(out)]) == 0
    victim = sorted((out / "cameras").rglob("rgb/000001.png"))[0]
    victim.unlink()
    capsys.readouterr()
    assert main(["validate", str(out)]) == 1
    assert f"{victim}: recorded by" in capsys.readouterr().out
    assert main(["generate", str(dataset.parent / "cam.yaml"), "--out", str(out), "--resume", "--no-export"]) == 0
    assert main(["validate", str(out)]) == 0 and _images(out) == before


def _refused(tmp_path: Path, config: dict, field: str, text: str, capsys) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(config))
    assert main(["generate", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert f"{path}: {field}: " in err and text in err, err
    assert not (tmp_path / "out").exists()


def _with_camera(**entry) -> dict:
    cfg = copy.deepcopy(CONFIG)
    cfg["sensors"][0]["cameras"] = [entry] if "cameras" not in entry else entry["cameras"]
    return cfg


INTRINSICS = CAMERA["intrinsics"]
BAD = {
    "unknown preset": ({"preset": "gopro"}, "sensors[0].cameras[0].preset", "a camera preset (kitti-cam2, tum-fr1-rgb)"),
    "negative fx": ({"intrinsics": {**INTRINSICS, "fx": -300.0}}, "sensors[0].cameras[0].intrinsics.fx", "greater than 0"),
    "missing width": ({"intrinsics": {k: v for k, v in INTRINSICS.items() if k != "width"}},
                      "sensors[0].cameras[0].intrinsics.width", "required field missing"),
    "fractional height": ({"intrinsics": {**INTRINSICS, "height": 120.5}}, "sensors[0].cameras[0].intrinsics.height", "integer"),
    "two sources": ({"preset": "kitti-cam2", "intrinsics": INTRINSICS}, "sensors[0].cameras[0].preset", "exactly one of"),
    "no source": ({"spp": 4}, "sensors[0].cameras[0].preset", "exactly one of"),
    "typo": ({"preset": "kitti-cam2", "spq": 4}, "sensors[0].cameras[0].spq", "did you mean spp"),
    "pose and matrix": ({"preset": "kitti-cam2", "pose": POSE, "camera_from_lidar": np.eye(4).tolist()},
                        "sensors[0].cameras[0].pose", "not both"),
    "scaled extrinsic": ({"preset": "kitti-cam2", "camera_from_lidar": (2 * np.eye(4)).tolist()},
                         "sensors[0].cameras[0].camera_from_lidar", "rigid transform"),
    "distortion of a preset": ({"preset": "kitti-cam2", "distortion": [0.1, 0, 0, 0, 0]}, "sensors[0].cameras[0].distortion",
                               "only with 'intrinsics'"),
    "zero fps": ({"preset": "kitti-cam2", "fps": 0.0}, "sensors[0].cameras[0].fps", "greater than 0"),
    "duplicate names": ({"cameras": [{"preset": "kitti-cam2"}, {"preset": "kitti-cam2"}]}, "sensors[0].cameras[1].name",
                        "unique"),
    "bad name": ({"preset": "kitti-cam2", "name": "front left"}, "sensors[0].cameras[0].name", "folder name"),
    "missing calibration file": ({"calibration": "nowhere.yaml"}, "sensors[0].cameras[0].calibration", "no such calibration file"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_camera_entry_is_one_line(tmp_path, capsys, case):
    entry, field, text = BAD[case]
    _refused(tmp_path, _with_camera(**entry), field, text, capsys)


def test_calibration_file_relative_to_the_config(tmp_path):
    from simlidar.generate.config import load_generation_config

    (tmp_path / "calib").mkdir()
    (tmp_path / "calib" / "head.yaml").write_text(yaml.safe_dump({
        "image_width": 320, "image_height": 240, "camera_name": "head camera",
        "camera_matrix": {"rows": 3, "cols": 3, "data": [250.0, 0, 159.5, 0, 250.0, 119.5, 0, 0, 1]},
        "distortion_model": "plumb_bob", "distortion_coefficients": {"rows": 1, "cols": 5, "data": [-0.1, 0.01, 0, 0, 0]}}))
    (tmp_path / "c.yaml").write_text(yaml.safe_dump(_with_camera(calibration="calib/head.yaml", exposure_s=0.004, fps=5.0)))
    (setup,) = load_generation_config(tmp_path / "c.yaml").shards[0].cameras
    cam = setup.camera
    assert (cam.name, cam.width, cam.fx, cam.k1, cam.fps, cam.exposure_s, setup.spp) == ("head", 320, 250.0, -0.1, 5.0, 0.004, 16)


def test_configs_without_cameras_keep_their_canonical_form():
    from simlidar.generate.config import load_generation_config

    cfg = copy.deepcopy(CONFIG)
    del cfg["sensors"][0]["cameras"]
    loaded = load_generation_config(cfg)
    assert "cameras" not in loaded.raw["sensors"][0] and loaded.shards[0].cameras == ()
    assert load_generation_config(Path(__file__).parents[1] / "configs" / "camera.yaml").shards[0].cameras
