"""The README's commands that no other test runs: motion and body sub-commands, sensors."""

from __future__ import annotations

import numpy as np
import trimesh

from simlidar.body import load_body
from simlidar.cli import main
from simlidar.motion import load_motion


def test_motion_list_show_export(tmp_path, capsys):
    assert main(["motion", "list"]) == 0
    names = [ln.split()[0] for ln in capsys.readouterr().out.splitlines() if ln.strip()]
    assert len(names) >= 20 and "walking" in names and "bowing" in names
    png = tmp_path / "jj.png"
    assert main(["motion", "show", "jumping_jacks", "--out", str(png)]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    for ext in ("npz", "bvh"):
        out = tmp_path / f"walk.{ext}"
        assert main(["motion", "export", "walking", "--speed", "1.2", "--duration", "2", "--out", str(out)]) == 0
        m = load_motion(str(out))
        assert m.num_frames >= 20 and np.isfinite(m.poses).all()
        # 1.2 x the 1.3 m/s walk: the root travels about 1.56 m/s
        speed = np.linalg.norm(m.trans[-1, :2] - m.trans[0, :2]) / m.duration_s
        assert 1.3 < speed < 1.8
    assert main(["motion", "show", "moonwalk", "--out", str(png)]) == 2


def test_body_info_and_export(tmp_path, capsys):
    assert main(["body", "info", "open"]) == 0
    out = capsys.readouterr().out
    assert "13718" in out
    mesh_path = tmp_path / "walk.ply"
    assert main(["body", "export", "open", "--pose", "walking", "--frame", "5", "--out", str(mesh_path)]) == 0
    mesh = trimesh.load(mesh_path, process=False)
    body = load_body("open")
    assert mesh.vertices.shape == (body.num_vertices, 3) and len(mesh.faces) == len(body.faces_np)
    zero = tmp_path / "zero.ply"
    assert main(["body", "export", "open", "--pose", "zero", "--out", str(zero)]) == 0
    rest = body(np.zeros((1, 72))).vertices[0].numpy()
    np.testing.assert_allclose(trimesh.load(zero, process=False).vertices, rest, atol=1e-5)


def test_sensors_table_and_yaml(capsys):
    assert main(["sensors"]) == 0
    table = capsys.readouterr().out
    for name in ("vlp-16", "hdl-64e", "os1-128", "waymo-top", "lidarhuman26m"):
        assert name in table
    assert main(["sensors", "lidarhuman26m"]) == 0
    assert "2048" in capsys.readouterr().out
    assert main(["sensors", "vlp-17"]) == 2
