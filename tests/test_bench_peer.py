"""The bench's peer script (smplx + Open3D) makes real LiDARCap-ready frames: its person points lie
on the same body, posed by our own LBS at the same time, within the range noise; and
`simlidar bench pipeline --peer --json` reports the ratio measured in one run."""

from __future__ import annotations

import json

import numpy as np
import pytest

from simlidar.bench.raycast import open3d_status


@pytest.fixture(scope="module")
def built():
    if open3d_status() is not None:
        pytest.skip(f"open3d {open3d_status()}")
    from simlidar.bench.pipeline import _spec
    from simlidar.generate.shard import build_shard

    return build_shard(_spec("lidarhuman26m", 1024, 1, 4, 1))


def test_peer_points_lie_on_the_posed_body(built):
    from scipy.spatial import cKDTree

    from simlidar.bench.peer import PeerScript
    from simlidar.body import read_body_arrays

    sensor, scene, people, sim = built
    person = people[0]
    peer = PeerScript(person, sensor.noiseless(), sim.world_from_sensor, read_body_arrays("open"), scene.ground_z)
    cloud, parts, n = peer.frame(0.2)
    assert cloud.shape == (512, 3) and n > 20 and parts.min() >= 0 and parts.max() <= 23
    verts = person.posed(np.array([0.2]))[0][0]  # our LBS, world frame
    S = np.linalg.inv(sim.world_from_sensor)
    local = verts @ S[:3, :3].T + S[:3, 3]
    # a hit lies on a triangle; the nearest vertex is within a triangle's size (~3 cm on the open body)
    dist, _ = cKDTree(local).query(cloud)
    assert dist.max() < 0.05


def test_bench_pipeline_peer_json(built, tmp_path, capsys):
    from simlidar.cli import main

    out = tmp_path / "bench.json"
    args = ["bench", "pipeline", "--sensor", "lidarhuman26m", "--columns", "1024", "--people", "1", "--frames", "2", "--peer",
            "--json", str(out)]  # fmt: skip
    assert main(args) == 0
    report = json.loads(out.read_text())
    row = report["rows"][0]
    assert row["people"] == 1 and row["lidarcap_ready_fps"] > 0 and row["raw_fps"] > 0
    peer = report["peer"]
    assert peer["lidarcap_ready_fps"] > 0 and peer["ratio"] == pytest.approx(row["lidarcap_ready_fps"] / peer["lidarcap_ready_fps"])
    assert "x the peer" in capsys.readouterr().out
