"""Exact hits: the float64 intersection of each ray with the triangle its backend found.

Every backend traverses in float32 with its own arithmetic (embreex's Embree, the Embree inside
Mitsuba, Open3D's build), so their distances differ in the last bits (Open3D by a few float32
units in the last place, Mitsuba by up to ~40 at 30 m). The caster (``layered.LayeredCaster``)
keeps from the backend only *which* triangle each ray hits and recomputes the distance and the
barycentrics here, in float64 from the caller's rays and the mesh's float32 vertices
(Moller-Trumbore, the body casters' formula): two backends that find the same triangle give the
same bytes, and a distance is exact to float64 before it is stored as float32.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def merge_layer(best, geom, prim, t, local, p, geom_ids):  # pragma: no cover (compiled)
    """Keep, per ray, one layer's hit where it is nearer than the best so far (in place):
    ``local`` the layer's mesh index (-1: miss), ``geom_ids`` its meshes' geometry ids."""
    for i in range(best.shape[0]):
        if local[i] >= 0 and t[i] < best[i]:
            best[i] = t[i]
            geom[i] = geom_ids[local[i]]
            prim[i] = p[i]


def finish_hits(origins: np.ndarray, directions: np.ndarray, vertices: np.ndarray, faces: np.ndarray,
                normals: np.ndarray, face_offset: np.ndarray, geom: np.ndarray, prim: np.ndarray,
                t_backend: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t (N,) float32, uv (N,2) float32, normal (N,3) float32) of N rays whose hit triangle is
    (``geom``, ``prim``) (geom -1: a miss: inf, zeros): t and (u, v) exactly in float64 from
    origins (N,3) or (3,) and unit directions (N,3) (any float dtype, used in float64) and the
    float32 ``vertices`` (V,3) of every mesh, ``faces`` (F,3) indexed by ``face_offset[geom] +
    prim`` as ``normals`` (F,3) (the unit face normals). p = (1-u-v) v0 + u v1 + v v2 = origin +
    t direction: the plane's point, also where a float32 backend's hit falls a hair outside an
    edge in float64. A triangle degenerate in float64 keeps the backend's ``t_backend``."""
    d = np.asarray(directions, dtype=np.float64)
    o = np.broadcast_to(np.asarray(origins, dtype=np.float64), d.shape)
    return _finish(o, d, vertices, np.ascontiguousarray(faces, dtype=np.int64), normals,
                   np.ascontiguousarray(face_offset, dtype=np.int64), geom, prim, t_backend)


@njit(cache=True, nogil=True)
def _finish(o, d, verts, faces, normals, face_offset, geom, prim, t_backend):  # pragma: no cover (compiled)
    n = geom.shape[0]
    t_out = np.full(n, np.inf, dtype=np.float32)
    uv = np.zeros((n, 2), dtype=np.float32)
    nrm = np.zeros((n, 3), dtype=np.float32)
    for r in range(n):
        if geom[r] < 0:
            continue
        f = face_offset[geom[r]] + prim[r]
        a, b, c = faces[f, 0], faces[f, 1], faces[f, 2]
        p0x, p0y, p0z = np.float64(verts[a, 0]), np.float64(verts[a, 1]), np.float64(verts[a, 2])
        e1x, e1y, e1z = verts[b, 0] - p0x, verts[b, 1] - p0y, verts[b, 2] - p0z
        e2x, e2y, e2z = verts[c, 0] - p0x, verts[c, 1] - p0y, verts[c, 2] - p0z
        dx, dy, dz = d[r, 0], d[r, 1], d[r, 2]
        px = dy * e2z - dz * e2y
        py = dz * e2x - dx * e2z
        pz = dx * e2y - dy * e2x
        det = e1x * px + e1y * py + e1z * pz
        nrm[r, 0], nrm[r, 1], nrm[r, 2] = normals[f, 0], normals[f, 1], normals[f, 2]
        if det == 0.0:  # degenerate in float64 (a backend hardly reports it): no plane to intersect
            t_out[r] = t_backend[r]
            continue
        inv = 1.0 / det
        tx, ty, tz = o[r, 0] - p0x, o[r, 1] - p0y, o[r, 2] - p0z
        qx = ty * e1z - tz * e1y
        qy = tz * e1x - tx * e1z
        qz = tx * e1y - ty * e1x
        t_out[r] = np.float32((e2x * qx + e2y * qy + e2z * qz) * inv)
        uv[r, 0] = np.float32((tx * px + ty * py + tz * pz) * inv)
        uv[r, 1] = np.float32((dx * qx + dy * qy + dz * qz) * inv)
    return t_out, uv, nrm
