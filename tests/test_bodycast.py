"""The angular-bucketing body caster gives Embree's hits (ray set, triangle ids, t within 1e-4 m)."""

from __future__ import annotations

import numpy as np
import pytest

from simlidar.raycast import available_backends, make_raycaster
from simlidar.scene import load_scene
from simlidar.sensor import load_sensor, sweep_rays, with_overrides
from simlidar.sensor.rays import ray_grid
from simlidar.raycast.angular import block_map, cast_angular, cast_body
from simlidar.raycast.compiled import cast_angular_compiled
from simlidar.simulate.plan import angular_window
from simlidar.simulate.scene_scan import cast_static
from simlidar.simulate.sweep import simulate_sweep

pytestmark = pytest.mark.skipif("embree" not in available_backends(), reason="needs embreex")

SENSORS = ["vlp-16", "hdl-64e", "os1-128", "lidarhuman26m"]
MOUNT = (0.3, -0.2, 2.5, 0.02, np.radians(7.0), 0.4)  # pitched down 7 deg, rolled, yawed
EDGE = 1e-3  # barycentric distance to an edge below which either neighbour (or a miss) is right


@pytest.fixture(scope="module")
def statics():
    scene = load_scene("open-field")
    cache = {}

    def get(name: str):
        if name not in cache:
            cache[name] = cast_static(load_sensor(name).noiseless(), scene, mount=MOUNT)
        return cache[name]

    return get


def place(static, body_zup, distance_m: float, azimuth_deg: float, n_block_poses: int, step_m):
    """Body vertices per block: on the ground plane at ``distance_m`` along the sensor's
    ``azimuth_deg`` direction, moved by ``step_m`` (3,) between consecutive blocks."""
    v, _ = body_zup
    T = static.world_from_sensor
    a = np.radians(azimuth_deg)
    d = T[:3, :3] @ [np.cos(a), np.sin(a), 0.0]
    d[2] = 0.0
    base = v + [T[0, 3], T[1, 3], 0.0] + distance_m * d / np.linalg.norm(d)
    return base[None] + (np.arange(n_block_poses) - n_block_poses / 2)[:, None, None] * np.asarray(step_m)


def embree_reference(static, verts, faces, block_cols):
    """Per-block Embree cast (the reference path): t, prim, uv per sweep ray."""
    L, n = static.sensor.num_beams, len(static.dirs_w)
    t, prim, uv = np.full(n, np.inf), np.full(n, -1), np.zeros((n, 2))
    caster = make_raycaster("embree")
    caster.add_mesh("body", verts[0], faces, dynamic=True)
    for b, cols in enumerate(block_cols):
        idx = (cols[:, None] * L + np.arange(L)).ravel()
        caster.set_vertices("body", verts[b])
        h = caster.cast(static.origins_w[idx], static.dirs_w[idx], t_max=static.sensor.return_model.max_range_m * 1.5)
        t[idx], prim[idx], uv[idx] = h.t, h.prim_id, h.uv
    return t, prim, uv


def near_edge(uv: np.ndarray) -> np.ndarray:
    return np.minimum(np.minimum(uv[:, 0], uv[:, 1]), 1.0 - uv[:, 0] - uv[:, 1]) < EDGE


def compare(static, verts, faces, block_cols) -> int:
    """Assert the angular caster agrees with Embree; returns the number of Embree hits."""
    n = len(static.dirs_w)
    et, ep, euv = embree_reference(static, verts, faces, block_cols)
    bh = cast_body(static, verts, faces, block_map(static.sensor.columns, block_cols),
                   t_max=static.sensor.return_model.max_range_m * 1.5)
    assert np.all(np.diff(bh.ray) > 0)  # one hit per ray, sorted
    at, ap, auv = np.full(n, np.inf), np.full(n, -1), np.zeros((n, 2))
    at[bh.ray], ap[bh.ray], auv[bh.ray] = bh.t, bh.prim_id, bh.uv
    e_hit, a_hit = ep >= 0, ap >= 0
    n_hits = int(e_hit.sum())
    allowed = max(2, int(0.005 * n_hits))
    only_e, only_a = e_hit & ~a_hit, a_hit & ~e_hit
    assert only_e.sum() + only_a.sum() <= allowed
    assert near_edge(euv[only_e]).all() and near_edge(auv[only_a]).all()  # silhouette grazes only
    both = e_hit & a_hit
    other = both & (ep != ap)
    assert other.sum() <= allowed and near_edge(euv[other]).all()  # shared edges only
    same = both & (ep == ap)
    assert np.abs(at[same] - et[same]).max() <= 1e-4
    # barycentric (u, v) as points on the triangle posed in the ray's block: within 1e-4 m
    # (Embree's float32 uv of a 1 mm triangle is only good to ~1e-3); normals: unit cross(v1-v0, v2-v0)
    k = np.nonzero(same[bh.ray])[0]
    v = verts[bh.block[k][:, None], faces[bh.prim_id[k]]]

    def point(uv):
        return (1 - uv[:, :1] - uv[:, 1:]) * v[:, 0] + uv[:, :1] * v[:, 1] + uv[:, 1:] * v[:, 2]

    assert np.abs(point(bh.uv[k]) - point(euv[bh.ray[k]])).max() <= 1e-4
    hit_point = static.origins_w[bh.ray[k]] + bh.t[k, None] * static.dirs_w[bh.ray[k]]
    assert np.abs(point(bh.uv[k]) - hit_point).max() <= 1e-9
    nrm = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
    assert np.allclose(bh.normal[k], nrm / np.linalg.norm(nrm, axis=1, keepdims=True), atol=1e-9)
    return n_hits


def blocks_of(static, verts, block_columns: int):
    cols = angular_window(static, verts, 0.3)
    blocks = np.unique(cols // block_columns)
    return [cols[(cols // block_columns) == b] for b in blocks]


@pytest.mark.parametrize("name", SENSORS + ["ccw"])
def test_ray_grid_is_the_sweep_azimuth(name):
    sensor = with_overrides(load_sensor("hdl-64e"), direction="ccw") if name == "ccw" else load_sensor(name)
    rays = sweep_rays(sensor)
    k, step = ray_grid(sensor)
    grid = k[rays.laser] + step * rays.column
    assert np.abs(np.angle(np.exp(1j * (grid - rays.azimuth_rad)))).max() < 1e-9


@pytest.mark.parametrize("distance_m", [5.0, 12.0, 28.0])
@pytest.mark.parametrize("name", SENSORS)
def test_matches_embree(statics, body_zup, name, distance_m):
    static = statics(name)
    still = place(static, body_zup, distance_m, 25.0, 1, np.zeros(3))
    block_cols = blocks_of(static, still, 8)
    # a fast rolling-shutter body: 4 mm per block sideways and 1 mm up (~8 m/s at 2048 x 10)
    verts = place(static, body_zup, distance_m, 25.0, len(block_cols), [0.0, 0.004, 0.001])
    n_hits = compare(static, verts, body_zup[1], block_cols)
    assert n_hits >= {5.0: 40, 12.0: 8, 28.0: 2}[distance_m]


@pytest.mark.parametrize("distance_m", [0.45, 1.0, 2.5])
def test_matches_embree_beside_beam_origins_off_the_axis(body_zup, distance_m):
    # an Ouster's beam origins lie 15.8 mm off the axis: a body this near is where the parallax
    # pad of the boxes (n / r of up to a few percent, some triangles nearer than 4 n) is tested
    static = cast_static(load_sensor("os1-128").noiseless(), load_scene("open-field"), mount=(0.3, -0.2, 1.1, 0.02, 0.05, 0.4))
    block_cols = blocks_of(static, place(static, body_zup, distance_m, 25.0, 1, np.zeros(3)), 8)
    verts = place(static, body_zup, distance_m, 25.0, len(block_cols), [0.0, 0.004, 0.001])
    assert compare(static, verts, body_zup[1], block_cols) >= 500
    ray_key = np.repeat(block_map(static.sensor.columns, block_cols), static.sensor.num_beams)
    args = (static.grid, static.world_from_sensor, static.origins_w, static.dirs_w, verts, body_zup[1], ray_key)
    reference, compiled = cast_angular(*args), cast_angular_compiled(*args)  # its own boxes: the same hits
    for name in ("ray", "t", "prim_id", "uv", "normal", "block"):
        assert np.array_equal(getattr(reference, name), getattr(compiled, name)), name


def test_body_behind_the_sensor_across_azimuth_pi(statics, body_zup):
    static = statics("os1-128")  # a wide field of view: the sensor is pitched, so behind it the beams tilt up
    T = static.world_from_sensor
    verts = place(static, body_zup, 8.0, 180.0, 1, np.zeros(3))
    q = (verts[0] - T[:3, 3]) @ T[:3, :3]
    az = np.arctan2(q[:, 1], q[:, 0])
    assert az.max() > 3.0 and az.min() < -3.0  # straddles +-pi
    block_cols = blocks_of(static, verts, 8)
    verts = place(static, body_zup, 8.0, 180.0, len(block_cols), [0.002, 0.002, 0.0])
    n_hits = compare(static, verts, body_zup[1], block_cols)
    assert n_hits > 100


def test_sweep_angular_equals_embree_path():
    """simulate_sweep gives the same person points with either body path (thin rays: the BVH path measures no beams)."""
    from simlidar.simulate.people import standing_person

    scene = load_scene("open-field")
    static = cast_static(with_overrides(load_sensor("os1-128").noiseless(), beam={"model": "thin"}), scene)
    bodies = [standing_person(scene, 9.0, azimuth_deg=10.0), standing_person(scene, 14.0, azimuth_deg=-20.0)]
    out = {c: simulate_sweep(static, bodies, 0.3, np.random.default_rng(0), block_columns=4, body_caster=c)
           for c in ("angular", "embree")}
    a, e = out["angular"], out["embree"]
    assert len(a) == len(e) and (a["instance"] > 0).sum() > 50
    for key in ("column", "laser", "instance", "label"):
        assert np.array_equal(a[key], e[key])
    assert np.abs(a["range"] - e["range"]).max() <= 1e-4
