"""`simlidar scan`: one labelled sweep written as .h5, .ply, .pcd and KITTI .bin, read back."""

from __future__ import annotations

import h5py
import numpy as np
import pytest
import trimesh

from simlidar.cli import main
from simlidar.formats.points import read_points
from simlidar.point_fields import POINT_FIELDS, RETURN_FIELDS

FIELDS = {**POINT_FIELDS, **RETURN_FIELDS}  # the vlp-16's default beam-edge model adds return_index and mixed


@pytest.fixture(scope="module")
def scans(tmp_path_factory):
    d = tmp_path_factory.mktemp("scan")
    for ext in ("h5", "ply", "pcd", "bin"):
        assert main(["scan", "--sensor", "vlp-16", "--scene", "street", "--person-distance", "10",
                     "--seed", "1", "--out", str(d / f"s.{ext}")]) == 0
    return d


def test_every_format_holds_the_same_sweep(scans):
    with h5py.File(scans / "s.h5", "r") as f:
        ref = {k: f["points"][k][()] for k in f["points"]}
        assert set(ref) == set(FIELDS)
        assert f.attrs["sensor"] == "vlp-16"
    n = len(ref["x"])
    assert n > 1000 and np.count_nonzero(ref["instance"] == 1) > 10
    # range is the distance from the beam origin (the origin for a Velodyne)
    np.testing.assert_allclose(np.linalg.norm(np.stack([ref["x"], ref["y"], ref["z"]], 1), axis=1), ref["range"], rtol=1e-5)
    for ext in ("ply", "pcd"):
        back = read_points(scans / f"s.{ext}")
        assert set(back) == set(FIELDS)
        for k in FIELDS:
            np.testing.assert_array_equal(back[k], ref[k])
    cloud = trimesh.load(scans / "s.ply")  # an independent PLY reader
    np.testing.assert_allclose(np.asarray(cloud.vertices), np.stack([ref["x"], ref["y"], ref["z"]], 1), atol=1e-6)
    kitti = np.fromfile(scans / "s.bin", dtype="<f4").reshape(-1, 4)
    np.testing.assert_array_equal(kitti[:, :3], np.stack([ref["x"], ref["y"], ref["z"]], 1))
    assert 0 <= kitti[:, 3].min() and kitti[:, 3].max() <= 1
    header = (scans / "s.pcd").read_bytes()[:600].decode(errors="ignore")
    assert "FIELDS x y z range intensity ring" in header and f"POINTS {n}" in header and "DATA binary" in header


def test_pcd_and_ply_read_back_by_their_own_libraries_field_by_field(scans):
    """Independent readers: pypcd4 for .pcd and plyfile for .ply give every field, type and value."""
    from plyfile import PlyData
    from pypcd4 import PointCloud

    ref = read_points(scans / "s.h5")
    pcd = PointCloud.from_path(scans / "s.pcd")
    assert pcd.fields == tuple(FIELDS) and pcd.points == len(ref["x"])
    ply = PlyData.read(str(scans / "s.ply"))["vertex"].data
    assert ply.dtype.names == tuple(FIELDS) and len(ply) == len(ref["x"])
    for k, dt in FIELDS.items():
        assert pcd.pc_data[k].dtype == np.dtype(dt) and ply[k].dtype == np.dtype(dt), k
        np.testing.assert_array_equal(pcd.pc_data[k], ref[k], err_msg=f"pcd {k}")
        np.testing.assert_array_equal(ply[k], ref[k], err_msg=f"ply {k}")


def test_rings_and_times_follow_the_sensor(scans):
    ref = read_points(scans / "s.h5")
    assert ref["ring"].min() >= 0 and ref["ring"].max() == 15
    assert 0 <= ref["time"].min() and ref["time"].max() < 0.1


def test_unknown_extension_is_refused(tmp_path, capsys):
    assert main(["scan", "--out", str(tmp_path / "s.xyz")]) == 2
    assert "--out" in capsys.readouterr().err and not (tmp_path / "s.xyz").exists()
