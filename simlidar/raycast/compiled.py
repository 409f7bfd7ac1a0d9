"""The angular caster compiled: candidate search and exact intersection in one numba kernel.

Same operation and same result, bit for bit, as ``simlidar.raycast.angular.cast_angular`` (the
numpy reference), in two compiled passes per segment of keys: one over the vertices (sensor-frame
azimuth, elevation, horizontal distance, and how far each moves over the segment's keys), one
over the triangles, which computes each triangle's padded angular box as the reference does,
walks the lasers inside its elevation interval and the columns inside its azimuth interval,
intersects each candidate ray with the triangle as posed for that ray (``triangle.intersect``:
Moller-Trumbore in float64, the numpy formulas term for term, so no float changes order) and keeps, per ray, the
nearest hit (ties: the smaller triangle index, as the reference's stable sort does). Nothing of
size (candidates) is materialised. Boxes and segments may differ from the reference's in the
last bit (other float order): that never changes a hit, since every box is padded.

Why numba (measured, ``docs/RAYCAST.md``): at LiDARCap distances most triangles are smaller than
the ray spacing, so the cost is a cheap per-triangle test followed by a ragged loop over a
handful of rays with a scatter into per-ray minima — natural in numba, compiled once per machine
(``cache=True``), and identical in float order to the numpy reference. Dr.Jit traces array
programs (the ragged loop would materialise the candidates, as the numpy reference does); warp
compiles the same C++-like kernel through its own toolchain but runs CPU kernels on one thread
with a per-launch cost — it is the right tool for the batched GPU path, not for this one.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from simlidar.raycast.angular import _EPS_RAD, BodyHits
from simlidar.raycast.scratch import filled, restore
from simlidar.raycast.triangle import corner, intersect, posed_normals

__all__ = ["cast_angular_compiled"]


def cast_angular_compiled(grid, world_from_sensor: np.ndarray, origins: np.ndarray, directions: np.ndarray,
                          verts: np.ndarray, faces: np.ndarray, ray_key: np.ndarray, t_max: float = np.inf,
                          ray_alpha: np.ndarray | None = None, segments: list | None = None) -> BodyHits:
    """``simlidar.raycast.angular.cast_angular`` (same arguments, same ``BodyHits``), compiled.
    ``segments``: ``segment_keys`` of these vertices, when the caller computed them already."""
    verts = np.ascontiguousarray(verts, dtype=np.float64)
    faces = np.ascontiguousarray(faces)  # int32 or int64: the kernels take either as it is
    if faces.dtype.kind not in "iu":
        faces = faces.astype(np.int64)
    ray_key = np.ascontiguousarray(ray_key, dtype=np.int64)
    interp = ray_alpha is not None and verts.shape[0] > 1
    alpha = np.ascontiguousarray(ray_alpha, dtype=np.float64) if interp else np.zeros(1)
    n = len(ray_key)
    # per-ray nearest hit so far, reused across casts; every entry written is restored below
    best_t, best_tri = filled("best_t", n, np.inf, np.float64), filled("best_tri", n, -1, np.int64)
    best_u, best_v = filled("best_u", n, 0.0, np.float64), filled("best_v", n, 0.0, np.float64)
    tables, pads = _grid_tables(grid)
    R = np.ascontiguousarray(world_from_sensor[:3, :3], dtype=np.float64)
    p = np.ascontiguousarray(world_from_sensor[:3, 3], dtype=np.float64)
    rays = (np.ascontiguousarray(origins, dtype=np.float64), np.ascontiguousarray(directions, dtype=np.float64),
            ray_key, interp, alpha, float(t_max))
    touched, n_touched = np.empty(n, dtype=np.int64), np.zeros(1, dtype=np.int64)  # rays hit (first time)
    best = (best_t, best_tri, best_u, best_v, touched, n_touched)
    pts = verts.reshape(-1, 3)
    for table, first, last in segments if segments is not None else segment_keys(verts, R, p, grid.columns, int(interp)):
        _cast_faces(table, faces, first, last, pts, verts.shape[1], *pads, *tables, *rays, *best)
    ray = np.sort(touched[: n_touched[0]])
    tri = best_tri[ray]
    block = ray_key[ray]
    hits = BodyHits(ray=ray, t=best_t[ray], prim_id=tri.astype(np.int32),
                    uv=np.stack([best_u[ray], best_v[ray]], axis=1),
                    normal=posed_normals(ray, tri, block, interp, alpha, pts, faces, verts.shape[1]),
                    block=block.astype(np.int32))
    for a, fill in ((best_t, np.inf), (best_tri, -1), (best_u, 0.0), (best_v, 0.0)):
        restore(a, ray, fill)
    return hits


def segment_keys(verts: np.ndarray, R: np.ndarray, p: np.ndarray, n_columns: int, span: int):
    """The keys split for the candidate search, as ``angular.segments`` splits them: (vertex table
    (``_vertex_table``), first key, last key) per segment — one segment when the body moves less
    than about half a column over the keys (seen from the sensor ``R``, ``p``), else a few.
    With ``span`` = 1 a segment's rays may also see the pose after its last key."""
    n_keys = verts.shape[0]
    n_blocks = n_keys - span
    table = _vertex_table(verts, n_keys // 2, 0, n_keys - 1, R, p)
    reach, closest = float(table[:, 3].max()), float(table[:, 2].min())
    n_seg = int(np.clip(np.ceil(reach / max(closest - reach, 1e-3) / (0.5 * 2.0 * np.pi / n_columns)), 1, n_blocks))
    if n_seg == 1:
        yield table, 0, n_blocks - 1
        return
    for seg in np.array_split(np.arange(n_blocks), n_seg):
        first, last = int(seg[0]), int(seg[-1])
        yield _vertex_table(verts, int(seg[len(seg) // 2]), first, last + span, R, p), first, last


_TABLES: dict[int, tuple] = {}  # id(grid) -> (grid, its kernel tables)


def _grid_tables(grid) -> tuple[tuple, tuple]:
    """The kernel's per-grid arguments (a ``simlidar.sensor.rays.RotatingGrid``), computed once
    per grid: the azimuth closed form, the lasers sorted by elevation with a lookup over them, and
    the box pads."""
    hit = _TABLES.get(id(grid))
    if hit is not None and hit[0] is grid:
        return hit[1]
    order = np.argsort(grid.elevation_rad).astype(np.int64)
    el_sorted = np.ascontiguousarray(grid.elevation_rad[order], dtype=np.float64)
    tables = (np.ascontiguousarray(grid.azimuth0_rad, dtype=np.float64), float(grid.step), el_sorted, *_elevation_lookup(el_sorted),
              order, int(grid.columns), int(grid.num_beams))
    pads = (float(grid.origin_offset_m), float(np.abs(np.sin(grid.azimuth_offset_rad)).max()),
            _EPS_RAD + _ATAN_ERR_RAD)  # the vertices' angles come from _atan_ratio
    if len(_TABLES) > 64:
        _TABLES.clear()
    _TABLES[id(grid)] = (grid, (tables, pads))
    return tables, pads


def _elevation_lookup(el_sorted: np.ndarray, bins: int = 8192) -> tuple[np.ndarray, float, float]:
    """A uniform lookup over the sorted laser elevations (rad): ``lut[b]`` the first laser at or
    above the bin's lower edge ``base + b / scale``, so that a search is a step or two from there."""
    base, top = float(el_sorted[0]) - 1e-3, float(el_sorted[-1]) + 1e-3
    scale = bins / (top - base)
    return np.searchsorted(el_sorted, base + np.arange(bins) / scale, side="left").astype(np.int64), base, scale


_ATAN_ERR_RAD = 1e-8  # bound on _atan_ratio's error (its series' first omitted term: 0.5^23 / 23 = 5.2e-9 rad)


@njit(cache=True, nogil=True, inline="always")
def _atan_ratio(y, x):  # pragma: no cover (compiled)
    """arctan2(y, x), for x > 0 and |y| <= x / 2 by the odd series of atan(y / x) to t^21 (its
    error below ``_ATAN_ERR_RAD``, which the boxes add to their pads), else by ``np.arctan2``:
    a vertex's azimuth about the body's mean direction and its elevation nearly always take
    the series, a third of the time of the library call."""
    if x > 0.0 and abs(y) <= 0.5 * x:
        t = y / x
        t2 = t * t
        s = 0.0
        for k in range(10, -1, -1):
            s = (-1.0 if k % 2 else 1.0) / (2 * k + 1) + t2 * s
        return t * s
    return np.arctan2(y, x)


@njit(cache=True, nogil=True)
def _vertex_table(verts, ref, first, last, R, p):  # pragma: no cover (compiled)
    """(V, 7): per vertex of key ``ref``, in the sensor frame (``R``, ``p``: world from sensor):
    azimuth unwrapped about the body's mean direction, elevation, horizontal distance (m), how far
    the vertex moves over keys ``first..last`` (m), and its position (3, m)."""
    nv = verts.shape[1]
    out = np.empty((nv, 7))
    sx = sy = 0.0
    for i in range(nv):
        dx, dy, dz = verts[ref, i, 0] - p[0], verts[ref, i, 1] - p[1], verts[ref, i, 2] - p[2]
        for c in range(3):
            out[i, 4 + c] = dx * R[0, c] + dy * R[1, c] + dz * R[2, c]
        sx += out[i, 4]
        sy += out[i, 5]
    mid = np.arctan2(sy / nv, sx / nv)
    cm, sm = np.cos(mid), np.sin(mid)
    for i in range(nv):
        qx, qy, qz = out[i, 4], out[i, 5], out[i, 6]
        out[i, 0] = mid + _atan_ratio(qy * cm - qx * sm, qx * cm + qy * sm)  # unwrapped about mid (rotated first)
        rh = np.sqrt(qx * qx + qy * qy)
        out[i, 1] = _atan_ratio(qz, rh)
        out[i, 2] = rh
        m2 = 0.0
        for c in range(3):
            x = verts[ref, i, c]
            hi = lo = x
            for b in range(first, last + 1):
                hi = max(hi, verts[b, i, c])
                lo = min(lo, verts[b, i, c])
            d = max(hi - x, x - lo)
            m2 += d * d
        out[i, 3] = np.sqrt(m2)
    return out


@njit(cache=True, nogil=True, inline="always")
def _parallax_el(eps_par, reach_el):  # pragma: no cover (compiled)
    """``angular.parallax_el`` for one triangle: the elevation pad (rad) of the beam origins' parallax."""
    k_eps = eps_par * (1.0 - eps_par) / ((1.0 - 2.0 * eps_par) * (1.0 - 2.0 * eps_par))
    return 1.5 * k_eps * min(0.5, reach_el / (1.0 - k_eps))


@njit(cache=True, nogil=True)
def _cast_faces(table, faces, first, last, pts, nv, off, sin_off, eps, k, step, el_sorted, el_lut, lut_base, lut_scale,
                order, n_cols, n_lasers,
                origins, dirs, ray_key, interp, alpha, t_max, best_t, best_tri, best_u, best_v, touched,
                n_touched):  # pragma: no cover
    """For every triangle: its padded angular box (``angular._segment_boxes``), the rays of keys
    ``first..last`` inside it, and the exact intersection with each; nearest hit per ray kept."""
    inv_step = 1.0 / step
    for tri in range(faces.shape[0]):
        f0, f1, f2 = faces[tri, 0], faces[tri, 1], faces[tri, 2]
        e2max = 0.0
        for u_, v_ in ((f0, f1), (f1, f2), (f2, f0)):
            d0, d1, d2 = table[u_, 4] - table[v_, 4], table[u_, 5] - table[v_, 5], table[u_, 6] - table[v_, 6]
            e2max = max(e2max, d0 * d0 + d1 * d1 + d2 * d2)
        edge = np.sqrt(e2max)
        m = max(table[f0, 3], table[f1, 3], table[f2, 3])
        rmin = min(table[f0, 2], table[f1, 2], table[f2, 2]) - m - edge  # no hit point is horizontally nearer
        if rmin <= 4.0 * off + 1e-6:
            pad_az = pad_el = np.pi
        else:
            inv_r = 1.0 / rmin
            eps_par = off * inv_r
            motion = 1.1 * m * inv_r
            pad_az = 1.5 * eps_par * (sin_off + 2.0 * eps_par) + motion + eps
            pad_el = motion + 0.125 * e2max * inv_r * inv_r + eps
            reach_el = max(abs(min(table[f0, 1], table[f1, 1], table[f2, 1])),
                           abs(max(table[f0, 1], table[f1, 1], table[f2, 1]))) + pad_el
            pad_el += _parallax_el(eps_par, reach_el)
        e_lo = min(table[f0, 1], table[f1, 1], table[f2, 1]) - pad_el
        e_hi = max(table[f0, 1], table[f1, 1], table[f2, 1]) + pad_el
        # searchsorted(el_sorted, e_lo, "left") and (e_hi, "right"): walked from a lookup bin below
        i0 = el_lut[min(max(np.int64((e_lo - lut_base) * lut_scale) - 1, 0), el_lut.shape[0] - 1)]
        while i0 < n_lasers and el_sorted[i0] < e_lo:
            i0 += 1
        i1 = el_lut[min(max(np.int64((e_hi - lut_base) * lut_scale) - 1, 0), el_lut.shape[0] - 1)]
        while i1 < n_lasers and el_sorted[i1] <= e_hi:
            i1 += 1
        if i0 >= i1:  # no laser crosses the triangle's elevations (most triangles at range)
            continue
        a_lo = min(table[f0, 0], table[f1, 0], table[f2, 0]) - pad_az
        a_hi = max(table[f0, 0], table[f1, 0], table[f2, 0]) + pad_az
        for j in range(i0, i1):
            laser = order[j]
            x0 = (a_lo - k[laser]) * inv_step
            x1 = (a_hi - k[laser]) * inv_step
            c_lo = np.int64(np.ceil(min(x0, x1)))
            count = np.int64(np.floor(max(x0, x1))) - c_lo + 1
            if count > n_cols:
                count = n_cols
            for c in range(c_lo, c_lo + count):
                col = c % n_cols
                r = col * n_lasers + laser
                b = ray_key[r]
                if b < first or b > last:
                    continue
                base = b * nv
                a = alpha[r] if interp else 0.0
                p0x, p0y, p0z = corner(pts, base, nv, f0, interp, a)
                p1x, p1y, p1z = corner(pts, base, nv, f1, interp, a)
                p2x, p2y, p2z = corner(pts, base, nv, f2, interp, a)
                t, u, v = intersect(origins[r, 0], origins[r, 1], origins[r, 2], dirs[r, 0], dirs[r, 1], dirs[r, 2],
                                    p0x, p0y, p0z, p1x, p1y, p1z, p2x, p2y, p2z, t_max)  # fmt: skip
                if t < 0.0:
                    continue
                if t < best_t[r] or (t == best_t[r] and tri < best_tri[r]):
                    if best_tri[r] < 0:
                        touched[n_touched[0]] = r
                        n_touched[0] += 1
                    best_t[r] = t
                    best_tri[r] = tri
                    best_u[r] = u
                    best_v[r] = v
