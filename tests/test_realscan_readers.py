"""Real-scan readers (simlidar.realscan) on tiny files each test writes: a KITTI label becomes the
hand-computed Velodyne-frame box; the project's own point files and ROS 2 export read back point for
point; pickles are read only through the restricted unpickler; person crops keep the person, drop
the ground and assign the true rings from the beam table."""

from __future__ import annotations

import json
import pickle

import numpy as np
import pytest

from simlidar.cli import main
from simlidar.errors import SimlidarError
from simlidar.formats.points import read_points
from simlidar.realscan import assign_rings, crop_people, read_frames

# KITTI object frame 000114's calibration, typed in (camera-0 rectified <- Velodyne)
R0_RECT = [9.999239e-01, 9.837760e-03, -7.445048e-03, -9.869795e-03, 9.999421e-01, -4.278459e-03,
           7.402527e-03, 4.351614e-03, 9.999631e-01]  # fmt: skip
TR_VELO_TO_CAM = [7.533745e-03, -9.999714e-01, -6.166020e-04, -4.069766e-03, 1.480249e-02, 7.280733e-04,
                  -9.998902e-01, -7.631618e-02, 9.998621e-01, 7.523790e-03, 1.480755e-02, -2.717806e-01]  # fmt: skip
PEDESTRIAN = "Pedestrian 0.00 0 0.08 447.05 168.53 472.39 258.42 1.87 0.64 0.65 -3.25 1.78 15.37 -0.13"
CAR = "Car 0.50 2 -1.59 589.01 187.21 668.42 253.27 1.36 1.69 3.38 0.35 1.73 17.14 0.9"


def _write_kitti(root, label_lines, calib_lines=None, points=None):
    for d in ("velodyne", "label_2", "calib"):
        (root / d).mkdir(parents=True, exist_ok=True)
    pts = np.zeros((3, 4), np.float32) if points is None else points
    (root / "velodyne" / "000001.bin").write_bytes(pts.astype("<f4").tobytes())
    (root / "label_2" / "000001.txt").write_text("\n".join(label_lines) + "\n")
    if calib_lines is None:
        calib_lines = ["P0: " + " ".join(["0"] * 12), "R0_rect: " + " ".join(map(str, R0_RECT)),
                       "Tr_velo_to_cam: " + " ".join(map(str, TR_VELO_TO_CAM))]  # fmt: skip
    (root / "calib" / "000001.txt").write_text("\n".join(calib_lines) + "\n")


def _kitti_corners_velo(line: str) -> np.ndarray:
    """The 8 corners of a label's box the way KITTI's devkit builds them in the rectified camera
    frame (bottom at y, top at y - h), each mapped into the Velodyne frame by the inverse matrices."""
    v = [float(x) for x in line.split()[8:15]]
    h, w, l, x, y, z, ry = v
    xc, zc = np.array([1, -1, -1, 1]) * l / 2, np.array([1, 1, -1, -1]) * w / 2
    rot = np.array([[np.cos(ry), 0, np.sin(ry)], [0, 1, 0], [-np.sin(ry), 0, np.cos(ry)]])
    cam = np.concatenate([np.c_[xc, np.zeros(4), zc], np.c_[xc, -h * np.ones(4), zc]]) @ rot.T + [x, y, z]
    return (np.c_[cam, np.ones(8)] @ _velo_from_rect().T)[:, :3]


def _velo_from_rect() -> np.ndarray:
    """(4,4) inv(R0_rect @ Tr_velo_to_cam), by solving with each matrix in turn."""
    r0, tr = np.eye(4), np.eye(4)
    r0[:3, :3] = np.reshape(R0_RECT, (3, 3))
    tr[:3] = np.reshape(TR_VELO_TO_CAM, (3, 4))
    return np.linalg.solve(tr, np.linalg.solve(r0, np.eye(4)))


def test_kitti_label_becomes_the_hand_computed_velodyne_box(tmp_path):
    _write_kitti(tmp_path, [PEDESTRIAN, "DontCare -1 -1 -10 1 2 3 4 -1 -1 -1 -1000 -1000 -1000 -10", CAR])
    for frames in (read_frames(tmp_path), read_frames(tmp_path / "velodyne" / "000001.bin")):
        (f,) = frames
        assert f.frame_id == "000001" and f.sensor == "hdl-64e" and f.mount_height_m == 1.73
        assert [b.label for b in f.boxes] == ["Pedestrian", "Car"]  # DontCare skipped
        for box, line in zip(f.boxes, (PEDESTRIAN, CAR)):
            expected = _kitti_corners_velo(line)
            got = box.corners()
            # the same 8 corners (each matched to its nearest): the box is level in the Velodyne frame,
            # the camera's "up" maps to a direction ``tilt`` away from +z, so a corner moves at most
            # its distance from the centre times the tilt (~2 cm here)
            d = np.linalg.norm(got[:, None] - expected[None], axis=2)
            up = _velo_from_rect()[:3, :3] @ [0.0, -1.0, 0.0]
            tilt = np.arccos(up[2])
            assert 0.005 < tilt < 0.03
            assert sorted(d.argmin(axis=1)) == list(range(8))
            assert d.min(axis=1).max() <= np.linalg.norm(box.size) / 2 * tilt
            np.testing.assert_allclose(box.centre, expected.mean(axis=0), atol=1e-9)
            h, w, l, ry = (float(line.split()[i]) for i in (8, 9, 10, 14))
            assert box.size == (l, w, h)
            # heading: the bottom edge from corner 1 (-l/2) to corner 0 (+l/2) runs along +length
            edge = expected[0] - expected[1]
            assert abs(np.angle(np.exp(1j * (box.yaw - np.arctan2(edge[1], edge[0]))))) < 1e-3
            assert abs(np.angle(np.exp(1j * (box.yaw - (-ry - np.pi / 2))))) < np.radians(1.0)
    ped, car = read_frames(tmp_path)[0].boxes
    assert ped.is_person and not car.is_person
    assert (ped.meta["truncated"], ped.meta["occluded"], car.meta["truncated"], car.meta["occluded"]) == (0.0, 0, 0.5, 2)
    # Velodyne x forward ~ camera z: the pedestrian 15.37 m ahead, 3.25 m to the left
    assert ped.centre[0] == pytest.approx(15.37 + 0.27, abs=0.1) and ped.centre[1] == pytest.approx(3.25, abs=0.05)
    assert ped.bottom_z == pytest.approx(_kitti_corners_velo(PEDESTRIAN)[:4, 2].mean(), abs=1e-3)  # h/2 (1 - cos tilt)


@pytest.mark.parametrize("case, expected", [
    ("label", "15 values"), ("calib", "Tr_velo_to_cam"), ("bin", "multiple of 16"),
])  # fmt: skip
def test_bad_kitti_inputs_fail_on_one_line(tmp_path, case, expected):
    calib = ["R0_rect: " + " ".join(map(str, R0_RECT))] if case == "calib" else None
    label = [PEDESTRIAN.rsplit(" ", 1)[0]] if case == "label" else [PEDESTRIAN]
    _write_kitti(tmp_path, label, calib)
    if case == "bin":
        (tmp_path / "velodyne" / "000001.bin").write_bytes(b"\0" * 17)
    with pytest.raises(SimlidarError, match=expected) as e:
        read_frames(tmp_path)
    assert "\n" not in str(e.value)


@pytest.fixture(scope="module")
def scans(tmp_path_factory):
    """One noiseless sweep of a person 8 m away on the flat open field (level sensor 2 m up), as
    ``simlidar scan`` writes it in every format (vlp-16), and an os1-64 sweep (a beam-origin offset)."""
    d = tmp_path_factory.mktemp("realscan")
    for ext in ("h5", "pcd", "ply", "bin"):
        assert main(["scan", "--sensor", "vlp-16", "--scene", "open-field", "--person-distance", "8", "--no-noise",
                     "--out", str(d / f"v.{ext}")]) == 0  # fmt: skip
    assert main(["scan", "--sensor", "os1-64", "--scene", "open-field", "--person-distance", "8", "--no-noise",
                 "--out", str(d / "o.h5")]) == 0  # fmt: skip
    return d


def test_point_files_from_the_exporters_read_back(scans, tmp_path):
    ref = read_points(scans / "v.h5")
    xyz = np.stack([ref["x"], ref["y"], ref["z"]], axis=1)
    for name in ("v.h5", "v.pcd", "v.ply"):
        (f,) = read_frames(scans / name)
        assert f.frame_id == "v" and f.points.dtype == np.float32
        np.testing.assert_array_equal(f.points, xyz)
        np.testing.assert_array_equal(f.intensity, ref["intensity"])
        np.testing.assert_array_equal(f.ring, ref["ring"])
        np.testing.assert_array_equal(f.point_time_s, ref["time"])
    (f,) = read_frames(scans / "v.bin", bin_columns=4)
    np.testing.assert_array_equal(f.points, xyz)
    np.testing.assert_allclose(f.intensity, ref["intensity"] / max(1.0, ref["intensity"].max()), rtol=1e-6)
    assert f.ring is None
    # ascii PCD and PLY, a 5-float .bin and an .npy written here hold the same values
    cols = np.c_[xyz, ref["intensity"], ref["ring"]].astype(np.float32)
    head = ["VERSION 0.7", "FIELDS x y z intensity ring", "SIZE 4 4 4 4 2", "TYPE F F F F U", "COUNT 1 1 1 1 1",
            f"WIDTH {len(cols)}", "HEIGHT 1", f"POINTS {len(cols)}", "DATA ascii"]  # fmt: skip
    rows = [" ".join(f"{v!r}" for v in map(float, r[:4])) + f" {int(r[4])}" for r in cols]
    (tmp_path / "a.pcd").write_text("\n".join(head + rows) + "\n")
    ply = ["ply", "format ascii 1.0", "comment written by a test", f"element vertex {len(cols)}", "property float x",
           "property float y", "property float z", "property float intensity", "property ushort ring", "end_header"]  # fmt: skip
    (tmp_path / "a.ply").write_text("\n".join(ply + rows) + "\n")
    (tmp_path / "a.bin").write_bytes(cols.astype("<f4").tobytes())
    np.save(tmp_path / "a.npy", cols)
    for name in ("a.pcd", "a.ply", "a.bin", "a.npy"):
        (f,) = read_frames(tmp_path / name, bin_columns=5 if name == "a.bin" else None)
        np.testing.assert_array_equal(f.points, xyz, err_msg=name)
        np.testing.assert_array_equal(f.intensity, ref["intensity"], err_msg=name)
        np.testing.assert_array_equal(f.ring, ref["ring"], err_msg=name)
    # a header declaring more points than the file holds; binary_compressed; an odd-sized .bin
    data = (scans / "v.pcd").read_bytes()
    bad = tmp_path / "short.pcd"
    bad.write_bytes(data.replace(f"POINTS {len(cols)}".encode(), f"POINTS {len(cols) + 1}".encode()))
    with pytest.raises(SimlidarError, match="points declared"):
        read_frames(bad)
    bad.write_bytes(data.replace(b"DATA binary\n", b"DATA binary_compressed\n"))
    with pytest.raises(SimlidarError, match="binary_compressed"):
        read_frames(bad)
    (tmp_path / "odd.bin").write_bytes(b"\0" * 24)
    with pytest.raises(SimlidarError, match="16 .* or 20"):
        read_frames(tmp_path / "odd.bin")


@pytest.fixture(scope="module")
def sequence(tmp_path_factory):
    from simlidar.generate.config import load_generation_config
    from simlidar.generate.engine import run_generation

    tiny = {"seed": 5, "duration_s": 0.3, "sensors": [{"preset": "vlp-16", "columns": 600}], "scenes": ["street"],
            "motions": [{"name": "waving"}], "bodies": {"count": 1},
            "placements": [{"type": "line", "from": 10.0, "to": 12.0, "azimuth_deg": 0.0}]}  # fmt: skip
    out = tmp_path_factory.mktemp("ros")
    manifest = run_generation(load_generation_config(tiny), out, quiet=True)
    return out / manifest["shards"][0]["file"]


@pytest.mark.parametrize("fmt", ["mcap", "rosbag2"])
def test_ros2_export_reads_back_with_a_box_file(sequence, tmp_path, fmt):
    from simlidar.formats.sequence import SequenceFile

    start = 1_700_000_000.25
    out = tmp_path / ("seq.mcap" if fmt == "mcap" else "bag")
    assert main(["export", str(sequence), "--format", fmt, "--out", str(out), "--start-time", str(start)]) == 0
    with SequenceFile(sequence) as seq:
        refs = [seq.frame(f) for f in range(len(seq))]
        stamps = [round((start + t) * 1e9) for t in seq.f["frames/time_s"][()]]
    stamp1 = stamps[1]
    boxes = tmp_path / "boxes.json"
    boxes.write_text(json.dumps([{"centre": [11, 0, -1], "size": [0.6, 0.6, 1.8], "yaw": 0.0, "class": "pedestrian", "frame": 0},
                                 {"centre": [12, 0, -1], "size": [0.6, 0.6, 1.8], "yaw": 0.5, "class": "pedestrian", "frame": str(stamp1)}]))  # fmt: skip
    frames = read_frames(out, boxes=boxes)
    assert len(frames) == len(refs) > 1
    for f, ref, stamp in zip(frames, refs, stamps):
        assert f.stamp_ns == stamp
        np.testing.assert_array_equal(f.points, np.stack([ref["x"], ref["y"], ref["z"]], axis=1))
        np.testing.assert_array_equal(f.intensity, ref["intensity"])
        np.testing.assert_array_equal(f.ring, ref["ring"])
        np.testing.assert_array_equal(f.point_time_s, ref["time"])
    assert [len(f.boxes) for f in frames[:2]] == [1, 1] and frames[1].boxes[0].yaw == 0.5
    boxes.write_text(json.dumps([{"centre": [1, 0, 0], "size": [1, 1, 1], "yaw": 0, "class": "pedestrian", "frame": 99}]))
    with pytest.raises(SimlidarError, match="frame 99"):
        read_frames(out, boxes=boxes)


class _Evil:
    def __init__(self, marker):
        self.marker = marker

    def __reduce__(self):
        import os

        return os.system, (f"touch {self.marker}",)


def test_pickles_are_read_only_through_the_restricted_unpickler(tmp_path):
    from simlidar.safe_pickle import load_pickle

    marker = tmp_path / "ran"
    evil = tmp_path / "evil.pkl"
    evil.write_bytes(pickle.dumps({"data_list": [_Evil(marker)]}))
    with pytest.raises(SimlidarError, match="refused global"):
        load_pickle(evil, "info pickle")
    assert not marker.exists()
    doc = {"a": np.arange(6, dtype=np.float32).reshape(2, 3), "n": np.int64(7), "t": (1, "x", [2.5, None]), "s": {1, 2}}
    for protocol in (2, pickle.HIGHEST_PROTOCOL):
        (tmp_path / "ok.pkl").write_bytes(pickle.dumps(doc, protocol=protocol))
        back = load_pickle(tmp_path / "ok.pkl", "info pickle")
        np.testing.assert_array_equal(back["a"], doc["a"])
        assert back["a"].dtype == np.float32 and back["n"] == 7 and back["t"] == doc["t"] and back["s"] == {1, 2}
    # a nuScenes keyframe and an mmdetection3d v1.x info pickle: boxes as stored, point counts agree
    rng = np.random.default_rng(0)
    boxes = [[3.0, -2.0, 0.5, 4.0, 2.0, 3.0, 0.7], [-5.0, 6.0, -1.0, 0.7, 0.6, 1.8, -2.0]]
    xyz = np.concatenate([rng.uniform(-20, 20, (4000, 3)), rng.normal([-5.0, 6.0, -1.0], 0.4, (40, 3))])
    pts = np.c_[xyz, rng.uniform(0, 255, len(xyz)), rng.integers(0, 32, len(xyz))].astype(np.float32)
    sweep = tmp_path / "n008__LIDAR_TOP__1.pcd.bin"
    sweep.write_bytes(pts.tobytes())
    counts = []
    for x, y, z, dx, dy, dz, yaw in boxes:  # the points' coordinates along the box's axes
        d = pts[:, :3].astype(np.float64) - [x, y, z]
        along = d[:, 0] * np.cos(yaw) + d[:, 1] * np.sin(yaw)
        across = -d[:, 0] * np.sin(yaw) + d[:, 1] * np.cos(yaw)
        counts.append(int(np.sum((np.abs(along) <= dx / 2) & (np.abs(across) <= dy / 2) & (np.abs(d[:, 2]) <= dz / 2))))
    info = {"metainfo": {"categories": {"car": 0, "pedestrian": 7}, "info_version": "1.1"},
            "data_list": [{"lidar_points": {"lidar_path": f"samples/LIDAR_TOP/{sweep.name}", "num_pts_feats": 5},
                           "instances": [{"bbox_3d": b, "bbox_label_3d": lab, "num_lidar_pts": np.int64(n)}
                                         for b, lab, n in zip(boxes, (0, 7), counts)]}]}  # fmt: skip
    (tmp_path / "info.pkl").write_bytes(pickle.dumps(info))
    (f,) = read_frames(sweep, boxes=tmp_path / "info.pkl")
    assert [b.label for b in f.boxes] == ["car", "pedestrian"] and f.ring is not None and f.ring.max() <= 31
    for b, n in zip(f.boxes, counts):
        assert int(b.contains(f.points).sum()) == b.meta["num_lidar_pts"] == n > 0


@pytest.mark.parametrize("preset, name", [("vlp-16", "v.h5"), ("os1-64", "o.h5")])
def test_a_person_crop_keeps_the_person_drops_the_ground_and_finds_the_rings(scans, tmp_path, preset, name):
    from simlidar.sensor import load_sensor

    ref = read_points(scans / name)
    person = ref["label"] == 1
    xyz = np.stack([ref["x"], ref["y"], ref["z"]], axis=1)
    ground_z = -2.0  # the open field's ground, 2 m under the level sensor
    cx, cy = xyz[person, :2].mean(axis=0)
    top = float(xyz[person, 2].max())
    boxes = tmp_path / "boxes.csv"
    boxes.write_text(f"frame,class,x,y,z,l,w,h,yaw,occluded\n0,pedestrian,{cx},{cy},{(top + ground_z) / 2},0.9,0.9,{top - ground_z},0.3,0\n")
    pts = np.c_[xyz, ref["intensity"]].astype(np.float32)
    np.save(tmp_path / "scan.npy", pts)  # x y z intensity: no rings in the file
    (frame,) = read_frames(tmp_path / "scan.npy", boxes=boxes)
    assert frame.ring is None
    (crop,) = crop_people(frame, sensor=preset, margin_m=0.2)
    box = frame.boxes[0]
    assert crop.ground_fit == "fit" and np.allclose(crop.ground, (0.0, 0.0, ground_z), atol=2e-3)
    # exactly the points in the box + margin that stand 0.12 m or more above the ground, all the person's
    keep = box.contains(xyz, 0.2) & (xyz[:, 2] - ground_z >= 0.12)
    np.testing.assert_array_equal(crop.points, xyz[keep])
    assert np.all(person[keep]) and keep.sum() >= 0.9 * person.sum()
    in_margin = box.contains(xyz, 0.2)
    assert crop.ground_removed == in_margin.sum() - keep.sum() >= np.sum(in_margin & (ref["label"] == 2)) > 0  # + feet
    assert crop.ring_source == "beam table"
    np.testing.assert_array_equal(crop.ring, ref["ring"][keep])
    np.testing.assert_array_equal(assign_rings(xyz, load_sensor(preset)), ref["ring"])  # the whole sweep too
    np.testing.assert_allclose(crop.range_m, ref["range"][keep], rtol=1e-5)
    rings, counts = crop.ring_counts()
    true_rings, true_counts = np.unique(ref["ring"][keep], return_counts=True)
    np.testing.assert_array_equal(rings, true_rings)
    np.testing.assert_array_equal(counts, true_counts)
    assert crop.occluded == 0 and crop.distance_xy_m == pytest.approx(np.hypot(cx, cy))
    # the file's own rings win over the beam table's
    (crop,) = crop_people(read_frames(scans / name, boxes=boxes)[0], sensor=None)
    assert crop.ring_source == "file"
    np.testing.assert_array_equal(crop.ring, ref["ring"][keep])


def test_realscan_info_prints_and_writes_the_people(tmp_path, capsys):
    root = tmp_path / "kitti"
    root.mkdir()
    _write_kitti(root, [PEDESTRIAN, CAR])
    ped = read_frames(root)[0].boxes[0]
    rng = np.random.default_rng(1)
    local = rng.uniform(-0.25, 0.25, (50, 3)) * [1, 1, 3]  # 50 points inside the pedestrian's box
    pts = np.c_[local + ped.centre, rng.uniform(0, 1, 50)].astype(np.float32)
    _write_kitti(root, [PEDESTRIAN, CAR], points=pts)
    assert main(["realscan", "info", str(root), "--out", str(tmp_path / "crops.json")]) == 0
    out = capsys.readouterr().out
    assert "000001: 50 points, 1 of 2 boxes people (rings from hdl-64e's beam table)" in out
    (doc,) = json.loads((tmp_path / "crops.json").read_text())
    assert (doc["frame"], doc["box"], doc["points"], doc["occluded"], doc["ring_source"]) == ("000001", 0, 50, 0, "beam table")
    assert sum(doc["points_per_ring"].values()) == 50 and doc["distance_xy_m"] == pytest.approx(np.hypot(*ped.centre[:2]), abs=1e-3)
    assert main(["realscan", "info", str(root), "--out", str(tmp_path / "crops.npz")]) == 0
    with np.load(tmp_path / "crops.npz") as z:
        np.testing.assert_array_equal(np.sort(z["crop0_points"], axis=0), np.sort(pts[:, :3], axis=0))
    assert main(["realscan", "info", str(root), "--boxes", str(tmp_path / "b.json")]) == 2
    assert "label_2 holds the boxes" in capsys.readouterr().err


def test_only_the_command_line_and_fidelity_import_realscan():
    """Imports go one way: realscan reads sensor, formats, errors; nothing imports realscan but the
    CLI and the fidelity comparison built on it."""
    import ast
    from pathlib import Path

    import simlidar

    root = Path(simlidar.__file__).parent
    offenders = []
    for path in sorted(root.rglob("*.py")):
        rel = path.relative_to(root).as_posix()
        if rel.startswith(("realscan/", "cli/", "fidelity/")):
            continue
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                [node.module or ""] if isinstance(node, ast.ImportFrom) else []  # fmt: skip
            offenders += [f"{rel}:{node.lineno}" for n in names if n.startswith("simlidar.realscan")]
    assert offenders == []
