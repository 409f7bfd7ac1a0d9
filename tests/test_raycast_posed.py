"""The posed-mesh caster interface: the angular and the BVH implementations give the same hits
(same rays, triangle ids away from shared edges, distances within 1e-4 m, same pose) for one
body in many poses, each over its own rays, cast in one call; ``posed_caster_for`` picks."""

from __future__ import annotations

import numpy as np
import pytest

from simlidar.raycast import (AngularPosedCaster, BVHPosedCaster, PosedMesh, available_backends,
                              posed_caster_for)
from simlidar.scene import load_scene
from simlidar.sensor import load_sensor
from simlidar.simulate.plan import angular_window
from simlidar.simulate.scene_scan import cast_static

pytestmark = pytest.mark.skipif("embree" not in available_backends(), reason="needs embreex")

EDGE = 1e-3  # barycentric distance to an edge below which either neighbour (or a miss) is right


@pytest.fixture(scope="module")
def scan_and_body(body_zup):
    """A pitched os1-64 scan of the open field and the open body (z-up) 6 m in front of it."""
    v, faces = body_zup
    static = cast_static(load_sensor("os1-64").noiseless(), load_scene("open-field"),
                         mount=(0.0, 0.0, 1.8, 0.01, np.radians(4.0), 0.3))
    T = static.world_from_sensor
    d = T[:3, :3] @ [1.0, 0.0, 0.0]
    d[2] = 0.0
    v = v + [T[0, 3], T[1, 3], 0.0] + 6.0 * d / np.linalg.norm(d)
    return static, v, faces


def _window_rays(static, verts, block_cols: int):
    """The body's angular window split into blocks of ``block_cols`` columns: each block's rays."""
    L = static.sensor.num_beams
    cols = angular_window(static, verts[None], 0.3)
    assert len(cols) > 10
    return [(c[:, None] * L + np.arange(L)).ravel() for c in np.array_split(cols, max(1, len(cols) // block_cols))]


def _column_poses(static, v, faces, interpolated: bool) -> PosedMesh:
    """The body posed per column of its window: interpolated between three key poses, or one
    explicit pose per column stepping 4 mm."""
    blocks = _window_rays(static, v, 1)
    if interpolated:
        keys = np.stack([v, v + [0.05, 0.02, 0.0], v + [0.1, 0.03, 0.01]])
        pos = np.linspace(0.0, 2.0, len(blocks))
        key = np.minimum(np.floor(pos).astype(np.int64), 1)
        return PosedMesh(faces, keys, blocks, key, pos - key)
    return PosedMesh.of_poses(faces, [(v + [0.004 * i, 0.0, 0.001 * i], r) for i, r in enumerate(blocks)])


def _compare(a, b, n_rays: int):
    """Both PosedHits agree: rays, pose, triangle ids away from shared edges, t within 1e-4 m."""
    def table(h):
        t, prim, uv, pose = np.full(n_rays, np.inf), np.full(n_rays, -1), np.zeros((n_rays, 2)), np.full(n_rays, -1)
        t[h.ray], prim[h.ray], uv[h.ray], pose[h.ray] = h.t, h.prim_id, h.uv, h.pose
        return t, prim, uv, pose

    def near_edge(uv):
        return np.minimum(np.minimum(uv[:, 0], uv[:, 1]), 1.0 - uv[:, 0] - uv[:, 1]) < EDGE

    assert np.all(np.diff(a.ray) > 0) and np.all(np.diff(b.ray) > 0)  # one hit per ray, sorted
    at, ap, auv, apose = table(a)
    bt, bp, buv, bpose = table(b)
    a_hit, b_hit = ap >= 0, bp >= 0
    allowed = max(2, int(0.005 * b_hit.sum()))
    only_a, only_b = a_hit & ~b_hit, b_hit & ~a_hit
    assert only_a.sum() + only_b.sum() <= allowed
    assert near_edge(auv[only_a]).all() and near_edge(buv[only_b]).all()  # silhouette grazes only
    both = a_hit & b_hit
    assert np.array_equal(apose[both], bpose[both])
    other = both & (ap != bp)
    assert other.sum() <= allowed and near_edge(buv[other]).all()  # shared edges only
    same = both & (ap == bp)
    assert np.abs(at[same] - bt[same]).max() <= 1e-4
    return int(b_hit.sum())


@pytest.mark.parametrize("backend", [b for b in ("embree", "mitsuba") if b in available_backends()])
def test_angular_and_bvh_casters_agree_on_explicit_poses(scan_and_body, backend):
    """Many explicit poses (the body stepping 3 mm per block), each over its own block of rays."""
    static, v, faces = scan_and_body
    blocks = _window_rays(static, v, 4)
    poses = [(v + [0.003 * i, -0.002 * i, 0.0], rays) for i, rays in enumerate(blocks)]
    mesh = PosedMesh.of_poses(faces, poses)
    t_max = static.sensor.return_model.max_range_m * 1.5
    angular = AngularPosedCaster(static.grid, static.world_from_sensor)
    a = angular.cast_posed(mesh, static.origins_w, static.dirs_w, t_max=t_max)
    b = BVHPosedCaster(backend).cast_posed(mesh, static.origins_w, static.dirs_w, t_max=t_max)
    assert len(mesh.pose_rays) > 3 and _compare(a, b, len(static.dirs_w)) > 100
    assert len(np.unique(b.pose)) > 3  # the hits really come from several poses
    n = a.normal.astype(np.float64)
    assert np.allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-5)


def test_angular_and_bvh_casters_agree_on_interpolated_poses(scan_and_body):
    """Poses interpolated between key poses (the rolling-shutter form simulate_sweep uses)."""
    static, v, faces = scan_and_body
    blocks = _window_rays(static, v, 2)
    keys = np.stack([v, v + [0.01, 0.0, 0.0], v + [0.02, 0.01, 0.0]])
    pos = np.linspace(0.0, 2.0, len(blocks))
    key = np.minimum(np.floor(pos).astype(np.int64), 1)
    mesh = PosedMesh(faces, keys, blocks, key, pos - key)
    a = AngularPosedCaster(static.grid, static.world_from_sensor).cast_posed(mesh, static.origins_w, static.dirs_w)
    b = BVHPosedCaster("embree").cast_posed(mesh, static.origins_w, static.dirs_w)
    assert _compare(a, b, len(static.dirs_w)) > 100


def test_factory_picks_the_angular_caster_for_a_fixed_rotating_grid_else_the_clustered_one(scan_and_body):
    from dataclasses import replace

    static = scan_and_body[0]
    assert isinstance(posed_caster_for(static), AngularPosedCaster)
    from simlidar.raycast.clustered import ClusteredPosedCaster

    assert isinstance(posed_caster_for(replace(static, angular_grid=False)), ClusteredPosedCaster)
    assert isinstance(posed_caster_for(replace(static, platform=object())), ClusteredPosedCaster)  # moving
    assert posed_caster_for(static, "embree").name == "embree"
    mine = BVHPosedCaster("embree")
    assert posed_caster_for(static, mine) is mine
    assert isinstance(posed_caster_for(static, "clustered"), ClusteredPosedCaster)
    from simlidar.errors import SimlidarError

    with pytest.raises(SimlidarError, match="people_caster: a caster that takes any rays"):
        posed_caster_for(replace(static, platform=object()), "angular")
    with pytest.raises(SimlidarError, match="people_caster: one of auto, angular"):
        posed_caster_for(static, "fastest")


@pytest.mark.parametrize("interpolated", [False, True])
def test_compiled_angular_caster_equals_the_numpy_reference_bit_for_bit(scan_and_body, interpolated):
    """The numba kernel and the numpy reference: the same rays, triangles, poses, and every float
    equal to the last bit (explicit and interpolated poses, a body close enough to need segments)."""
    static, v, faces = scan_and_body
    mesh = _column_poses(static, v, faces, interpolated)
    out = [AngularPosedCaster(static.grid, static.world_from_sensor, compiled=c).cast_posed(
        mesh, static.origins_w, static.dirs_w) for c in (True, False)]
    assert len(out[0]) > 100
    for field in ("ray", "pose", "t", "prim_id", "uv", "normal"):
        assert np.array_equal(getattr(out[0], field), getattr(out[1], field)), field
    # the reused per-ray tables were restored: a second cast gives the same again
    again = AngularPosedCaster(static.grid, static.world_from_sensor).cast_posed(mesh, static.origins_w, static.dirs_w)
    assert np.array_equal(again.t, out[0].t) and np.array_equal(again.ray, out[0].ray)


def test_the_compiled_caster_angles_err_less_than_its_pad():
    """The compiled caster's vertex angles (a series where it converges fast, arctan2 elsewhere)
    stay within the error its boxes add to their pads, against numpy's arctan2."""
    from simlidar.raycast.compiled import _ATAN_ERR_RAD, _atan_ratio

    rng = np.random.default_rng(0)
    x = rng.uniform(-30.0, 30.0, 20000)
    y = np.concatenate([rng.uniform(-0.6, 0.6, 10000) * np.abs(x[:10000]), rng.uniform(-30.0, 30.0, 10000)])
    got = np.array([_atan_ratio(a, b) for a, b in zip(y, x)])
    assert np.abs(got - np.arctan2(y, x)).max() <= _ATAN_ERR_RAD
    assert (np.abs(y) <= 0.5 * x).sum() > 5000  # the series' domain is exercised


@pytest.mark.parametrize("interpolated", [False, True])
def test_clustered_caster_equals_the_angular_caster_bit_for_bit(scan_and_body, interpolated):
    """On the rays the angular caster takes (a rotating grid from a fixed pose), the any-ray
    clustered caster finds the same nearest hits: every field equal to the last bit."""
    from simlidar.raycast.clustered import ClusteredPosedCaster

    static, v, faces = scan_and_body
    mesh = _column_poses(static, v, faces, interpolated)
    a = AngularPosedCaster(static.grid, static.world_from_sensor).cast_posed(mesh, static.origins_w, static.dirs_w)
    c = ClusteredPosedCaster().cast_posed(mesh, static.origins_w, static.dirs_w)
    assert len(a) > 100
    for field in ("ray", "pose", "t", "prim_id", "uv", "normal"):
        assert np.array_equal(getattr(a, field), getattr(c, field)), field


def test_clustered_caster_agrees_with_the_bvh_caster_on_any_rays(body_zup):
    """Rays the angular caster cannot take — every origin different (a sensor moving 1 m during
    the sweep) and random directions toward the body — in many interpolated poses: the same hits
    as Embree's BVH rebuilt per pose (triangles away from shared edges, t within 1e-4 m)."""
    from simlidar.raycast.clustered import ClusteredPosedCaster

    v, faces = body_zup
    v = v + [8.0, 1.0, 0.0]
    rng = np.random.default_rng(5)
    n = 6000
    origins = np.stack([np.linspace(0.0, 1.0, n), np.zeros(n), np.full(n, 1.7)], axis=1)
    target = v[rng.integers(len(v), size=n)] + rng.normal(0.0, 0.05, (n, 3))
    dirs = target - origins
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    keys = np.stack([v, v + [0.03, 0.01, 0.0], v + [0.06, 0.03, 0.01]])
    blocks = np.array_split(np.arange(n), 40)
    pos = np.linspace(0.0, 2.0, len(blocks))
    key = np.minimum(np.floor(pos).astype(np.int64), 1)
    mesh = PosedMesh(faces, keys, blocks, key, pos - key)
    c = ClusteredPosedCaster().cast_posed(mesh, origins, dirs, t_max=50.0)
    b = BVHPosedCaster("embree").cast_posed(mesh, origins, dirs, t_max=50.0)
    assert _compare(c, b, n) > 0.5 * n
    assert len(np.unique(c.pose)) == len(blocks)
