"""Each backend against closed-form geometry: planes and a tessellated sphere, noise off."""

import numpy as np
import pytest
import trimesh

from simlidar.raycast import available_backends, make_raycaster

BACKENDS = available_backends()


def quad(centre, normal, half=50.0):
    """Two triangles spanning a square of side 2*half in the plane (centre, normal), wound so
    cross(v1-v0, v2-v0) points along ``normal``."""
    n = np.asarray(normal, float) / np.linalg.norm(normal)
    a = np.cross(n, [1.0, 0, 0] if abs(n[0]) < 0.9 else [0, 1.0, 0])
    a /= np.linalg.norm(a)
    b = np.cross(n, a)
    c = np.asarray(centre, float)
    v = np.array([c - half * a - half * b, c + half * a - half * b, c + half * a + half * b, c - half * a + half * b])
    return v, np.array([[0, 1, 2], [0, 2, 3]])


def unit(x):
    return x / np.linalg.norm(x, axis=-1, keepdims=True)


@pytest.mark.parametrize("backend", BACKENDS)
def test_tilted_plane_gives_the_analytic_range_ray_by_ray(backend):
    rng = np.random.default_rng(0)
    p0, n = np.array([12.0, -3.0, -1.5]), unit(np.array([-1.0, 0.3, 0.4]))
    caster = make_raycaster(backend)
    caster.add_mesh("wall", *quad(p0, n))
    origin = np.array([0.5, 0.2, 1.8])
    d = unit(np.column_stack([np.ones(4000), rng.uniform(-0.5, 0.5, 4000), rng.uniform(-0.3, 0.3, 4000)]))
    hits = caster.cast(origin, d)
    t_true = (n @ (p0 - origin)) / (d @ n)
    assert hits.hit.all()
    np.testing.assert_allclose(hits.t, t_true, rtol=2e-6, atol=1e-5)
    np.testing.assert_allclose(hits.normal, np.broadcast_to(n, d.shape), atol=1e-6)
    assert hits.t.dtype == np.float32 and hits.geom_id.dtype == np.int32 and hits.prim_id.dtype == np.int32
    # the barycentric coordinates rebuild the hit point: p = (1-u-v) v0 + u v1 + v v2
    v, f = quad(p0, n)
    tri = v[f[hits.prim_id]]
    u_, v_ = hits.uv[:, :1], hits.uv[:, 1:]
    p = (1 - u_ - v_) * tri[:, 0] + u_ * tri[:, 1] + v_ * tri[:, 2]
    np.testing.assert_allclose(p, origin + hits.t[:, None] * d, atol=1e-4)


@pytest.mark.parametrize("backend", BACKENDS)
def test_icosphere_hits_the_analytic_sphere_within_tessellation_error(backend):
    radius, centre = 1.5, np.array([15.0, 2.0, 1.0])
    sphere = trimesh.creation.icosphere(subdivisions=4, radius=radius)
    vertices = sphere.vertices + centre
    # the faces lie inside the sphere: the deepest one is at the smallest centre-to-plane distance
    inner = np.min(np.abs(np.einsum("ij,ij->i", sphere.face_normals, sphere.vertices[sphere.faces[:, 0]])))
    caster = make_raycaster(backend)
    caster.add_mesh("ball", vertices, sphere.faces)
    rng = np.random.default_rng(1)
    origin = np.zeros(3)
    aim = centre + rng.uniform(-0.6, 0.6, (3000, 3)) * radius  # impact parameter < 0.6 * sqrt(3) R
    d = unit(aim - origin)
    oc = centre - origin
    b = d @ oc
    disc = b**2 - (oc @ oc - radius**2)
    keep = disc > (0.05 * radius) ** 2  # well inside the silhouette
    t_sphere = b[keep] - np.sqrt(disc[keep])
    hits = caster.cast(origin, d[keep])
    assert hits.hit.all()
    cos_incidence = np.sqrt(disc[keep]) / radius
    slack = (radius - inner) / cos_incidence
    assert np.all(hits.t >= t_sphere - 1e-5)
    assert np.all(hits.t <= t_sphere + slack + 1e-5)
    r_hit = np.linalg.norm(origin + hits.t[:, None] * d[keep] - centre, axis=1)
    assert np.all((r_hit >= inner - 1e-5) & (r_hit <= radius + 1e-5))


@pytest.mark.parametrize("backend", BACKENDS)
def test_misses_are_inf_and_minus_one(backend):
    caster = make_raycaster(backend)
    caster.add_mesh("floor", *quad([0, 0, -2.0], [0, 0, 1.0]))
    d = unit(np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.2], [0.3, -0.2, -1.0]]))
    hits = caster.cast(np.zeros(3), d)
    assert hits.hit.tolist() == [False, False, True]
    assert np.all(np.isinf(hits.t[:2])) and hits.geom_id[:2].tolist() == [-1, -1]
    assert hits.prim_id[:2].tolist() == [-1, -1]
    assert not hits.uv[:2].any() and not hits.normal[:2].any()
    empty = make_raycaster(backend).cast(np.zeros(3), d)
    assert np.all(np.isinf(empty.t)) and np.all(empty.geom_id == -1)


@pytest.mark.parametrize("backend", BACKENDS)
def test_t_min_and_t_max_bound_the_hit(backend):
    caster = make_raycaster(backend)
    near = caster.add_mesh("near", *quad([5.0, 0, 0], [-1.0, 0, 0]))
    far = caster.add_mesh("far", *quad([9.0, 0, 0], [-1.0, 0, 0]), dynamic=True)
    d = unit(np.array([[1.0, 0.1, 0.05], [1.0, -0.2, 0.1]]))
    t_near, t_far = 5.0 / d[:, 0], 9.0 / d[:, 0]
    first = caster.cast(np.zeros(3), d)
    assert first.geom_id.tolist() == [near, near]
    np.testing.assert_allclose(first.t, t_near, rtol=2e-6)
    beyond = caster.cast(np.zeros(3), d, t_min=float(t_near.max()) + 0.01)
    assert beyond.geom_id.tolist() == [far, far]
    np.testing.assert_allclose(beyond.t, t_far, rtol=2e-6)
    short = caster.cast(np.zeros(3), d, t_max=4.0)
    assert not short.hit.any()


@pytest.mark.parametrize("backend", BACKENDS)
def test_set_vertices_moves_dynamic_and_static_meshes(backend):
    caster = make_raycaster(backend)
    v, f = quad([10.0, 0, 0], [-1.0, 0, 0], half=2.0)
    assert caster.add_mesh("static", *quad([30.0, 0, 0], [-1.0, 0, 0])) == 0
    assert caster.add_mesh("body", v, f, dynamic=True) == 1
    d = np.array([[1.0, 0, 0]], np.float32)
    assert caster.cast(np.zeros(3, np.float32), d).t[0] == pytest.approx(10.0, abs=1e-5)
    caster.set_vertices("body", v + [2.5, 0, 0])
    assert caster.cast(np.zeros(3), d).t[0] == pytest.approx(12.5, abs=1e-5)
    caster.set_vertices("body", v + [0, 10.0, 0])  # moved out of the ray's way
    hits = caster.cast(np.zeros(3), d)
    assert hits.geom_id[0] == 0 and hits.t[0] == pytest.approx(30.0, abs=1e-5)
    caster.set_vertices("static", quad([20.0, 0, 0], [-1.0, 0, 0])[0])
    assert caster.cast(np.zeros(3), d).t[0] == pytest.approx(20.0, abs=1e-5)
