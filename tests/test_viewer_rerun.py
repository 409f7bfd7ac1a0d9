"""`simlidar view`: the .rrd is read back with rerun's own reader (its dataframe API, through a
local catalog server on 127.0.0.1) and matches the sequence file; a LiDARCap file too; the web
viewer shows it (slow, where headless Chromium is installed)."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from simlidar.cli import main
from simlidar.formats.sequence import SequenceFile

rr = pytest.importorskip("rerun")
pytest.importorskip("datafusion")  # rerun-sdk[catalog]: the dataframe API

TINY = {
    "seed": 3, "duration_s": 0.3, "sensors": [{"preset": "lidarhuman26m", "columns": 1024}], "scenes": ["patio"],
    "motions": [{"name": "walking", "speed": 1.5}], "bodies": {"count": 2}, "people_per_scene": 2,
    "placements": [{"type": "line", "from": 12.0, "to": 16.0, "azimuth_deg": 5.0}],
    "simulation": {"noise": False, "store": "all"},
}  # fmt: skip


@pytest.fixture(scope="module")
def tiny_dataset(tmp_path_factory):
    """A 3-frame dataset: two people, every point stored (about 60k per frame)."""
    from simlidar.generate.config import load_generation_config
    from simlidar.generate.engine import run_generation

    out = tmp_path_factory.mktemp("tiny")
    run_generation(load_generation_config(TINY), out, quiet=True)
    return out


def read_rrd(path, contents: str = "/world/**", index: str = "frame"):
    """The recording as one Arrow table, one row per ``index`` value (rerun's dataframe API)."""
    with rr.server.Server(host="127.0.0.1", datasets={"rec": [str(path)]}) as server:
        client = server.client()  # must outlive the query
        table = client.get_dataset("rec").filter_contents(contents).reader(index=index).to_arrow_table()
    return table


def column(table, name: str) -> list:
    assert name in table.column_names, f"{name} not in {table.column_names}"
    return table.column(name).to_pylist()


def test_rrd_of_a_sequence_matches_the_file(tiny_dataset, tmp_path, capsys):
    rrd = tmp_path / "seq.rrd"
    assert main(["view", str(tiny_dataset), "--sequence", "0", "--out", str(rrd), "--color", "part"]) == 0
    assert "wrote" in capsys.readouterr().out
    seq_path = sorted((tiny_dataset / "sequences").glob("*.h5"))[0]
    table = read_rrd(rrd)
    with SequenceFile(seq_path) as seq:
        n_frames = len(seq)
        joints = seq.people("joints_world")
        poses = seq.f["frames/world_from_sensor"][()]
        assert column(table, "frame") == list(range(n_frames))
        positions = column(table, "/world/sensor/points:Points3D:positions")
        for f in range(n_frames):
            pts = seq.frame(f, ["x", "y", "z"])
            assert len(positions[f]) == len(pts["x"]) > 1000
            np.testing.assert_array_equal(np.asarray(positions[f], np.float32), np.stack([pts["x"], pts["y"], pts["z"]], 1))
        translation = column(table, "/world/sensor:Transform3D:translation")
        np.testing.assert_allclose(np.asarray(translation).reshape(n_frames, 3), poses[:, :3, 3], atol=1e-6)
    assert joints.shape[1] == 2
    skeleton_entities = {c.split(":")[0] for c in table.column_names if c.startswith("/world/people/")}
    assert skeleton_entities == {f"/world/people/{k}/{e}" for k in (1, 2) for e in ("skeleton", "joints")}
    for k in (1, 2):
        strips = column(table, f"/world/people/{k}/skeleton:LineStrips3D:strips")
        pts = column(table, f"/world/people/{k}/joints:Points3D:positions")
        for f in range(n_frames):
            assert len(strips[f]) == 23 and all(len(s) == 2 for s in strips[f])
            np.testing.assert_allclose(np.asarray(pts[f]), joints[f, k - 1], atol=1e-6)


def test_mesh_option_logs_a_posed_body_per_person_and_frame(tiny_dataset, tmp_path):
    seq_path = sorted((tiny_dataset / "sequences").glob("*.h5"))[0]
    rrd = tmp_path / "mesh.rrd"
    assert main(["view", str(seq_path), "--mesh", "--out", str(rrd)]) == 0
    table = read_rrd(rrd, "/world/people/**")
    verts = column(table, "/world/people/1/mesh:Mesh3D:vertex_positions")
    with SequenceFile(seq_path) as seq:
        assert len(verts) == len(seq)
    from simlidar.body import load_body

    assert all(len(v) == load_body("open").faces_np.max() + 1 for v in verts)


def test_rrd_of_a_lidarcap_file(tmp_path):
    import h5py

    from simlidar.body import load_body
    from lidarcap.synthetic import write_synthetic_lidarcap

    path = write_synthetic_lidarcap(tmp_path / "lidarcap_test.hdf5", load_body("open"), frames_per_seq=(16,), seed=1)
    rrd = tmp_path / "lc.rrd"
    assert main(["view", str(path), "--out", str(rrd)]) == 0
    table = read_rrd(rrd)
    with h5py.File(path, "r") as f:
        gt = f["full_joints"][()] + f["trans"][()][:, None]
        n = len(gt)
    assert column(table, "frame") == list(range(n))
    assert all(len(p) == 512 for p in column(table, "/world/sensor/points:Points3D:positions"))
    np.testing.assert_allclose(np.asarray(column(table, "/world/people/1/joints:Points3D:positions")), gt, atol=1e-5)


def test_view_refuses_bad_input(tiny_dataset, tmp_path, capsys):
    assert main(["view", str(tiny_dataset), "--sequence", "nope", "--out", str(tmp_path / "a.rrd")]) == 2
    assert "--sequence" in capsys.readouterr().err
    assert main(["view", str(tmp_path / "missing.h5")]) == 2
    assert main(["view", str(tiny_dataset), "--out", str(tmp_path / "a.txt")]) == 2
    assert not list(tmp_path.glob("*.rrd")) and not list(tmp_path.glob(".*"))


def _screenshot(url: str, out, wait_s: float = 40.0) -> bytes:
    """Open ``url`` in headless Chromium (software WebGL) and return a PNG once the page has shown
    the recording (polled over the DevTools protocol)."""
    import base64
    import json
    import subprocess
    import time
    import urllib.request

    import websocket

    from simlidar.viz.serve import free_port, stop_process_group

    port = free_port()
    cmd = [shutil.which("chromium"), "--headless=new", "--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
           "--window-size=1280,800", f"--remote-debugging-port={port}", f"--user-data-dir={out.parent / 'chromium'}", "about:blank"]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        for _ in range(200):
            try:
                tabs = json.loads(urllib.request.urlopen(f"http://127.0.0.1:{port}/json", timeout=1).read())
                break
            except OSError:
                time.sleep(0.1)
        ws = websocket.create_connection(next(t for t in tabs if t["type"] == "page")["webSocketDebuggerUrl"], timeout=60)
        ids = iter(range(1, 10_000))

        def call(method: str, **params):
            i = next(ids)
            ws.send(json.dumps({"id": i, "method": method, "params": params}))
            while True:
                msg = json.loads(ws.recv())
                if msg.get("id") == i:
                    return msg

        call("Page.navigate", url=url)
        png, deadline = b"", time.monotonic() + wait_s
        while time.monotonic() < deadline:
            time.sleep(5)
            png = base64.b64decode(call("Page.captureScreenshot", format="png")["result"]["data"])
            out.write_bytes(png)
            if _shows_points(out):
                break
        return png
    finally:
        stop_process_group(proc)  # Chromium's process group: the browser and its renderers


def _shows_points(png_path) -> bool:
    """The 3D view holds the person's points: enough pixels of person 1's colour (instance mode)."""
    import matplotlib.image as mpimg

    from simlidar.viz.colors import person_color

    img = (mpimg.imread(png_path)[..., :3] * 255).astype(np.int64)
    near = np.abs(img - np.asarray(person_color(1))).max(-1) < 40
    return int(near.sum()) > 30 and len(np.unique(img.reshape(-1, 3), axis=0)) > 50


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("chromium") is None, reason="headless Chromium is not installed (apt-get install chromium)")
def test_web_viewer_shows_the_recording(tiny_dataset, tmp_path):
    pytest.importorskip("websocket")  # websocket-client drives Chromium's DevTools protocol
    from simlidar.viz.serve import start_web_viewer, stop_process_group

    rrd = tmp_path / "seq.rrd"
    assert main(["view", str(tiny_dataset), "--out", str(rrd)]) == 0
    proc, url = start_web_viewer(rrd)
    try:
        _screenshot(url, tmp_path / "viewer.png")
    finally:
        stop_process_group(proc)
    shutil.copy(tmp_path / "viewer.png", tmp_path.parent / "web_viewer_screenshot.png")  # kept for a person to look at
    assert _shows_points(tmp_path / "viewer.png"), f"the web viewer shows no points ({tmp_path / 'viewer.png'})"


def test_moving_sensor_points_are_motion_compensated(tmp_path):
    """A 10 m/s platform: the recording's points, carried into the world with the sweep-start
    pose, land where points_in_world puts them (each at its own firing pose), not up to 1 m off."""
    from simlidar.formats import points_in_world
    from simlidar.generate.config import load_generation_config
    from simlidar.generate.engine import run_generation

    cfg = {**TINY, "sensors": [{"preset": "vlp-16", "columns": 512, "platform": {"type": "linear", "speed_mps": 10.0}}],
           "scenes": ["street"], "bodies": {"count": 1}, "people_per_scene": 1}  # fmt: skip
    manifest = run_generation(load_generation_config(cfg), tmp_path / "drive", quiet=True)
    seq_path = tmp_path / "drive" / manifest["shards"][0]["file"]
    rrd = tmp_path / "drive.rrd"
    assert main(["view", str(seq_path), "--out", str(rrd)]) == 0
    table = read_rrd(rrd)
    positions = column(table, "/world/sensor/points:Points3D:positions")
    with SequenceFile(seq_path) as seq:
        poses = seq.f["frames/world_from_sensor"][()]
        for f in range(len(seq)):
            world = np.asarray(positions[f], np.float64) @ poses[f, :3, :3].T + poses[f, :3, 3]
            np.testing.assert_allclose(world, points_in_world(seq_path, f), atol=1e-4)
            raw = np.stack([seq.frame(f, ["x", "y", "z"])[k] for k in "xyz"], 1) @ poses[f, :3, :3].T + poses[f, :3, 3]
            assert np.abs(raw - points_in_world(seq_path, f)).max() > 0.5  # what mapping with one pose would do


def test_rrd_of_a_prediction_on_a_real_scan(tmp_path):
    """``lidarcap predict --view`` on a real scan (KITTI layout): every point of the sweep, and the
    predicted skeleton of each person at the joints the .npz holds, box edges around it."""
    import torch

    from lidarcap.checkpoint import save_checkpoint
    from lidarcap.cli import main as lidarcap_main
    from lidarcap.model import LiDARCap, ModelConfig
    from simlidar.realscan import Box3D
    from simlidar.realscan.kitti import write_kitti_frame

    rng = np.random.default_rng(0)
    box = Box3D((9.0, 1.0, -0.88), (0.8, 0.7, 1.7), 0.4, "Pedestrian", {})
    person = rng.uniform(-0.3, 0.3, (300, 3)) * (1, 1, 2.6) + box.centre
    ground = np.c_[rng.uniform(0, 20, (500, 2)), np.full(500, -1.73)]
    points = np.concatenate([person, ground]).astype(np.float32)
    write_kitti_frame(tmp_path / "kitti", "000000", points, np.full(len(points), 0.3), [box], np.eye(4))
    torch.manual_seed(0)
    cfg = ModelConfig(variant="pgru", width=0.25, dropout=0.0, predict_trans=True)
    save_checkpoint(tmp_path / "m.pt", {"model": LiDARCap(cfg).state_dict(), "config": cfg.to_dict(), "epoch": 0})
    out = tmp_path / "pred.npz"
    assert lidarcap_main(["predict", "--ckpt", str(tmp_path / "m.pt"), "--input", str(tmp_path / "kitti"), "--out", str(out), "--view"]) == 0
    table = read_rrd(out.with_suffix(".rrd"))
    with np.load(out) as z:
        joints = z["joints"]
    assert [len(p) for p in column(table, "/world/sensor/points:Points3D:positions")] == [len(points)]
    np.testing.assert_allclose(np.asarray(column(table, "/world/prediction/0/joints:Points3D:positions")), joints, atol=1e-5)
    (edges,) = column(table, "/world/prediction/0/box:LineStrips3D:strips")
    assert len(edges) == 12
