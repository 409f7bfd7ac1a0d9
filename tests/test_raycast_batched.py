"""The batched Warp caster (run here on Warp's CPU device; the same kernel runs on CUDA): many
person-frames in one launch give the compiled angular caster's hits bit for bit on a rotating
grid, agree with the Embree BVH caster on any rays (within Embree's float32 rounding), and a
generation with ``people_caster: warp`` writes the same bytes as the default on a static sensor."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("warp")

from simlidar.raycast import AngularPosedCaster, BVHPosedCaster, PosedMesh  # noqa: E402
from simlidar.raycast.batched import BatchedPosedCaster  # noqa: E402
from simlidar.scene import load_scene  # noqa: E402
from simlidar.sensor import load_sensor  # noqa: E402
from simlidar.simulate.plan import angular_window
from simlidar.simulate.scene_scan import cast_static  # noqa: E402

FIELDS = ("ray", "pose", "t", "prim_id", "uv", "normal")


@pytest.fixture(scope="module")
def scan_and_meshes(body_zup):
    """An os1-64 scan of the open field and the open body 7 m away in three frames of motion."""
    v, faces = body_zup
    static = cast_static(load_sensor("os1-64").noiseless(), load_scene("open-field"), mount=(0.0, 0.0, 1.8, 0.0, 0.05, 0.2))
    T = static.world_from_sensor
    d = T[:3, :3] @ [1.0, 0.0, 0.0]
    d[2] = 0.0
    v = v + [T[0, 3], T[1, 3], 0.0] + 7.0 * d / np.linalg.norm(d)
    L = static.sensor.num_beams
    meshes = []
    for f in range(3):  # each frame: the body stepping, its window in 2-column blocks, interpolated keys
        vf = v + [0.05 * f, 0.02 * f, 0.0]
        cols = angular_window(static, vf[None], 0.3)
        blocks = [(c[:, None] * L + np.arange(L)).ravel() for c in np.array_split(cols, len(cols) // 2)]
        keys = np.stack([vf, vf + [0.01, 0.0, 0.0], vf + [0.02, 0.01, 0.005]])
        pos = np.linspace(0.0, 2.0, len(blocks))
        key = np.minimum(np.floor(pos).astype(np.int64), 1)
        meshes.append(PosedMesh(faces, keys, blocks, key, pos - key))
    half = len(blocks) // 2  # explicit poses: the left and right halves of the window
    meshes.append(PosedMesh.of_poses(faces, [(v, np.concatenate(blocks[:half])),
                                             (v + [0.0, 0.0, 0.01], np.concatenate(blocks[half:]))]))
    return static, meshes


def test_batched_caster_equals_the_compiled_angular_caster_bit_for_bit(scan_and_meshes):
    static, meshes = scan_and_meshes
    t_max = static.sensor.return_model.max_range_m * 1.5
    batch = BatchedPosedCaster("cpu").cast_batch([(m, static.origins_w, static.dirs_w, t_max) for m in meshes])
    angular = AngularPosedCaster(static.grid, static.world_from_sensor)
    for mesh, got in zip(meshes, batch):
        want = angular.cast_posed(mesh, static.origins_w, static.dirs_w, t_max=t_max)
        assert len(want) > 50
        for f in FIELDS:
            assert np.array_equal(getattr(got, f), getattr(want, f)), f


def test_batched_caster_agrees_with_the_bvh_caster_on_any_rays(scan_and_meshes):
    """Rays that are no rotating grid (every ray jittered): Warp (float64) against Embree (float32)."""
    static, meshes = scan_and_meshes
    rng = np.random.default_rng(1)
    d = static.dirs_w + rng.normal(0.0, 2e-3, static.dirs_w.shape)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    mesh = meshes[0]
    a = BatchedPosedCaster("cpu").cast_posed(mesh, static.origins_w, d)
    b = BVHPosedCaster("embree").cast_posed(mesh, static.origins_w, d)
    both, ia, ib = np.intersect1d(a.ray, b.ray, return_indices=True)
    assert len(both) > 50 and len(both) >= 0.99 * max(len(a), len(b))  # silhouette grazes aside
    same = a.prim_id[ia] == b.prim_id[ib]
    assert same.mean() > 0.98  # shared edges aside
    assert np.abs(a.t[ia][same] - b.t[ib][same]).max() < 1e-4
    assert np.array_equal(a.pose[ia], b.pose[ib])


@pytest.mark.slow
def test_generation_with_the_warp_caster_writes_the_default_bytes(tmp_path):
    """Thin rays: the Warp caster measures no beams (the edge model needs the angular caster)."""
    import h5py

    from simlidar.generate.config import load_generation_config
    from simlidar.generate.shard import run_shard

    base = {"seed": 4, "duration_s": 0.4, "sensors": [{"preset": "os1-64", "columns": 1024, "beam": "thin"}], "scenes": ["patio"],
            "motions": ["walking"], "people_per_scene": 2, "bodies": {"population": "mean"}, "placements": [{"type": "line", "from": 10.0, "to": 14.0}]}
    out = {}
    for caster in ("auto", "warp"):
        cfg = load_generation_config({**base, "simulation": {"people_caster": caster}}, source="test")
        entry = run_shard(cfg.shards[0], tmp_path / caster)
        with h5py.File(tmp_path / caster / entry["file"]) as f:
            out[caster] = {f"{g}/{k}": f[g][k][()] for g in ("frames", "people", "points") for k in f[g]}
    assert out["auto"].keys() == out["warp"].keys()
    for k, v in out["auto"].items():
        assert np.array_equal(v, out["warp"][k]), k
    assert (out["auto"]["points/instance"] > 0).sum() > 100
