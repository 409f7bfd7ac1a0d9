"""Embree, Mitsuba and Open3D give the same hits: geometry and triangle ids, distances within 1e-4 m."""

import numpy as np
import pytest
import trimesh

from simlidar.raycast import available_backends, make_raycaster
from simlidar.raycast.agreement import cast_with, compare_hits

pytestmark = pytest.mark.skipif("embree" not in available_backends(), reason="needs embreex")
OTHERS = [b for b in ("mitsuba", "open3d") if b in available_backends()]


def ground_boxes_body():
    """Ground 60 x 60 m (a 30 x 30 grid), three boxes, and an ellipsoid 'body' ~20 m away."""
    ground = trimesh.creation.box((60.0, 60.0, 0.2), trimesh.transformations.translation_matrix([0, 0, -0.1]))
    ground = ground.subdivide().subdivide().subdivide()
    boxes = [trimesh.creation.box((2.0, 3.0, 2.5), trimesh.transformations.translation_matrix(p))
             for p in ([8.0, 6.0, 1.25], [-10.0, 3.0, 1.25], [5.0, -12.0, 1.25])]
    body = trimesh.creation.icosphere(subdivisions=4)
    body_v = body.vertices * [0.25, 0.2, 0.9] + [20.0, 0.0, 0.95]
    meshes = [("ground", ground.vertices, ground.faces)]
    meshes += [(f"box{i}", b.vertices, b.faces) for i, b in enumerate(boxes)]
    meshes.append(("body", body_v, body.faces))
    return meshes


def sweep(n_beams=32, n_cols=720, origin=(0.0, 0.0, 1.8)):
    el = np.radians(np.linspace(-25.0, 10.0, n_beams)) + 1e-4
    az = np.radians(np.arange(n_cols) * 360.0 / n_cols + 0.0123)
    el, az = np.meshgrid(el, az, indexing="ij")
    d = np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)], -1).reshape(-1, 3)
    return np.array(origin), d


@pytest.mark.parametrize("other", OTHERS)
def test_static_scene_agrees(other):
    origin, d = sweep()
    meshes = ground_boxes_body()
    report = compare_hits(cast_with("embree", meshes, origin, d), cast_with(other, meshes, origin, d))
    assert report.hits > 0.5 * report.rays
    assert report.ok(1e-4), report


@pytest.mark.parametrize("other", OTHERS)
def test_dynamic_mesh_after_set_vertices_agrees(other):
    origin, _ = sweep()
    meshes = ground_boxes_body()
    body_v = meshes[-1][1]
    rng = np.random.default_rng(3)
    aim = np.array([21.5, 1.0, 0.9]) + rng.uniform([-0.4, -0.4, -1.0], [0.4, 0.4, 1.0], (5000, 3))
    d = (aim - origin) / np.linalg.norm(aim - origin, axis=1, keepdims=True)
    hits = {}
    for backend in ("embree", other):
        caster = make_raycaster(backend)
        ids = [caster.add_mesh(name, v, f, dynamic=name == "body") for name, v, f in meshes]
        assert ids == list(range(len(meshes)))
        bent = body_v + [1.5, 1.0, 0.0] + 0.05 * np.sin(3 * body_v[:, 2:3])
        caster.set_vertices("body", bent)
        hits[backend] = caster.cast(origin, d)
    report = compare_hits(hits["embree"], hits[other])
    assert (hits["embree"].geom_id == len(meshes) - 1).sum() > 1000  # the moved body is hit
    assert report.ok(1e-4), report


@pytest.mark.parametrize("other", OTHERS)
def test_same_triangle_same_bytes(other):
    """Every backend's hit is finished exactly in float64 (simlidar.raycast.exact): where two
    backends choose the same triangle, distance, barycentrics and normal are the same bytes."""
    origin, d = sweep()
    meshes = ground_boxes_body()
    a, b = cast_with("embree", meshes, origin, d), cast_with(other, meshes, origin, d)
    same = (a.geom_id == b.geom_id) & (a.prim_id == b.prim_id) & (a.geom_id >= 0)
    assert same.sum() > 0.99 * (a.geom_id >= 0).sum()
    assert np.array_equal(a.t[same], b.t[same])
    assert np.array_equal(a.uv[same], b.uv[same]) and np.array_equal(a.normal[same], b.normal[same])


def test_distances_are_exact_to_float32():
    """Rays from float64 origins onto a flat ground z = 0: the stored float32 distance is the
    float64 one (-o_z / d_z) rounded, not a float32 traversal's (within half a float32 unit in the
    last place, where float32 arithmetic errs by several)."""
    ground = trimesh.creation.box((200.0, 200.0, 0.2), trimesh.transformations.translation_matrix([0, 0, -0.1]))
    rng = np.random.default_rng(0)
    origins = np.column_stack([rng.uniform(-5, 5, 4000), rng.uniform(-5, 5, 4000), rng.uniform(1.0, 2.5, 4000)])
    az, el = rng.uniform(0, 2 * np.pi, 4000), np.radians(rng.uniform(-40, -2, 4000))
    d = np.column_stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
    exact = -origins[:, 2] / d[:, 2]
    for backend in available_backends():
        hits = cast_with(backend, [("ground", ground.vertices, ground.faces)], origins, d)
        assert (hits.geom_id == 0).all()
        err = np.abs(hits.t.astype(np.float64) - exact) / np.spacing(hits.t)
        assert err.max() <= 0.5 + 1e-6, (backend, err.max())
