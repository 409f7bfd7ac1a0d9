"""The any-ray posed caster, compiled: a mesh in many poses cast over arbitrary rays without a
BVH build per pose.

A person's triangles are put in a fixed two-level hierarchy once per call: sorted along a Morton
curve of their centroids in the first key pose, cut into leaves of ``LEAF`` consecutive
triangles and groups of ``GROUP`` leaves. A body's surface is continuous, so a leaf stays a
small patch in every pose of a sweep; per key segment only the leaves' and groups' boxes are
recomputed (one pass over the triangles' corners at that key and the next: every pose
interpolated between them lies inside, so poses share their segment's boxes), and each ray walks the groups and
leaves its slab test keeps, intersecting the triangles of those leaves
(``simlidar.raycast.triangle.intersect``, float64, the angular caster's formula and corners). The
nearest hit is kept, ties to the smaller triangle index: the result does not depend on the order
of the walk, and on a rotating grid from a fixed pose it is the angular caster's, bit for bit.
Boxes are padded by ``PAD_M`` so that rounding never drops a triangle a ray hits.

Used for what the angular caster cannot take: a moving sensor (rays posed at their own firing
time) and non-rotating patterns (``simlidar.raycast.posed.posed_caster_for``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from simlidar.parallel import runs, thread_map
from simlidar.raycast.edge import BeamShape, cast_edges_any
from simlidar.raycast.posed import PEOPLE_CASTERS, PosedHits, PosedMesh
from simlidar.raycast.triangle import corner, intersect, posed_normals

LEAF = 16  # triangles per leaf
GROUP = 16  # leaves per group
PAD_M = 1e-6  # every box grows by this much on each side, m


@PEOPLE_CASTERS.register
@dataclass
class ClusteredPosedCaster:
    """Any rays, any poses (``PosedMeshCaster``): a compiled walk of a per-pose two-level box
    hierarchy over a fixed triangle clustering; exact float64 hits. ``beam``: also measure each
    ray's Gaussian beam on the mesh (``simlidar.raycast.edge.cast_edges_any``, the person seen
    from the rays' mean origin in the orientation ``world_from_sensor``; ``PosedHits.edges``), as
    ``for_scan`` sets from the scan (``scan.beam``: the edge model's beam)."""

    name: str = "clustered"
    beam: BeamShape | None = None
    world_from_sensor: np.ndarray | None = None
    columns: int = 1024  # how finely the beam's key segments split (half a column of motion)

    type = "clustered"
    any_rays = True
    batched = False
    threaded = True
    per_scan = True

    @classmethod
    def for_scan(cls, scan) -> ClusteredPosedCaster:
        return cls(beam=scan.beam, world_from_sensor=scan.world_from_sensor, columns=int(scan.grid.columns))

    def cast_posed(self, mesh: PosedMesh, origins: np.ndarray, directions: np.ndarray,
                   t_max: float = np.inf) -> PosedHits:
        if mesh.num_poses == 0:
            return PosedHits.none()
        kv = np.ascontiguousarray(mesh.key_vertices, dtype=np.float64)
        n_keys, nv = kv.shape[0], kv.shape[1]
        pts = kv.reshape(-1, 3)
        faces = np.ascontiguousarray(mesh.faces, dtype=np.int64)
        order = _clustering(kv[0], mesh.faces)
        rays, pose_of = mesh.flat_rays()
        if len(rays) == 0:
            return PosedHits.none()
        interp = mesh.pose_alpha is not None and n_keys > 1
        key = np.ascontiguousarray(mesh.pose_key, dtype=np.int64)
        alpha = np.ascontiguousarray(mesh.pose_alpha, dtype=np.float64) if interp else np.zeros(len(key))
        # boxes per key segment, not per pose: a pose between keys k and k + 1 lies inside the
        # union of the two keys' boxes (any box holding the triangles gives the same hits)
        used = np.zeros(n_keys, dtype=np.bool_)
        used[key[pose_of]] = True
        segments = np.flatnonzero(used)
        box_of = np.searchsorted(segments, key).astype(np.int64)  # each pose's row of the boxes
        n_leaves = -(-len(order) // LEAF)
        n_groups = -(-n_leaves // GROUP)
        leaf_box = np.empty((len(segments), n_leaves, 6))
        group_box = np.empty((len(segments), n_groups + 1, 6))  # the last: the whole mesh
        # each key's leaf boxes once (a key ends one segment and starts the next), then per segment their union
        keys = np.unique(np.concatenate([segments, segments[segments + 1 < n_keys] + 1] if interp else [segments]))
        key_box = np.empty((len(keys), n_leaves, 6))
        thread_map(lambda s: _key_leaf_boxes(pts, nv, faces, order, keys, s.start, s.stop, key_box), runs(len(keys)))
        row_of = np.searchsorted(keys, segments)
        next_row = np.where(interp & (segments + 1 < n_keys), np.searchsorted(keys, segments + 1), -1)
        thread_map(lambda s: _segment_boxes(key_box, row_of, next_row, s.start, s.stop, leaf_box, group_box),
                   runs(len(segments)))  # fmt: skip
        o = np.ascontiguousarray(origins, dtype=np.float64)
        d = np.ascontiguousarray(directions, dtype=np.float64)
        best_t = np.full(len(rays), np.inf)
        best_tri = np.full(len(rays), -1, dtype=np.int64)
        best_uv = np.zeros((len(rays), 2))
        thread_map(lambda s: _cast_rays(rays[s], pose_of[s], o, d, float(t_max), pts, nv, faces, order, key, alpha,
                                        interp, box_of, leaf_box, group_box, best_t[s], best_tri[s], best_uv[s]),
                   runs(len(rays)))  # fmt: skip
        hit = np.flatnonzero(best_tri >= 0)
        hit = hit[np.argsort(rays[hit], kind="stable")]
        tri, pose = best_tri[hit], pose_of[hit]
        normal = posed_normals(np.arange(len(hit)), tri, key[pose], interp, alpha[pose], pts, faces, nv)
        return PosedHits(ray=rays[hit], pose=pose.astype(np.int64), t=best_t[hit].astype(np.float32),
                         prim_id=tri.astype(np.int32), uv=best_uv[hit].astype(np.float32),
                         normal=normal.astype(np.float32), edges=self._edges(mesh, o, d, rays, pose_of, t_max))  # fmt: skip

    def _edges(self, mesh: PosedMesh, origins, directions, rays, pose_of, t_max):
        """The beams' parts on the mesh (None without a beam): each ray sees its pose's key (the
        beam's edges need no interpolation between keys: the body moves millimetres)."""
        if self.beam is None:
            return None

        key = np.asarray(mesh.pose_key, dtype=np.int64)[pose_of]
        ref = np.eye(4) if self.world_from_sensor is None else self.world_from_sensor
        interp = mesh.pose_alpha is not None and mesh.key_vertices.shape[0] > 1
        e = cast_edges_any(ref, origins, directions, mesh.key_vertices, mesh.faces, rays, key, self.beam, self.columns,
                           t_max=t_max, interp=interp)
        pose = np.full(len(origins), -1, np.int64)  # each cast ray's pose (the rays of the poses do not overlap)
        pose[rays] = pose_of
        e.pose = pose[e.ray]
        return e

    def cast_batch(self, items: list[tuple[PosedMesh, np.ndarray, np.ndarray, float]]) -> list[PosedHits]:
        """``[(mesh, origins, directions, t_max), ...]`` -> one ``PosedHits`` per item."""
        return [self.cast_posed(*item) for item in items]


_ORDERS: dict[int, tuple[np.ndarray, np.ndarray]] = {}  # id(faces) -> (faces, its triangle order)


def _clustering(verts: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """``morton_order`` of a mesh's first cast, reused for later casts of the same faces array
    (a person's, every sweep): any order gives the same hits, a spatially coherent one fast."""
    hit = _ORDERS.get(id(faces))
    if hit is not None and hit[0] is faces:
        return hit[1]
    order = morton_order(verts, faces)
    if len(_ORDERS) > 64:
        _ORDERS.clear()
    _ORDERS[id(faces)] = (faces, order)
    return order


def morton_order(verts: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(F,) triangle indices sorted along a 3-D Morton curve of their centroids (``verts`` (V,3),
    m): consecutive triangles are spatial neighbours."""
    c = verts[faces].mean(axis=1)
    lo, hi = c.min(axis=0), c.max(axis=0)
    q = ((c - lo) / np.maximum(hi - lo, 1e-9) * 1023.0).astype(np.uint64)
    code = np.zeros(len(c), dtype=np.uint64)
    for bit in range(10):
        for axis in range(3):
            code |= ((q[:, axis] >> np.uint64(bit)) & np.uint64(1)) << np.uint64(3 * bit + axis)
    return np.argsort(code, kind="stable").astype(np.int64)


@njit(cache=True, nogil=True)
def _key_leaf_boxes(pts, nv, faces, order, keys, first, stop, key_box):  # pragma: no cover
    """The (unpadded) box of every leaf's triangles at the keys ``keys[first:stop]`` (in place)."""
    n_tri = order.shape[0]
    for row in range(first, stop):
        base = keys[row] * nv
        for leaf in range(key_box.shape[1]):
            lo0 = lo1 = lo2 = np.inf
            hi0 = hi1 = hi2 = -np.inf
            for i in range(leaf * LEAF, min((leaf + 1) * LEAF, n_tri)):
                tri = order[i]
                for k in range(3):
                    v = base + faces[tri, k]
                    x, y, z = pts[v, 0], pts[v, 1], pts[v, 2]
                    lo0, lo1, lo2 = min(lo0, x), min(lo1, y), min(lo2, z)
                    hi0, hi1, hi2 = max(hi0, x), max(hi1, y), max(hi2, z)
            b = key_box[row, leaf]
            b[0], b[1], b[2], b[3], b[4], b[5] = lo0, lo1, lo2, hi0, hi1, hi2


@njit(cache=True, nogil=True)
def _segment_boxes(key_box, row_of, next_row, first, stop, leaf_box, group_box):  # pragma: no cover
    """The padded boxes of every leaf and group, and of the whole mesh (the last group entry), for
    segments ``first:stop`` (written in place): the leaves' boxes at the segment's key (row
    ``row_of`` of ``key_box``) and, when it interpolates (``next_row`` >= 0), at the next one too
    (every pose interpolated between them lies inside)."""
    for row in range(first, stop):
        a, b_row = row_of[row], next_row[row]
        for leaf in range(leaf_box.shape[1]):
            b = leaf_box[row, leaf]
            for c in range(3):
                lo, hi = key_box[a, leaf, c], key_box[a, leaf, 3 + c]
                if b_row >= 0:
                    lo, hi = min(lo, key_box[b_row, leaf, c]), max(hi, key_box[b_row, leaf, 3 + c])
                b[c], b[3 + c] = lo - PAD_M, hi + PAD_M
        whole = group_box[row, group_box.shape[1] - 1]
        for c in range(3):
            whole[c], whole[3 + c] = np.inf, -np.inf
        for g in range(group_box.shape[1] - 1):
            gb = group_box[row, g]
            for c in range(3):
                gb[c], gb[3 + c] = np.inf, -np.inf
            for leaf in range(g * GROUP, min((g + 1) * GROUP, leaf_box.shape[1])):
                for c in range(3):
                    gb[c] = min(gb[c], leaf_box[row, leaf, c])
                    gb[3 + c] = max(gb[3 + c], leaf_box[row, leaf, 3 + c])
            for c in range(3):
                whole[c] = min(whole[c], gb[c])
                whole[3 + c] = max(whole[3 + c], gb[3 + c])


@njit(cache=True, nogil=True, inline="always")
def _enters(box, ox, oy, oz, ix, iy, iz, t_far):  # pragma: no cover
    """Whether the ray o + t d (``i`` = 1 / d per axis, inf where d = 0) meets ``box`` (lo3, hi3)
    at some t in [0, t_far]."""
    t0, t1 = 0.0, t_far
    for o, inv, lo, hi in ((ox, ix, box[0], box[3]), (oy, iy, box[1], box[4]), (oz, iz, box[2], box[5])):
        if np.isinf(inv):  # parallel to this slab: inside it or never
            if o < lo or o > hi:
                return False
            continue
        a, b = (lo - o) * inv, (hi - o) * inv
        if a > b:
            a, b = b, a
        t0, t1 = max(t0, a), min(t1, b)
        if t0 > t1:
            return False
    return True


@njit(cache=True, nogil=True)
def _cast_rays(rays, pose_of, o, d, t_max, pts, nv, faces, order, key, alpha, interp, box_of, leaf_box, group_box,
               best_t, best_tri, best_uv):  # pragma: no cover
    """Nearest hit of each ray ``rays[i]`` with the mesh in pose ``pose_of[i]`` (its boxes: row
    ``box_of[pose]``; in place; ties: the smaller triangle index)."""
    n_tri = order.shape[0]
    for i in range(rays.shape[0]):
        r, p = rays[i], pose_of[i]
        ox, oy, oz, dx, dy, dz = o[r, 0], o[r, 1], o[r, 2], d[r, 0], d[r, 1], d[r, 2]
        ix = 1.0 / dx if dx != 0.0 else np.inf
        iy = 1.0 / dy if dy != 0.0 else np.inf
        iz = 1.0 / dz if dz != 0.0 else np.inf
        base = key[p] * nv
        a = alpha[p]
        p = box_of[p]
        n_groups = group_box.shape[1] - 1
        if not _enters(group_box[p, n_groups], ox, oy, oz, ix, iy, iz, t_max):
            continue  # misses the whole mesh (most rays of a sweep)
        for g in range(n_groups):
            if not _enters(group_box[p, g], ox, oy, oz, ix, iy, iz, min(best_t[i], t_max)):
                continue
            for leaf in range(g * GROUP, min((g + 1) * GROUP, leaf_box.shape[1])):
                if not _enters(leaf_box[p, leaf], ox, oy, oz, ix, iy, iz, min(best_t[i], t_max)):
                    continue
                for j in range(leaf * LEAF, min((leaf + 1) * LEAF, n_tri)):
                    tri = order[j]
                    p0x, p0y, p0z = corner(pts, base, nv, faces[tri, 0], interp, a)
                    p1x, p1y, p1z = corner(pts, base, nv, faces[tri, 1], interp, a)
                    p2x, p2y, p2z = corner(pts, base, nv, faces[tri, 2], interp, a)
                    t, u, v = intersect(ox, oy, oz, dx, dy, dz, p0x, p0y, p0z, p1x, p1y, p1z, p2x, p2y, p2z, t_max)
                    if t < 0.0:
                        continue
                    if t < best_t[i] or (t == best_t[i] and tri < best_tri[i]):
                        best_t[i], best_tri[i] = t, tri
                        best_uv[i, 0], best_uv[i, 1] = u, v
