"""PointNet++ grouping compiled for the CPU: farthest-point sampling and ball query (numba).

Index for index the torch reference in ``lidarcap.pointnet2`` (``farthest_point_sample``,
``ball_query``), which the CUDA path keeps using. The reference compares squared distances from
``torch.cdist(..., compute_mode="donot_use_mm_for_euclid_dist").pow_(2)``; to pick the same
points on tie-heavy clouds (the 512-point fill repeats points) the kernels reproduce that value
bit for bit: torch's CPU kernel accumulates ``agg = fma(d, d, agg)`` over x, y, z in float32
(its build contracts the multiply-add), then takes ``sqrt`` and squares it again. Argmax keeps the
first maximum and ``minimum`` the running minimum, as torch does.

``group_frames`` computes everything PointNet++'s two sampling levels need for a batch of frames
at once, so the data pipeline can compute it once per frame and the model only gathers. Kernels
release the GIL and run on ``simlidar.parallel``'s threads over frames (not numba's threading
layer: its OpenMP pool beside torch's crashes the process).
"""

from __future__ import annotations

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

from simlidar.parallel import runs, thread_map

# The two sampling levels of LiDARCap's PointNet++ SSG: (centres, radius m, neighbours).
LEVELS = ((256, 0.2, 32), (128, 0.4, 32))
GROUP_KEYS = ("fps1", "ball1", "fps2", "ball2")  # what group_frames returns


@intrinsic
def _fma32(typingctx, a, b, c):
    """fma(a, b, c) in float32 with one rounding (LLVM's llvm.fma.f32: the FMA instruction)."""
    sig = types.float32(types.float32, types.float32, types.float32)

    def codegen(context, builder, signature, args):
        f32 = ir.FloatType()
        fn = builder.module.declare_intrinsic("llvm.fma", [f32], ir.FunctionType(f32, [f32, f32, f32]))
        return builder.call(fn, args)

    return sig, codegen


@njit(cache=True, nogil=True, inline="always")
def _sq_dist(p: np.ndarray, i: int, q: np.ndarray, j: int) -> np.float32:
    """The reference's squared distance of p[i] and q[j] (float32): sqrt(fma chain) squared."""
    agg = np.float32(0.0)
    for x in range(3):
        d = np.float32(abs(p[i, x] - q[j, x]))
        agg = _fma32(d, d, agg)
    r = np.float32(np.sqrt(agg))
    return np.float32(r * r)


@njit(cache=True, nogil=True)
def _fps(xyz: np.ndarray, npoint: int, out: np.ndarray, dist: np.ndarray) -> None:
    """Farthest-point sampling of one cloud (N, 3) float32 from point 0 into ``out`` (npoint,)."""
    n = xyz.shape[0]
    for j in range(n):
        dist[j] = np.inf
    far = 0
    for i in range(npoint):
        out[i] = far
        best, arg = np.float32(-np.inf), 0
        for j in range(n):
            d = _sq_dist(xyz, far, xyz, j)
            if d < dist[j]:
                dist[j] = d
            if dist[j] > best:  # strict: the first maximum, as torch.argmax
                best, arg = dist[j], j
        far = arg


@njit(cache=True, nogil=True)
def _ball(xyz: np.ndarray, centres: np.ndarray, r2: np.float32, out: np.ndarray) -> None:
    """First ``out.shape[1]`` points of ``xyz`` within sqrt(r2) of each centre, in index order;
    empty slots repeat the first one found (a centre that is itself a point finds itself)."""
    k = out.shape[1]
    for s in range(centres.shape[0]):
        found = 0
        for j in range(xyz.shape[0]):
            if _sq_dist(centres, s, xyz, j) < r2:
                out[s, found] = j
                found += 1
                if found == k:
                    break
        first = out[s, 0] if found > 0 else xyz.shape[0]  # no neighbour: the reference's sentinel n
        for m in range(found, k):
            out[s, m] = first


@njit(cache=True, nogil=True)
def _group_one(xyz, n1, r1, n2, r2, fps1, ball1, fps2, ball2):
    """Both levels of one frame: centres, neighbours, then the same on the level-1 centres."""
    dist = np.empty(max(xyz.shape[0], n1), np.float32)  # FPS's distances, for both levels' points
    _fps(xyz, n1, fps1, dist)
    c1 = np.empty((n1, 3), np.float32)
    for s in range(n1):
        c1[s] = xyz[fps1[s]]
    _ball(xyz, c1, r1, ball1)
    _fps(c1, n2, fps2, dist)
    c2 = np.empty((n2, 3), np.float32)
    for s in range(n2):
        c2[s] = c1[fps2[s]]
    _ball(c1, c2, r2, ball2)


@njit(cache=True, nogil=True)
def _group_frames(points, n1, r1, n2, r2, fps1, ball1, fps2, ball2):
    for f in range(points.shape[0]):
        _group_one(points[f], n1, r1, n2, r2, fps1[f], ball1[f], fps2[f], ball2[f])


def over_frames(kernel, arrays: list[np.ndarray], args: tuple, parallel: bool = True) -> None:
    """``kernel(arrays[0][chunk], *args, *(a[chunk] for a in arrays[1:]))`` for each thread's chunk
    of frames (axis 0 of every array)."""
    thread_map(lambda c: kernel(arrays[0][c], *args, *(a[c] for a in arrays[1:])), runs(len(arrays[0]), None if parallel else 1))


def squared_radius(radius: float) -> np.float32:
    """The threshold as the reference compares it: ``d2 < radius * radius`` with a float32 ``d2``
    and a Python float, which torch evaluates in float32."""
    return np.float32(radius * radius)


def group_frames(points: np.ndarray, levels=LEVELS, parallel: bool = False, dtype=np.int64) -> dict[str, np.ndarray]:
    """Sampling and grouping of both SA levels for frames (F, N, 3) float32 (centred, metres);
    ``parallel``: threads over frames.

    Returns ``dtype`` arrays: ``fps1`` (F, S1) indices of level-1 centres into the points, ``ball1``
    (F, S1, K1) their neighbours among the points, ``fps2`` (F, S2) level-2 centres as indices
    into the level-1 centres, ``ball2`` (F, S2, K2) their neighbours among the level-1 centres.
    """
    pts = np.ascontiguousarray(points, dtype=np.float32)
    f = pts.shape[0]
    (n1, rad1, k1), (n2, rad2, k2) = levels
    out = {
        "fps1": np.empty((f, n1), dtype), "ball1": np.empty((f, n1, k1), dtype),
        "fps2": np.empty((f, n2), dtype), "ball2": np.empty((f, n2, k2), dtype),
    }  # fmt: skip
    if f:
        over_frames(_group_frames, [pts, out["fps1"], out["ball1"], out["fps2"], out["ball2"]],
                    (n1, squared_radius(rad1), n2, squared_radius(rad2)), parallel)
    return out


@njit(cache=True, nogil=True)
def _fps_batch(xyz, npoint, out):
    for b in range(xyz.shape[0]):
        _fps(xyz[b], npoint, out[b], np.empty(xyz.shape[1], np.float32))


@njit(cache=True, nogil=True)
def _ball_batch(xyz, r2, centres, out):
    for b in range(xyz.shape[0]):
        _ball(xyz[b], centres[b], r2, out[b])


def farthest_point_sample(xyz: np.ndarray, npoint: int) -> np.ndarray:
    """Compiled ``lidarcap.pointnet2.farthest_point_sample``: (B, N, 3) float32 -> (B, npoint) int64."""
    xyz = np.ascontiguousarray(xyz, dtype=np.float32)
    out = np.empty((xyz.shape[0], npoint), np.int64)
    over_frames(_fps_batch, [xyz, out], (npoint,))
    return out


def ball_query(radius: float, nsample: int, xyz: np.ndarray, centres: np.ndarray) -> np.ndarray:
    """Compiled ``lidarcap.pointnet2.ball_query``: (B, S, nsample) int64 neighbour indices."""
    xyz = np.ascontiguousarray(xyz, dtype=np.float32)
    centres = np.ascontiguousarray(centres, dtype=np.float32)
    out = np.empty((xyz.shape[0], centres.shape[1], nsample), np.int64)
    over_frames(_ball_batch, [xyz, centres, out], (squared_radius(radius),))
    return out


# --- Repeated points grouped once -------------------------------------------------------------
# The 512-point fill repeats a sparse person's returns in place (a 91-return frame holds each
# point 5-6 times), so most of PointNet++'s grouped rows are copies: equal centres have equal
# balls, and a ball lists each repeated neighbour several times. The plan below lists each
# distinct (centre, neighbour) pair once with its multiplicity, which is what the shared MLPs'
# BatchNorm statistics weigh it by and what max pooling ignores: the encoder's output is the
# dense one up to float rounding, for a fraction of the rows (docs/LIDARCAP.md).


@njit(cache=True, nogil=True)
def _canonical(xyz: np.ndarray, out: np.ndarray) -> None:
    """out[j] = the first index of a point bit-equal to xyz[j] (sorted by x, equal runs compared)."""
    n = xyz.shape[0]
    order = np.argsort(xyz[:, 0], kind="mergesort")  # stable: runs of equal x keep index order
    i = 0
    while i < n:
        e = i + 1
        while e < n and xyz[order[e], 0] == xyz[order[i], 0]:
            e += 1
        for a in range(i, e):
            out[order[a]] = order[a]
        for a in range(i, e):  # a small run: pairwise compare
            ja = order[a]
            if out[ja] != ja:
                continue
            for b in range(a + 1, e):
                jb = order[b]
                if out[jb] == jb and xyz[ja, 1] == xyz[jb, 1] and xyz[ja, 2] == xyz[jb, 2]:
                    out[jb] = ja
        i = e


@njit(cache=True, nogil=True, inline="always")
def _distinct_pairs(u, ball_row, key, count_u, stamp, cnt, pair_c, pair_n, pair_w, p):
    """Append centre ``u``'s distinct neighbour keys (``key[ball_row[k]]``) at ``p``, each weighted
    by the centre's repeats x the neighbour's repeats in the ball; returns the new end."""
    start = p
    for k in range(ball_row.shape[0]):
        nb = key[ball_row[k]]
        if stamp[nb] != u + 1:  # first time in this ball (stamps are unique per centre)
            stamp[nb] = u + 1
            cnt[nb] = 0
            pair_c[p], pair_n[p] = u, nb
            p += 1
        cnt[nb] += 1
    for q in range(start, p):
        pair_w[q] = count_u * cnt[pair_n[q]]
    return p


@njit(cache=True, nogil=True)
def _plan_frame(xyz, fps1, ball1, fps2, ball2, u1_point, p1, p1_w, u2_row, u2_w, p2, p2_w, sizes):
    n = xyz.shape[0]
    canon = np.empty(n, np.int64)
    _canonical(xyz, canon)
    # level 1: the centres keyed by their canonical point; level 2: by their level-1 unique id
    lc, nu = _level(canon[fps1], n, ball1, canon, u1_point, p1, p1_w, sizes[0:2])
    _level(lc[fps2], nu, ball2, lc, u2_row, p2, p2_w, sizes[2:4], u2_w)


@njit(cache=True, nogil=True)
def _level(keys, n_keys, ball, nb_key, unique_key, pairs, pair_w, sizes, unique_w=None):
    """One level's distinct centres (``unique_key``: their key, ``unique_w``: their repeats) and
    distinct (centre, neighbour key) pairs; returns each centre's unique id and the unique count."""
    s_count = keys.shape[0]
    uid = np.full(n_keys, -1, np.int64)
    first = np.empty(s_count, np.int64)
    count = np.zeros(s_count, np.float32)
    ids = np.empty(s_count, np.int64)
    nu = 0
    for s in range(s_count):
        k = keys[s]
        if uid[k] < 0:
            uid[k], unique_key[nu], first[nu] = nu, k, s
            nu += 1
        ids[s] = uid[k]
        count[ids[s]] += 1.0
    stamp, cnt = np.zeros(n_keys, np.int64), np.zeros(n_keys, np.int64)
    p = 0
    for u in range(nu):
        p = _distinct_pairs(u, ball[first[u]], nb_key, count[u], stamp, cnt, pairs[0], pairs[1], pair_w, p)
    if unique_w is not None:
        unique_w[:nu] = count[:nu]
    sizes[0], sizes[1] = nu, p
    return ids, nu


@njit(cache=True, nogil=True)
def _plan_frames(points, fps1, ball1, fps2, ball2, u1_point, p1, p1_w, u2_row, u2_w, p2, p2_w, sizes):
    for f in range(points.shape[0]):
        _plan_frame(points[f], fps1[f], ball1[f], fps2[f], ball2[f], u1_point[f], p1[f], p1_w[f],
                    u2_row[f], u2_w[f], p2[f], p2_w[f], sizes[f])


def _compact(a: np.ndarray, n: np.ndarray, offset: np.ndarray | None) -> np.ndarray:
    """Rows' first n[f] entries of a (F, M, ...) concatenated, plus offset[f] (global ids)."""
    keep = np.arange(a.shape[1])[None, :] < n[:, None]
    shifted = a if offset is None else a + offset.reshape(-1, *([1] * (a.ndim - 1)))
    return shifted[keep]


def dedupe_plan(points: np.ndarray, groups: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Distinct grouped rows of frames (F, N, 3) float32 with their ``group_frames`` indices.

    Global row ids over the batch (int64 unless said):
    ``u1_point`` (U1,) flat point index (f N + j) of each distinct level-1 centre;
    ``p1_centre``, ``p1_point`` (P1,) each distinct level-1 pair's centre (a U1 row) and
    neighbour (a flat point index), ``p1_weight`` (P1,) float32 its repeats among the dense
    S1 x K1 rows; ``u2_row`` (U2,) the U1 row of each distinct level-2 centre, ``u2_weight`` its
    repeats among the S2 centres, ``u2_frame`` its frame; ``p2_centre`` (a U2 row), ``p2_point``
    (a U1 row), ``p2_weight`` likewise for level 2.
    """
    pts = np.ascontiguousarray(points, dtype=np.float32)
    f, n = pts.shape[:2]
    g = {k: np.ascontiguousarray(groups[k], dtype=np.int64) for k in GROUP_KEYS}
    s1, k1 = g["ball1"].shape[1:]
    s2, k2 = g["ball2"].shape[1:]
    u1_point = np.empty((f, s1), np.int64)
    p1, p1_w = np.empty((f, 2, s1 * k1), np.int64), np.empty((f, s1 * k1), np.float32)
    u2_row, u2_w = np.empty((f, s2), np.int64), np.empty((f, s2), np.float32)
    p2, p2_w = np.empty((f, 2, s2 * k2), np.int64), np.empty((f, s2 * k2), np.float32)
    sizes = np.zeros((f, 4), np.int64)
    if f:
        over_frames(_plan_frames, [pts, g["fps1"], g["ball1"], g["fps2"], g["ball2"], u1_point, p1, p1_w, u2_row, u2_w,
                                   p2, p2_w, sizes], ())  # fmt: skip
    nu1, np1, nu2, np2 = sizes.T
    off1 = np.concatenate([[0], np.cumsum(nu1)[:-1]])
    off2 = np.concatenate([[0], np.cumsum(nu2)[:-1]])
    frame_n = np.arange(f) * n
    return {
        "u1_point": _compact(u1_point, nu1, frame_n),
        "p1_centre": _compact(p1[:, 0], np1, off1), "p1_point": _compact(p1[:, 1], np1, frame_n),
        "p1_weight": _compact(p1_w, np1, None),
        "u2_row": _compact(u2_row, nu2, off1), "u2_weight": _compact(u2_w, nu2, None),
        "u2_frame": np.repeat(np.arange(f), nu2),
        "p2_centre": _compact(p2[:, 0], np2, off2), "p2_point": _compact(p2[:, 1], np2, off1),
        "p2_weight": _compact(p2_w, np2, None),
    }  # fmt: skip

