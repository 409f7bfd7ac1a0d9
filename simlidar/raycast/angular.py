"""The angular caster: posed meshes against a rotating LiDAR's ray grid, without a BVH.

A sweep's rays form a regular (column, laser) grid in angle: laser l has a fixed elevation, and
its azimuth is linear in the column, a(c, l) = k_l + step * c (mod 2 pi), with
k_l = start_azimuth +/- 2 pi rate firing_offset_l + azimuth_offset_l and step = +/- 2 pi / C
(ccw/cw). A triangle can therefore only be hit by the rays whose (elevation, azimuth) falls in
its angular bounding box, found by a searchsorted over the sorted elevations and by inverting
a(c, l) for the columns; no acceleration structure is built.

One call casts many poses of a mesh, each over its own rays (rolling shutter: a person posed per
block of columns): ray r sees the key pose ``ray_key[r]``, or, with ``ray_alpha``, the
interpolated pose (1 - alpha) verts[key] + alpha verts[key + 1], computed only at the candidate
triangles. Candidates come from the middle key's pose, each triangle's box padded by how far its
vertices move over the keys, by the Ouster beam-origin parallax and by the curvature of elevation
along an edge; each (triangle, ray) candidate is then intersected exactly (Moller-Trumbore,
float64) with the triangle as posed for that ray, in the frame of the rays (the world).

``AngularPosedCaster`` (``simlidar.raycast.posed``) puts this kernel behind the
``PosedMeshCaster`` interface; ``cast_body`` is the same kernel addressed by columns.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from simlidar.sensor.rays import RotatingGrid

__all__ = ["BodyHits", "SegmentBoxes", "block_map", "candidate_boxes", "cast_angular", "cast_body", "hits_from_nearest",
           "segments"]

_EPS_RAD = 1e-7  # angular slack on every box edge (float64 rounding of the angles)


@dataclass
class BodyHits:
    """Nearest mesh hit of each ray that hits the mesh; frame of the rays, metres, sorted by ray.

    ``ray`` indexes the sweep's rays (column * L + laser); ``t`` is the distance along the unit
    ray; ``uv`` barycentric with p = (1-u-v) v0 + u v1 + v v2; ``normal`` the unit
    cross(v1-v0, v2-v0) of the posed triangle (``simlidar.raycast.Hits`` convention); ``block``
    the key pose (index into ``verts``) the ray saw.
    """

    ray: np.ndarray     # (H,) int64
    t: np.ndarray       # (H,) float64
    prim_id: np.ndarray  # (H,) int32
    uv: np.ndarray      # (H,2) float64
    normal: np.ndarray  # (H,3) float64
    block: np.ndarray   # (H,) int32

    def __len__(self) -> int:
        return int(self.ray.shape[0])


def block_map(n_columns: int, blocks: list[np.ndarray]) -> np.ndarray:
    """(C,) int32: index of the block holding each column, -1 for columns in no block."""
    out = np.full(n_columns, -1, dtype=np.int32)
    if blocks:
        cols = np.concatenate([np.asarray(c, dtype=np.int64) for c in blocks])
        out[cols] = np.repeat(np.arange(len(blocks), dtype=np.int32), [len(c) for c in blocks])
    return out


def cast_body(
    static,
    verts_w: np.ndarray,
    faces: np.ndarray,
    column_block: np.ndarray,
    t_max: float = np.inf,
    column_alpha: np.ndarray | None = None,
) -> BodyHits:
    """``cast_angular`` addressed by columns: every ray of column c sees pose ``column_block[c]``
    (-1: that column is not cast), or with ``column_alpha`` (C,) the pose interpolated between
    ``verts_w[b]`` and ``verts_w[b + 1]``. ``static`` has ``grid``, ``world_from_sensor`` and the
    sweep's world rays ``origins_w`` / ``dirs_w`` (a ``simlidar.simulate.scene_scan.SceneScan``)."""
    L = static.grid.num_beams
    ray_key = np.repeat(np.asarray(column_block), L)
    ray_alpha = None if column_alpha is None else np.repeat(np.asarray(column_alpha, dtype=np.float64), L)
    return cast_angular(static.grid, static.world_from_sensor, static.origins_w, static.dirs_w, verts_w, faces,
                        ray_key, t_max=t_max, ray_alpha=ray_alpha)


def cast_angular(
    grid: RotatingGrid,
    world_from_sensor: np.ndarray,
    origins: np.ndarray,
    directions: np.ndarray,
    verts: np.ndarray,
    faces: np.ndarray,
    ray_key: np.ndarray,
    t_max: float = np.inf,
    ray_alpha: np.ndarray | None = None,
) -> BodyHits:
    """Nearest hits of a mesh posed per ray with a rotating sweep's rays, the ray ``grid``
    (``simlidar.sensor.rays.RotatingGrid``; numpy reference:
    ``simlidar.raycast.compiled.cast_angular_compiled`` is the same operation compiled).

    ``origins`` / ``directions`` (C*L,3): the sweep's rays (unit; index column * L + laser) in
    the frame of ``verts``, the sensor standing on ``world_from_sensor``. ``verts`` (K,V,3) key
    poses, metres; ``faces`` (F,3); ``ray_key`` (C*L,) the key pose ray r sees (-1: not cast).
    With ``ray_alpha`` (C*L,) in [0, 1], ray r sees (1 - alpha) verts[k] + alpha verts[k + 1],
    k = ray_key[r] (interpolated only at the candidate triangles). Hits count for 0 <= t <= t_max.
    """
    verts = np.asarray(verts, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64)
    ray_key = np.asarray(ray_key)
    interp = ray_alpha is not None and verts.shape[0] > 1
    alpha_all = np.asarray(ray_alpha, dtype=np.float64) if interp else None
    parts = [_expand_boxes(grid, b, ray_key) for b in candidate_boxes(grid, world_from_sensor, verts, faces,
                                                                        ray_key, span=int(interp))]
    tri, laser, col = (np.concatenate(p) for p in zip(*parts))
    ray = col * grid.num_beams + laser
    v0, e1, e2 = _posed_triangles(verts, faces, tri, ray_key[ray].astype(np.int64),
                                  None if alpha_all is None else alpha_all[ray])
    o, d = origins[ray], directions[ray]
    t, _, _, ok = _moller_trumbore([o[:, k] for k in range(3)], [d[:, k] for k in range(3)], v0, e1, e2, t_max)
    ray, t, tri = ray[ok], t[ok], tri[ok]
    order = np.lexsort((t, ray))  # stable: among equal t, the first candidate (the smaller triangle)
    ray_s = ray[order]
    first = order[np.concatenate([[True], ray_s[1:] != ray_s[:-1]])] if len(order) else order
    best_t = np.full(len(ray_key), np.inf)
    best_tri = np.full(len(ray_key), -1, dtype=np.int64)
    best_t[ray[first]], best_tri[ray[first]] = t[first], tri[first]
    return hits_from_nearest(best_t, best_tri, verts, faces, ray_key, alpha_all, origins, directions)


def hits_from_nearest(best_t: np.ndarray, best_tri: np.ndarray, verts: np.ndarray, faces: np.ndarray,
                      ray_key: np.ndarray, ray_alpha: np.ndarray | None, origins: np.ndarray,
                      directions: np.ndarray) -> BodyHits:
    """``BodyHits`` from the nearest triangle of every ray (``best_tri`` (N,), -1: no hit; its
    distance ``best_t``, unused but for its shape): distance, barycentrics and normal recomputed by
    the numpy formulas, so a kernel whose float order differs (a GPU's fused multiply-adds) still
    finishes bit-identically once it found the same triangle."""
    ray = np.flatnonzero(best_tri >= 0)
    tri = best_tri[ray]
    block = np.asarray(ray_key)[ray].astype(np.int64)
    v0, e1, e2 = _posed_triangles(verts, faces, tri, block, None if ray_alpha is None else ray_alpha[ray])
    o, d = origins[ray], directions[ray]
    t, u, v, _ = _moller_trumbore([o[:, k] for k in range(3)], [d[:, k] for k in range(3)], v0, e1, e2, np.inf)
    n = np.cross(np.stack(e1, axis=1), np.stack(e2, axis=1))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    return BodyHits(ray=ray, t=t, prim_id=tri.astype(np.int32), uv=np.stack([u, v], axis=1), normal=n,
                    block=block.astype(np.int32))


def _posed_triangles(verts: np.ndarray, faces: np.ndarray, tri: np.ndarray, block: np.ndarray,
                     alpha: np.ndarray | None) -> tuple[list, list, list]:
    """Vertex 0 and edges v1 - v0, v2 - v0 ([x, y, z] lists of (N,) arrays) of triangles ``tri``
    posed as ``verts[block]``, or with ``alpha`` as verts[b] + alpha (verts[b + 1] - verts[b])."""
    comp = verts.reshape(-1, 3).T  # (3, B*V) so that every gather below is one-dimensional
    nv = verts.shape[1]
    base = block * nv
    if alpha is not None:
        corners = []
        for k in range(3):
            a, b = base + faces[tri, k], base + nv + faces[tri, k]
            corners.append([c[a] + alpha * (c[b] - c[a]) for c in comp])
    else:
        corners = [[c[base + faces[tri, k]] for c in comp] for k in range(3)]
    v0 = corners[0]
    return v0, [c1 - a for c1, a in zip(corners[1], v0)], [c2 - a for c2, a in zip(corners[2], v0)]


@dataclass
class SegmentBoxes:
    """Angular boxes of every triangle for the rays of keys ``first..last``: azimuth
    [a_lo, a_hi] and elevation [e_lo, e_hi] (F,) radians, sensor frame, padded so that every ray
    that can hit the triangle in its key's pose falls inside; ``azimuth0_rad`` (L,), ``step``: the
    ray grid a(c, l) = azimuth0_rad[l] + step * c (``ray_grid``)."""

    a_lo: np.ndarray
    a_hi: np.ndarray
    e_lo: np.ndarray
    e_hi: np.ndarray
    azimuth0_rad: np.ndarray
    step: float
    first: int
    last: int


def segments(verts: np.ndarray, world_from_sensor: np.ndarray, n_columns: int,
             span: int = 0) -> list[tuple[np.ndarray, int, int, int]]:
    """How the keys are split for the candidate search: (reference pose (V,3), first key, last
    key, last key whose pose the segment's rays may see) per segment.

    Blocks are split into a few consecutive segments, so that within a segment the vertices move
    less than about half a column (seen from the sensor) from the segment's middle pose. With
    ``span`` = 1, block b's columns see poses between ``verts[b]`` and ``verts[b + 1]``.
    """
    n_blocks = verts.shape[0] - span
    ref = verts[verts.shape[0] // 2]
    q = (ref - world_from_sensor[:3, 3]) @ world_from_sensor[:3, :3]
    reach = float(_motion(verts, ref).max())
    closest = max(float(np.hypot(q[:, 0], q[:, 1]).min()) - reach, 1e-3)
    n_seg = int(np.clip(np.ceil(reach / closest / (0.5 * 2.0 * np.pi / n_columns)), 1, n_blocks))
    if n_seg == 1:
        return [(ref, 0, n_blocks - 1, verts.shape[0] - 1)]
    return [(verts[s[len(s) // 2]], int(s[0]), int(s[-1]), int(s[-1]) + span)
            for s in np.array_split(np.arange(n_blocks), n_seg)]


def candidate_boxes(
    grid: RotatingGrid, world_from_sensor: np.ndarray, verts: np.ndarray, faces: np.ndarray, ray_key: np.ndarray,
    span: int = 0,
) -> list[SegmentBoxes]:
    """The triangles' angular boxes, per segment of consecutive keys (``segments``)."""
    return [_segment_boxes(grid, world_from_sensor, ref, _motion(verts[first: span_last + 1], ref), faces,
                           first, last)
            for ref, first, last, span_last in segments(verts, world_from_sensor, grid.columns, span)]


def _motion(verts: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """(V,) metres: an upper bound on how far each vertex of ``verts`` (B,V,3) lies from ``ref``."""
    dev = np.maximum(verts.max(axis=0) - ref, ref - verts.min(axis=0))
    return np.sqrt(dev[:, 0] ** 2 + dev[:, 1] ** 2 + dev[:, 2] ** 2)


def _segment_boxes(
    grid: RotatingGrid, world_from_sensor: np.ndarray, ref: np.ndarray, motion: np.ndarray, faces: np.ndarray,
    first: int, last: int,
) -> SegmentBoxes:
    """Boxes for the rays of keys ``first..last``, whose poses lie within ``motion`` (V,) metres
    of the pose ``ref`` (V,3)."""
    R, p = world_from_sensor[:3, :3], world_from_sensor[:3, 3]
    q = (ref - p) @ R  # sensor frame
    mid = np.arctan2(q[:, 1].mean(), q[:, 0].mean())  # unwrap azimuths around the body's direction
    az = mid + np.mod(np.arctan2(q[:, 1], q[:, 0]) - mid + np.pi, 2.0 * np.pi) - np.pi
    rh = np.hypot(q[:, 0], q[:, 1])
    el = np.arctan2(q[:, 2], rh)
    fa, fe = az[faces], el[faces]
    qf = [q[faces[:, i]] for i in range(3)]
    edge = np.sqrt(_max3(np.stack([((qf[i] - qf[j]) ** 2) @ np.ones(3) for i, j in ((0, 1), (1, 2), (2, 0))], 1)))
    m = _max3(motion[faces])
    r = _min3(rh[faces]) - m - edge  # lower bound on the horizontal distance of any hit point
    near = r <= 4.0 * grid.origin_offset_m + 1e-6
    r = np.where(near, 1.0, r)
    eps_par = grid.origin_offset_m / r
    sin_off = float(np.abs(np.sin(grid.azimuth_offset_rad)).max())
    pad_az = np.where(near, np.pi, 1.5 * eps_par * (sin_off + 2.0 * eps_par) + 1.1 * m / r + _EPS_RAD)
    pad_el = 1.1 * m / r + edge**2 / (8.0 * r**2) + _EPS_RAD
    pad_el = np.where(near, np.pi, pad_el + parallax_el(eps_par, np.maximum(np.abs(_min3(fe)), np.abs(_max3(fe))) + pad_el))
    return SegmentBoxes(_min3(fa) - pad_az, _max3(fa) + pad_az, _min3(fe) - pad_el, _max3(fe) + pad_el,
                        np.ascontiguousarray(grid.azimuth0_rad, dtype=np.float64), float(grid.step), first, last)


def parallax_el(eps_par: np.ndarray, reach_el: np.ndarray) -> np.ndarray:
    """The elevation pad (rad) for the beam origins' parallax (Ouster), per triangle. A ray of
    elevation E from an origin n off the axis (horizontally, along its encoder azimuth) reaches a
    point seen from the axis at E' = atan(tan E / (1 + d)), |d| <= x = n / (the ray's horizontal
    run), so |E - E'| <= k eps |sin E cos E| with ``eps_par`` = n / r (r: a lower bound on the
    point's horizontal distance; x <= eps / (1 - eps)) and k = (1 - eps) / (1 - 2 eps)^2; with
    |sin E cos E| <= min(1/2, |E|) and |E'| <= ``reach_el`` (the triangle's largest |elevation|
    and its other pads), |E| <= reach_el / (1 - k eps). Padded by 1.5 times that: a flat ray
    stays flat seen from anywhere on its plane, so near the horizon the pad vanishes
    (``compiled._parallax_el`` is the same formula per triangle, compiled)."""
    k_eps = eps_par * (1.0 - eps_par) / (1.0 - 2.0 * eps_par) ** 2
    return 1.5 * k_eps * np.minimum(0.5, reach_el / (1.0 - k_eps))


def _expand_boxes(grid: RotatingGrid, b: SegmentBoxes, ray_key: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(triangle, laser, column) triples: every ray of keys ``b.first..b.last`` inside a box."""
    n_cols = grid.columns
    # lasers by elevation
    order = np.argsort(grid.elevation_rad)
    el_sorted = grid.elevation_rad[order]
    i0 = np.searchsorted(el_sorted, b.e_lo, side="left")
    i1 = np.searchsorted(el_sorted, b.e_hi, side="right")
    tri, j = _expand(i0, i1 - i0)
    laser = order[j]
    # columns by inverting a(c, l) = k_l + step * c
    x0 = (b.a_lo[tri] - b.azimuth0_rad[laser]) / b.step
    x1 = (b.a_hi[tri] - b.azimuth0_rad[laser]) / b.step
    c_lo = np.ceil(np.minimum(x0, x1)).astype(np.int64)
    count = np.floor(np.maximum(x0, x1)).astype(np.int64) - c_lo + 1
    idx, c = _expand(c_lo, np.clip(count, 0, n_cols))
    col = np.mod(c, n_cols)
    lz = laser[idx]
    key = ray_key[col * grid.num_beams + lz]
    keep = (key >= b.first) & (key <= b.last)
    return tri[idx][keep], lz[keep].astype(np.int64), col[keep]


def _min3(a: np.ndarray) -> np.ndarray:
    """Row minimum of an (N,3) array (faster than ``a.min(axis=1)``)."""
    return np.minimum(np.minimum(a[:, 0], a[:, 1]), a[:, 2])


def _max3(a: np.ndarray) -> np.ndarray:
    """Row maximum of an (N,3) array."""
    return np.maximum(np.maximum(a[:, 0], a[:, 1]), a[:, 2])


def _expand(start: np.ndarray, count: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For rows i with ranges start[i] .. start[i]+count[i]-1: (row index, value) per element."""
    count = np.maximum(count, 0)
    row = np.repeat(np.arange(len(count)), count)
    first = np.cumsum(count) - count
    return row, start[row] + (np.arange(len(row)) - first[row])


def _moller_trumbore(o: list, d: list, v0: list, e1: list, e2: list, t_max: float):
    """Ray/triangle intersection, pairwise, float64; arguments are [x, y, z] lists of (N,)
    arrays (ray origin, unit direction, vertex 0, edges v1-v0 and v2-v0). Returns (t, u, v, hit)."""
    px = d[1] * e2[2] - d[2] * e2[1]
    py = d[2] * e2[0] - d[0] * e2[2]
    pz = d[0] * e2[1] - d[1] * e2[0]
    det = e1[0] * px + e1[1] * py + e1[2] * pz
    good = np.abs(det) > 1e-300
    inv = np.divide(1.0, det, out=np.zeros_like(det), where=good)
    tx, ty, tz = o[0] - v0[0], o[1] - v0[1], o[2] - v0[2]
    u = (tx * px + ty * py + tz * pz) * inv
    qx = ty * e1[2] - tz * e1[1]
    qy = tz * e1[0] - tx * e1[2]
    qz = tx * e1[1] - ty * e1[0]
    v = (d[0] * qx + d[1] * qy + d[2] * qz) * inv
    t = (e2[0] * qx + e2[1] * qy + e2[2] * qz) * inv
    hit = good & (u >= 0.0) & (v >= 0.0) & (u + v <= 1.0) & (t >= 0.0) & (t <= t_max)
    return t, u, v, hit
