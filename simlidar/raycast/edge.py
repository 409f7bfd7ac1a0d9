"""Beam edges for people: the part of each diverging beam that falls on a posed mesh, compiled.

A real beam is a Gaussian cone (``BeamShape``: full widths at half maximum, horizontal and
vertical), not a thin ray: a beam whose axis passes beside a person's silhouette still returns
from the person when the part of it on the person reflects enough energy. ``cast_edges``
measures, for every ray of a rotating grid whose beam reaches the mesh, that part, from the
triangles' angular extent:

1. the mesh's front-facing triangles are rasterised in the sensor's (azimuth, elevation) onto a
   fine angular grid around the person (cells of ``BeamShape.cell`` half widths), each cell
   keeping its nearest triangle (range interpolated across the triangle, its |cos incidence|);
2. each ray's beam sums the cells within ``BeamShape.reach`` half widths of its axis, each
   weighing the Gaussian's power over the cell (the profile 2^-(x^2 + y^2) in half widths at
   the cell's centre, normalised to 1 over the beam's cells: the 1.3 % beyond the reach shared
   out), which gives per ray (``EdgeHits``):

- ``coverage`` f = the summed weight of the covered cells (the share of the beam on the mesh);
- ``energy_factor`` G = the sum of weight x |cos incidence| over them (a reflectivity-1 surface
  at the reference range reflects G; 1 for a beam filled at normal incidence);
- ``range_m``: their G-weighted mean range (where the return pulse peaks);
- ``prim_id``: the triangle bringing the most energy (its labels label the return).

Each key-pose segment of the angular caster (``simlidar.raycast.compiled.segment_keys``: the body
moves less than half a column within one) is rasterised once, in its middle pose: a ray's exact
hit (the thin cast) keeps the ray's own pose, its beam's edges see the segment's pose. The
rays' angles are taken where they reach the person (an Ouster beam origin's offset from the axis
shifts them by offset / range). Cost: one pass over the triangles plus, per ray near the person,
a sum over its few dozen cells — no per-(triangle, ray) work.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from simlidar.raycast.compiled import segment_keys
from simlidar.sensor.beams.edge import BeamShape  # the beam the edge kind measures

__all__ = ["BeamShape", "EdgeHits", "cast_edges", "cast_edges_any"]

MAX_CELLS = 1 << 21  # a raster larger than this (a person very near) gets coarser cells


@dataclass
class EdgeHits:
    """The part of each beam on a posed mesh, per ray whose beam reaches it (sorted by ray; the
    rays of the cast, frame of the rays). See the module docstring for the quantities."""

    ray: np.ndarray            # (E,) int64
    pose: np.ndarray           # (E,) int64 the key pose that ray saw (the caster maps it to its pose index)
    coverage: np.ndarray       # (E,) float64 in (0, 1]
    energy_factor: np.ndarray  # (E,) float64 sum of weight x |cos incidence|
    range_m: np.ndarray        # (E,) float64 energy-weighted range, m
    prim_id: np.ndarray        # (E,) int32 the triangle bringing the most energy

    def __len__(self) -> int:
        return int(self.ray.shape[0])

    @classmethod
    def none(cls) -> EdgeHits:
        i, f = np.zeros(0, np.int64), np.zeros(0)
        return cls(i, i, f, f, f, np.zeros(0, np.int32))


def cast_edges(grid, world_from_sensor: np.ndarray, origins: np.ndarray, directions: np.ndarray, verts: np.ndarray,
               faces: np.ndarray, ray_key: np.ndarray, beam: BeamShape, t_max: float = np.inf,
               ray_alpha: np.ndarray | None = None, segments: list | None = None) -> EdgeHits:
    """The beams' parts on a mesh posed per ray (arguments as ``simlidar.raycast.angular.cast_angular``:
    a rotating sweep's full ray ``grid``, a ``simlidar.sensor.rays.RotatingGrid``, in the frame of
    ``verts``; ``ray_key`` the key pose of each ray, -1: not cast; ``ray_alpha`` only says whether
    rays see poses between keys), for ``beam``. The rays near the person are found by inverting
    the grid. ``segments``: the thin cast's ``segment_keys`` of these vertices, reused."""
    el = np.ascontiguousarray(grid.elevation_rad, dtype=np.float64)
    tables = (np.ascontiguousarray(grid.azimuth0_rad, dtype=np.float64), float(grid.step), el, int(grid.columns))

    def candidates(raster, first: int, last: int) -> np.ndarray:  # raster: _raster_grid's
        return _grid_candidates(raster[6:10], raster[10], *tables, float(grid.origin_offset_m), *beam.half_width_rad,
                                float(beam.reach), ray_key, first, last)

    return _cast(world_from_sensor, origins, directions, verts, faces, ray_key, beam, t_max, ray_alpha, grid.columns,
                 candidates, segments)


def cast_edges_any(world_from_sensor: np.ndarray, origins: np.ndarray, directions: np.ndarray, verts: np.ndarray,
                   faces: np.ndarray, rays: np.ndarray, ray_key: np.ndarray, beam: BeamShape, n_columns: int,
                   t_max: float = np.inf, interp: bool = False) -> EdgeHits:
    """``cast_edges`` for any rays (a moving sensor, another scan pattern): ``rays`` (n,) the rays
    cast, ``ray_key`` (n,) the key pose each sees; the person is rasterised as seen from the
    rays' mean origin in the orientation of ``world_from_sensor`` (the sensor where it scanned
    the person), and ``n_columns`` sets how finely the keys are split (half a column of motion)."""
    rays = np.asarray(rays, dtype=np.int64)
    if len(rays) == 0:
        return EdgeHits.none()
    T = np.array(world_from_sensor, dtype=np.float64)
    T[:3, 3] = np.asarray(origins, dtype=np.float64)[rays].mean(axis=0)
    full_key = np.full(len(origins), -1, np.int64)
    full_key[rays] = ray_key
    order = np.argsort(rays, kind="stable")
    rays_sorted, keys_sorted = rays[order], np.asarray(ray_key, dtype=np.int64)[order]

    def candidates(raster, first: int, last: int) -> np.ndarray:
        return rays_sorted[(keys_sorted >= first) & (keys_sorted <= last)]

    return _cast(T, origins, directions, verts, faces, full_key, beam, t_max, np.zeros(1) if interp else None, n_columns,
                 candidates)


def _cast(world_from_sensor, origins, directions, verts, faces, ray_key, beam: BeamShape, t_max, ray_alpha, n_columns,
          candidates, segments=None) -> EdgeHits:
    """Per key segment: lay the person's raster grid, find the rays ``candidates(grid, first, last)``
    (ray indices), rasterise the person where their beams read, then sum the beams over it."""
    verts = np.ascontiguousarray(verts, dtype=np.float64)
    faces = np.ascontiguousarray(faces)
    if faces.dtype.kind not in "iu":
        faces = faces.astype(np.int64)
    ray_key = np.ascontiguousarray(ray_key, dtype=np.int64)
    interp = ray_alpha is not None and verts.shape[0] > 1
    R = np.ascontiguousarray(world_from_sensor[:3, :3], dtype=np.float64)
    p = np.ascontiguousarray(world_from_sensor[:3, 3], dtype=np.float64)
    h_h, h_v = beam.half_width_rad
    o = np.ascontiguousarray(origins, dtype=np.float64)
    d = np.ascontiguousarray(directions, dtype=np.float64)
    parts = []
    reach = float(beam.reach)
    for table, first, last in segments if segments is not None else segment_keys(verts, R, p, n_columns, int(interp)):
        grid = _raster_grid(table, h_h, h_v, float(beam.cell), reach, MAX_CELLS)
        cand = np.ascontiguousarray(candidates(grid, first, last), dtype=np.int64)
        if len(cand) == 0:
            continue
        # only the triangles near a cell some candidate's beam reads are rasterised (the cells read
        # are filled exactly as a whole raster fills them: the same sums)
        window = _needed_cells(cand, o, d, R, p, *grid[:6], *grid[10:], h_h, h_v, reach)
        raster = _rasterise_segment(table, faces, *grid[:6], *window)
        parts.append(_sum_beams(cand, *raster, *grid[:4], *grid[10:], o, d, R, p, h_h, h_v, reach, float(t_max)))
    if not parts:
        return EdgeHits.none()
    ray, cov, g, rng_m, tri = (np.concatenate(a) for a in zip(*parts))
    order = np.argsort(ray, kind="stable")
    ray = ray[order]
    return EdgeHits(ray=ray, pose=ray_key[ray], coverage=cov[order], energy_factor=g[order], range_m=rng_m[order],
                    prim_id=tri[order].astype(np.int32))


@njit(cache=True, nogil=True)
def _raster_grid(table, h_h, h_v, cell, reach, max_cells):  # pragma: no cover (compiled)
    """The angular raster of the pose ``table`` (``_vertex_table``): (base elevation, base azimuth,
    cell elevation, cell azimuth, rows, columns, azimuth and elevation extent of the vertices (4),
    mean range, the azimuths' unwrapping centre)."""
    nv = table.shape[0]
    az_lo, az_hi, el_lo, el_hi, r_mean = np.inf, -np.inf, np.inf, -np.inf, 0.0
    sx = sy = 0.0
    for i in range(nv):
        az_lo, az_hi = min(az_lo, table[i, 0]), max(az_hi, table[i, 0])
        el_lo, el_hi = min(el_lo, table[i, 1]), max(el_hi, table[i, 1])
        r_mean += math.sqrt(table[i, 4] ** 2 + table[i, 5] ** 2 + table[i, 6] ** 2)
        sx += table[i, 4]
        sy += table[i, 5]
    r_mean /= nv
    mid = math.atan2(sy / nv, sx / nv)  # the table's azimuths are unwrapped about the body's mean direction
    cos_el = max(math.cos(max(abs(el_lo), abs(el_hi))), 1e-3)
    # cells of `cell` half widths (azimuth widths scaled by 1 / cos elevation), padded by the reach
    d_el, d_az = cell * h_v, cell * h_h / cos_el
    pad_el, pad_az = (reach + 1.0) * h_v, (reach + 1.0) * h_h / cos_el
    n_el = int((el_hi - el_lo + 2.0 * pad_el) / d_el) + 1
    n_az = int((az_hi - az_lo + 2.0 * pad_az) / d_az) + 1
    while n_el * n_az > max_cells:  # a person very near: coarser cells
        d_el, d_az = 2.0 * d_el, 2.0 * d_az
        n_el, n_az = n_el // 2 + 1, n_az // 2 + 1
    return el_lo - pad_el, az_lo - pad_az, d_el, d_az, n_el, n_az, az_lo, az_hi, el_lo, el_hi, r_mean, mid


@njit(cache=True, nogil=True, inline="always")
def _ray_angles(r, origins, dirs, r_mean, p, R, mid, cm, sm):  # pragma: no cover (compiled)
    """Ray ``r``'s azimuth and elevation where it reaches the person (sensor frame ``R``, ``p``;
    azimuth unwrapped about ``mid`` as the vertex table's)."""
    wx = origins[r, 0] + r_mean * dirs[r, 0] - p[0]
    wy = origins[r, 1] + r_mean * dirs[r, 1] - p[1]
    wz = origins[r, 2] + r_mean * dirs[r, 2] - p[2]
    qx = wx * R[0, 0] + wy * R[1, 0] + wz * R[2, 0]
    qy = wx * R[0, 1] + wy * R[1, 1] + wz * R[2, 1]
    qz = wx * R[0, 2] + wy * R[1, 2] + wz * R[2, 2]
    return mid + math.atan2(qy * cm - qx * sm, qx * cm + qy * sm), math.atan2(qz, math.sqrt(qx * qx + qy * qy))


@njit(cache=True, nogil=True, inline="always")
def _beam_cells(a_r, e_r, base_el, base_az, d_el, d_az, h_az, h_v, reach):  # pragma: no cover (compiled)
    """A beam's axis in cell-centre units (fx, fy), a cell's size in half widths (sx, sy) and the
    cells within its reach: columns i_lo..i_hi, rows j_lo..j_hi (unclipped)."""
    fx, fy = (a_r - base_az) / d_az - 0.5, (e_r - base_el) / d_el - 0.5
    sx, sy = d_az / h_az, d_el / h_v
    i_lo, i_hi = np.int64(math.ceil(fx - reach / sx)), np.int64(math.floor(fx + reach / sx))
    j_lo, j_hi = np.int64(math.ceil(fy - reach / sy)), np.int64(math.floor(fy + reach / sy))
    return fx, fy, sx, sy, i_lo, i_hi, j_lo, j_hi


@njit(cache=True, nogil=True)
def _needed_cells(cand, origins, dirs, R, p, base_el, base_az, d_el, d_az, n_el, n_az, r_mean, mid, h_h, h_v,
                  reach):  # pragma: no cover (compiled)
    """The raster cells the candidates' beams read: their column span (lo, hi) and, per row, how
    many rows up to it are read (``rows[j + 1] - rows[j0]`` > 0: a row in j0..j is)."""
    cm, sm = math.cos(mid), math.sin(mid)
    read = np.zeros(n_el, np.int64)
    lo, hi = n_az, -1
    for q in range(cand.shape[0]):
        a_r, e_r = _ray_angles(cand[q], origins, dirs, r_mean, p, R, mid, cm, sm)
        _, _, _, _, i_lo, i_hi, j_lo, j_hi = _beam_cells(a_r, e_r, base_el, base_az, d_el, d_az, h_h / math.cos(e_r),
                                                         h_v, reach)
        if i_hi < 0 or j_hi < 0 or i_lo >= n_az or j_lo >= n_el:
            continue
        lo, hi = min(lo, max(i_lo, 0)), max(hi, min(i_hi, n_az - 1))
        for j in range(max(j_lo, 0), min(j_hi, n_el - 1) + 1):
            read[j] = 1
    rows = np.zeros(n_el + 1, np.int64)
    for j in range(n_el):
        rows[j + 1] = rows[j] + read[j]
    return lo, hi, rows


@njit(cache=True, nogil=True)
def _rasterise_segment(table, faces, base_el, base_az, d_el, d_az, n_el, n_az, col_lo, col_hi,
                       rows):  # pragma: no cover (compiled)
    """The pose of ``table`` rasterised on the grid (``_raster_grid``) where it is read (columns
    ``col_lo..col_hi``, the rows ``rows`` counts; ``_needed_cells``): (depth, triangle, cos) over
    the window of rows ``j0..`` and columns ``col_lo..`` that holds every read cell, j0, col_lo.
    Only the window is held (a person near the sensor has a raster of millions of cells, each
    segment of it reading a few of its columns)."""
    nv = table.shape[0]
    j0, j1 = n_el, -1
    for j in range(n_el):
        if rows[j + 1] > rows[j]:
            j0, j1 = min(j0, j), j
    n_rows, n_cols = max(j1 - j0 + 1, 0), max(col_hi - col_lo + 1, 0)
    depth = np.full((n_rows, n_cols), np.inf)
    tri_of = np.full((n_rows, n_cols), -1, np.int64)
    cos_of = np.zeros((n_rows, n_cols))
    if n_rows == 0 or n_cols == 0:
        return depth, tri_of, cos_of, j0, col_lo
    # the unit direction of each cell centre: (cos e cos a, cos e sin a, sin e), by rows and columns
    ca = np.cos(base_az + (np.arange(col_lo, col_hi + 1) + 0.5) * d_az)
    sa = np.sin(base_az + (np.arange(col_lo, col_hi + 1) + 0.5) * d_az)
    ce, se = np.cos(base_el + (np.arange(j0, j1 + 1) + 0.5) * d_el), np.sin(base_el + (np.arange(j0, j1 + 1) + 0.5) * d_el)
    uv = np.empty((nv, 2))  # each vertex in raster units (column, row), once
    inv_az, inv_el = 1.0 / d_az, 1.0 / d_el
    for i in range(nv):
        uv[i, 0] = (table[i, 0] - base_az) * inv_az
        uv[i, 1] = (table[i, 1] - base_el) * inv_el
    _rasterise(table, uv, faces, depth, tri_of, cos_of, n_el, n_az, ca, sa, ce, se, j0, col_lo, col_hi, rows)
    return depth, tri_of, cos_of, j0, col_lo


@njit(cache=True, nogil=True)
def _grid_candidates(extent, r_mean, k, step, el_laser, n_cols, off, h_h, h_v, reach, ray_key, first,
                     last):  # pragma: no cover (compiled)
    """The rays of a rotating grid (``ray_grid``: a(c, l) = k_l + step c) whose beam can reach a
    person of angular ``extent`` (azimuth lo, hi, elevation lo, hi) at mean range ``r_mean``, of
    keys ``first..last``: lasers inside its elevations, columns inside its azimuths, padded by the
    beam's reach and the beam origin's parallax."""
    az_lo, az_hi, el_lo, el_hi = extent[0], extent[1], extent[2], extent[3]
    n_lasers = el_laser.shape[0]
    cos_el = max(math.cos(max(abs(el_lo), abs(el_hi))), 1e-3)
    reach_el, reach_az = reach * h_v, reach * h_h / cos_el
    slack = off / max(r_mean * cos_el, 1e-3)  # a beam origin off the axis: its angles at the person shift by up to this
    inv_step = 1.0 / step
    c_first = np.zeros(n_lasers, np.int64)
    c_count = np.zeros(n_lasers, np.int64)
    for laser in range(n_lasers):
        if el_laser[laser] < el_lo - reach_el - slack or el_laser[laser] > el_hi + reach_el + slack:
            continue
        x0 = (az_lo - reach_az - 2.0 * slack - k[laser]) * inv_step
        x1 = (az_hi + reach_az + 2.0 * slack - k[laser]) * inv_step
        c_first[laser] = np.int64(np.ceil(min(x0, x1)))
        c_count[laser] = max(min(np.int64(np.floor(max(x0, x1))) - c_first[laser] + 1, n_cols), 0)
    out = np.empty(c_count.sum(), np.int64)
    m = 0
    for laser in range(n_lasers):
        for c in range(c_first[laser], c_first[laser] + c_count[laser]):
            r = (c % n_cols) * n_lasers + laser
            if first <= ray_key[r] <= last:
                out[m] = r
                m += 1
    return out[:m]


@njit(cache=True, nogil=True)
def _sum_beams(cand, depth, tri_of, cos_of, j0, i0, base_el, base_az, d_el, d_az, r_mean, mid, origins, dirs,
               R, p, h_h, h_v, reach, t_max):  # pragma: no cover (compiled)
    """Each candidate ray's beam over the raster (``_rasterise_segment``'s window, from row ``j0``
    and column ``i0``): (ray, coverage, G, range, triangle) of those it reaches."""
    m_max = cand.shape[0]
    ray, cov_a, g_a, r_a, t_a = np.empty(m_max, np.int64), np.empty(m_max), np.empty(m_max), np.empty(m_max), np.empty(m_max, np.int64)
    cm, sm = math.cos(mid), math.sin(mid)
    m = 0
    for q in range(m_max):
        r = cand[q]
        a_r, e_r = _ray_angles(r, origins, dirs, r_mean, p, R, mid, cm, sm)
        cov, g, rng, best = _beam_sum(depth, tri_of, cos_of, j0, i0, a_r, e_r, base_el, base_az, d_el, d_az,
                                      h_h / math.cos(e_r), h_v, reach, t_max)
        if cov > 0.0:
            # ranges from the ray's own origin (an Ouster beam origin sits off the axis; a moving sensor's moved)
            lead = (origins[r, 0] - p[0]) * dirs[r, 0] + (origins[r, 1] - p[1]) * dirs[r, 1] + (origins[r, 2] - p[2]) * dirs[r, 2]
            ray[m], cov_a[m], g_a[m], r_a[m], t_a[m] = r, cov, g, rng - lead, best
            m += 1
    return ray[:m], cov_a[:m], g_a[:m], r_a[:m], t_a[:m]


@njit(cache=True, nogil=True)
def _rasterise(table, uv, faces, depth, tri_of, cos_of, n_el, n_az, ca, sa, ce, se, j0, col_lo, col_hi,
               rows):  # pragma: no cover
    """Every triangle of the pose ``table`` (its vertices in raster units ``uv``) into the angular
    raster's window (rows from ``j0``, columns ``col_lo..col_hi``; the cell directions ``ca``,
    ``sa`` by window column, ``ce``, ``se`` by window row), where front-facing and nearer: the cell
    centres inside its three edge functions (each stepped along the row by one addition, from the
    triangle's own first column of the whole raster: the same sums whatever the window), a cell's
    range where its centre's direction meets the triangle's plane; a triangle or row that no read
    cell (rows counted by ``rows``) touches is skipped. (One loop here: a call per triangle costs
    more than its cells.)"""
    for tri in range(faces.shape[0]):
        f0, f1, f2 = faces[tri, 0], faces[tri, 1], faces[tri, 2]
        u0, v0, u1, v1, u2, v2 = uv[f0, 0], uv[f0, 1], uv[f1, 0], uv[f1, 1], uv[f2, 0], uv[f2, 1]
        i_lo = max(np.int64(math.ceil(min(u0, u1, u2) - 0.5)), 0)  # cell centres at index + 0.5
        i_hi = min(np.int64(math.floor(max(u0, u1, u2) - 0.5)), n_az - 1)
        if max(i_lo, col_lo) > min(i_hi, col_hi):
            continue
        j_lo = max(np.int64(math.ceil(min(v0, v1, v2) - 0.5)), 0)
        j_hi = min(np.int64(math.floor(max(v0, v1, v2) - 0.5)), n_el - 1)
        if j_lo > j_hi or rows[j_hi + 1] == rows[j_lo]:
            continue
        x0, y0, z0 = table[f0, 4], table[f0, 5], table[f0, 6]
        ax, ay, az_ = table[f1, 4] - x0, table[f1, 5] - y0, table[f1, 6] - z0
        bx, by, bz = table[f2, 4] - x0, table[f2, 5] - y0, table[f2, 6] - z0
        nx, ny, nz = ay * bz - az_ * by, az_ * bx - ax * bz, ax * by - ay * bx
        plane = nx * x0 + ny * y0 + nz * z0  # n . p0: < 0 when the normal points at the sensor
        if not plane < 0.0:
            continue
        area = (u1 - u0) * (v2 - v0) - (u2 - u0) * (v1 - v0)
        if area == 0.0:
            continue
        cx, cy, cz = x0 + (ax + bx) / 3.0, y0 + (ay + by) / 3.0, z0 + (az_ + bz) / 3.0
        cos_i = -(nx * cx + ny * cy + nz * cz) / math.sqrt((nx * nx + ny * ny + nz * nz) * (cx * cx + cy * cy + cz * cz))
        # edge functions E_k(x, y) = A_k x + B_k y + C_k, >= 0 inside whatever the winding in the raster
        s = -1.0 if area > 0.0 else 1.0
        a0, b0 = s * (v1 - v0), -s * (u1 - u0)
        a1, b1 = s * (v2 - v1), -s * (u2 - u1)
        a2, b2 = s * (v0 - v2), -s * (u0 - u2)
        c0, c1, c2 = -(a0 * u0 + b0 * v0), -(a1 * u1 + b1 * v1), -(a2 * u2 + b2 * v2)
        x_lo = i_lo + 0.5
        for j in range(j_lo, j_hi + 1):
            if rows[j + 1] == rows[j]:
                continue
            y = j + 0.5
            e0, e1, e2 = a0 * x_lo + b0 * y + c0, a1 * x_lo + b1 * y + c1, a2 * x_lo + b2 * y + c2
            jw = j - j0
            rx, ry, rz = nx * ce[jw], ny * ce[jw], nz * se[jw]
            for i in range(i_lo, i_hi + 1):
                if e0 >= 0.0 and e1 >= 0.0 and e2 >= 0.0 and col_lo <= i <= col_hi:
                    iw = i - col_lo
                    dn = rx * ca[iw] + ry * sa[iw] + rz
                    if dn < 0.0:
                        rng = plane / dn
                        if rng < depth[jw, iw]:
                            depth[jw, iw] = rng
                            tri_of[jw, iw] = tri
                            cos_of[jw, iw] = cos_i
                e0 += a0
                e1 += a1
                e2 += a2


@njit(cache=True, nogil=True, inline="always")
def _beam_sum(depth, tri_of, cos_of, j0, i0, a_r, e_r, base_el, base_az, d_el, d_az, h_az, h_v, reach,
              t_max):  # pragma: no cover
    """One beam (axis at azimuth ``a_r``, elevation ``e_r``; half widths ``h_az`` in azimuth,
    ``h_v``) over the raster window (from row ``j0``, column ``i0``; it holds every cell of the grid
    a candidate reads): (coverage, G, energy-weighted range, most energetic triangle)."""
    fx, fy, sx, sy, i_lo, i_hi, j_lo, j_hi = _beam_cells(a_r, e_r, base_el, base_az, d_el, d_az, h_az, h_v, reach)
    n_el, n_az = j0 + depth.shape[0], i0 + depth.shape[1]
    if i_hi < 0 or j_hi < 0 or i_lo >= n_az or j_lo >= n_el:
        return 0.0, 0.0, np.inf, -1
    total = cov = g = rng = 0.0
    best, best_e = -1, -1.0
    r2 = reach * reach
    wx = np.empty(i_hi - i_lo + 1)  # the profile 2^-(x^2 + y^2) is separable: one exp per column and per row
    for i in range(i_lo, i_hi + 1):
        x = (i - fx) * sx
        wx[i - i_lo] = math.exp(-0.6931471805599453 * x * x)
    for j in range(j_lo, j_hi + 1):
        y = (j - fy) * sy
        wy = math.exp(-0.6931471805599453 * y * y)
        inside = j0 <= j < n_el
        for i in range(i_lo, i_hi + 1):
            x = (i - fx) * sx
            if x * x + y * y > r2:
                continue
            w = wx[i - i_lo] * wy  # normalised over the beam below
            total += w
            if not (inside and i0 <= i < n_az):
                continue
            d = depth[j - j0, i - i0]
            if d == np.inf or d > t_max:
                continue
            e = w * cos_of[j - j0, i - i0]
            cov += w
            g += e
            rng += e * d
            if e > best_e:
                best_e, best = e, tri_of[j - j0, i - i0]
    if cov == 0.0:
        return 0.0, 0.0, np.inf, -1
    rng = rng / g if g > 0.0 else np.inf
    return cov / total, g / total, rng, best
