"""The ray-triangle intersection of the compiled casters (Moller-Trumbore in float64).

One formula, written once for numba and inlined into each kernel: the angular caster
(``simlidar.raycast.compiled``) and the any-ray clustered caster (``simlidar.raycast.clustered``)
call it, so they compute every (ray, triangle) pair with the same operations in the same order
and give the same bits. The numpy reference (``angular._moller_trumbore``) is the same formula
term for term on arrays; ``exact.finish_hits`` is its distance-only variant for a triangle a
backend already chose (no rejection tests).
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True, inline="always")
def intersect(ox, oy, oz, dx, dy, dz, p0x, p0y, p0z, p1x, p1y, p1z, p2x, p2y, p2z, t_max):  # pragma: no cover
    """(t, u, v) of the ray o + t d with the triangle (p0, p1, p2), metres; t = -1.0 for no hit
    (parallel, outside the triangle, behind the origin or beyond ``t_max``). NaN is rejected."""
    e1x, e1y, e1z = p1x - p0x, p1y - p0y, p1z - p0z
    e2x, e2y, e2z = p2x - p0x, p2y - p0y, p2z - p0z
    px = dy * e2z - dz * e2y
    py = dz * e2x - dx * e2z
    pz = dx * e2y - dy * e2x
    det = e1x * px + e1y * py + e1z * pz
    if not abs(det) > 1e-300:
        return -1.0, 0.0, 0.0
    inv = 1.0 / det
    tx, ty, tz = ox - p0x, oy - p0y, oz - p0z
    u = (tx * px + ty * py + tz * pz) * inv
    if not u >= 0.0:  # written so that NaN is rejected, as numpy's (u >= 0) does
        return -1.0, 0.0, 0.0
    qx = ty * e1z - tz * e1y
    qy = tz * e1x - tx * e1z
    qz = tx * e1y - ty * e1x
    v = (dx * qx + dy * qy + dz * qz) * inv
    if not (v >= 0.0 and u + v <= 1.0):
        return -1.0, 0.0, 0.0
    t = (e2x * qx + e2y * qy + e2z * qz) * inv
    if not (t >= 0.0 and t <= t_max):
        return -1.0, 0.0, 0.0
    return t, u, v


@njit(cache=True, nogil=True, inline="always")
def unit_normal(p0x, p0y, p0z, p1x, p1y, p1z, p2x, p2y, p2z):  # pragma: no cover
    """Unit cross(p1 - p0, p2 - p0), in numpy's order of operations (``angular.hits_from_nearest``)."""
    e1x, e1y, e1z = p1x - p0x, p1y - p0y, p1z - p0z
    e2x, e2y, e2z = p2x - p0x, p2y - p0y, p2z - p0z
    nx = e1y * e2z - e1z * e2y
    ny = e1z * e2x - e1x * e2z
    nz = e1x * e2y - e1y * e2x
    norm = np.sqrt(nx * nx + ny * ny + nz * nz)
    return nx / norm, ny / norm, nz / norm


@njit(cache=True, nogil=True, inline="always")
def corner(pts, base, nv, f, interp, a):  # pragma: no cover
    """Vertex ``f`` of a posed mesh whose key poses are stacked in ``pts`` ((K * nv, 3), metres):
    key ``base // nv``'s position, or with ``interp`` its interpolation toward the next key,
    x + a (x_next - x) (the order every caster uses)."""
    i = base + f
    if interp:
        j = i + nv
        return (pts[i, 0] + a * (pts[j, 0] - pts[i, 0]), pts[i, 1] + a * (pts[j, 1] - pts[i, 1]),
                pts[i, 2] + a * (pts[j, 2] - pts[i, 2]))  # fmt: skip
    return pts[i, 0], pts[i, 1], pts[i, 2]


@njit(cache=True, nogil=True)
def posed_normals(ray, tri, block, interp, alpha, pts, faces, nv):  # pragma: no cover
    """(H,3) unit cross(v1 - v0, v2 - v0) of each hit's posed triangle ``tri[h]``: key ``block[h]``
    of the stacked poses ``pts``, interpolated by ``alpha[ray[h]]`` when ``interp``; the corners,
    cross product and norm in numpy's order (``angular.hits_from_nearest``), so bit-identical."""
    out = np.empty((ray.shape[0], 3))
    for h in range(ray.shape[0]):
        base = block[h] * nv
        a = alpha[ray[h]] if interp else 0.0
        p0x, p0y, p0z = corner(pts, base, nv, faces[tri[h], 0], interp, a)
        p1x, p1y, p1z = corner(pts, base, nv, faces[tri[h], 1], interp, a)
        p2x, p2y, p2z = corner(pts, base, nv, faces[tri[h], 2], interp, a)
        out[h, 0], out[h, 1], out[h, 2] = unit_normal(p0x, p0y, p0z, p1x, p1y, p1z, p2x, p2y, p2z)
    return out
