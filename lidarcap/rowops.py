"""Compiled kernels for PointNet++ on distinct rows (``lidarcap.pointnet2``, CPU).

Rows (R, C) stand for ``w`` (R,) dense grouped positions each (``lidarcap.grouping.dedupe_plan``).
BatchNorm + ReLU in training mode with weighted batch statistics, forward and backward, each in
two passes over the rows (float64 accumulators); the per-segment argmax of max pooling. Each
kernel releases the GIL and runs on ``simlidar.parallel``'s threads over row chunks; float32 or
float64 rows. Sums are taken over fixed chunks of ``_CHUNK`` rows and added in chunk order, so
they do not depend on the thread count.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from simlidar.parallel import runs, thread_map

_CHUNK = 16384  # rows per partial sum


def _chunked_sums(kernel, rows: tuple, fixed: tuple = ()) -> np.ndarray:
    """(2, C) float64: ``kernel(*(r[c] for r in rows), *fixed, out)`` summed over fixed chunks c of
    rows, in chunk order."""
    n, c = rows[0].shape
    if n == 0:
        return np.zeros((2, c))

    def part(chunk):
        out = np.zeros((2, c))
        kernel(*(r[chunk] for r in rows), *fixed, out)
        return out

    return np.sum(thread_map(part, runs(n, -(-n // _CHUNK))), axis=0)


@njit(cache=True, nogil=True)
def _stats(x, w, out):
    for i in range(x.shape[0]):
        wi = np.float64(w[i])
        for ch in range(x.shape[1]):
            v = np.float64(x[i, ch])
            out[0, ch] += wi * v
            out[1, ch] += wi * v * v


def bn_stats(x: np.ndarray, w: np.ndarray) -> np.ndarray:
    """(2, C) float64: sum_r w_r x_rc and sum_r w_r x_rc^2."""
    return _chunked_sums(_stats, (x, w))


@njit(cache=True, nogil=True)
def _apply(x, mean, scale, beta, y):
    for i in range(x.shape[0]):
        for ch in range(x.shape[1]):
            v = (x[i, ch] - mean[ch]) * scale[ch] + beta[ch]
            y[i, ch] = v if v > 0 else 0


def bn_relu_apply(x: np.ndarray, mean: np.ndarray, scale: np.ndarray, beta: np.ndarray, y: np.ndarray) -> None:
    """y = max(0, (x - mean) scale + beta), per channel."""
    thread_map(lambda c: _apply(x[c], mean, scale, beta, y[c]), runs(len(x)))


@njit(cache=True, nogil=True)
def _grad_sums(dy, y, x, mean, inv, out):
    c = x.shape[1]
    s0, s1 = np.zeros(c), np.zeros(c)  # local accumulators and a multiply by the mask: vectorised
    for i in range(x.shape[0]):
        dyi, yi, xi = dy[i], y[i], x[i]
        for ch in range(c):
            d = np.float64(dyi[ch]) * (yi[ch] > 0)
            s0[ch] += d
            s1[ch] += d * ((np.float64(xi[ch]) - mean[ch]) * inv[ch])
    out[0] += s0
    out[1] += s1


def bn_relu_grad_sums(dy: np.ndarray, y: np.ndarray, x: np.ndarray, mean: np.ndarray, inv: np.ndarray) -> np.ndarray:
    """(2, C) float64: sum of dz and of dz xhat, with dz = dy where y > 0 (the ReLU) and
    xhat = (x - mean) inv."""
    return _chunked_sums(_grad_sums, (dy, y, x), (mean, inv))


@njit(cache=True, nogil=True)
def _grad_input(dy, y, x, w, mean, inv, gamma, sum_dz, sum_dzx, n, dx):
    scale = gamma * inv
    for i in range(x.shape[0]):
        f = w[i] / n
        dyi, yi, xi, dxi = dy[i], y[i], x[i], dx[i]
        for ch in range(x.shape[1]):
            xhat = (xi[ch] - mean[ch]) * inv[ch]
            dz = np.float64(dyi[ch]) if yi[ch] > 0 else 0.0  # float64, as main's kernel computed it
            dxi[ch] = scale[ch] * (dz - f * (sum_dz[ch] + xhat * sum_dzx[ch]))


def bn_relu_grad_input(dy, y, x, w, mean, inv, gamma, sum_dz, sum_dzx, n, dx) -> None:
    """dx_r = gamma inv (dz_r - w_r / n (sum dz + xhat_r sum dz xhat)) (weighted BatchNorm's
    backward through the ReLU)."""
    thread_map(lambda c: _grad_input(dy[c], y[c], x[c], w[c], mean, inv, gamma, sum_dz, sum_dzx, n, dx[c]),
               runs(len(x)))


@njit(cache=True, nogil=True)
def _segment_argmax(x, offsets, lo, hi, out):
    for s in range(lo, hi):
        a, b = offsets[s], offsets[s + 1]
        for ch in range(x.shape[1]):
            best, arg = x[a, ch], a
            for i in range(a + 1, b):
                if x[i, ch] > best:
                    best, arg = x[i, ch], i
            out[s, ch] = arg


def segment_argmax(x: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """Row index (S, C) of each channel's maximum within each run of rows
    [offsets[s], offsets[s + 1]) of x (R, C) (the first on ties; runs are non-empty)."""
    out = np.empty((len(offsets) - 1, x.shape[1]), np.int64)
    thread_map(lambda c: _segment_argmax(x, offsets, c.start, c.stop, out), runs(len(out)))
    return out


# --- The last BatchNorm + ReLU of a level fused with its max pooling ------------------------------
# Max pooling passes on one row per (segment, channel): the pooled values are computed while the
# rows are normalised (the normalised rows are never stored), and the backward's sums run over the
# S x C maxima instead of the R x C rows; each result is bit for bit what bn_relu_apply,
# segment_argmax and the two backward kernels give on the dense gradient that max pooling scatters.


@njit(cache=True, nogil=True)
def _apply_max(x, offsets, lo, hi, mean, scale, beta, best, arg, at):
    c = x.shape[1]
    for s in range(lo, hi):
        a, b = offsets[s], offsets[s + 1]
        bs, ags, ats, xa = best[s], arg[s], at[s], x[a]
        for ch in range(c):
            v = (xa[ch] - mean[ch]) * scale[ch] + beta[ch]
            bs[ch] = v if v > 0 else np.float32(0)
            ags[ch] = a
            ats[ch] = xa[ch]
        for i in range(a + 1, b):
            xi = x[i]
            for ch in range(c):  # selects, not branches: vectorised
                v = (xi[ch] - mean[ch]) * scale[ch] + beta[ch]
                v = v if v > 0 else np.float32(0)
                more = v > bs[ch]  # strict: the first maximum, as torch.max
                bs[ch] = v if more else bs[ch]
                ags[ch] = i if more else ags[ch]
                ats[ch] = xi[ch] if more else ats[ch]


def bn_relu_segment_max(x: np.ndarray, offsets: np.ndarray, mean: np.ndarray, scale: np.ndarray, beta: np.ndarray
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per run of rows [offsets[s], offsets[s + 1]) of x (R, C): the maximum (S, C) of
    max(0, (x - mean) scale + beta), its row (the first on ties) and x there."""
    s = len(offsets) - 1
    best, arg, at = np.empty((s, x.shape[1]), x.dtype), np.empty((s, x.shape[1]), np.int64), np.empty((s, x.shape[1]), x.dtype)
    thread_map(lambda c: _apply_max(x, offsets, c.start, c.stop, mean, scale, beta, best, arg, at), runs(s))
    return best, arg, at


@njit(cache=True, nogil=True)
def _max_grad_sums(g, best, arg, at, mean, inv, edges, out):
    c = g.shape[1]
    chunk = np.zeros(c, np.int64)
    for s in range(g.shape[0]):
        gs, bs, ags, ats = g[s], best[s], arg[s], at[s]
        for ch in range(c):
            if bs[ch] > 0:
                r = ags[ch]
                k = chunk[ch]  # rows ascend with s per channel: the chunk only moves forward
                while r >= edges[k + 1]:
                    k += 1
                chunk[ch] = k
                d = np.float64(gs[ch])
                out[k, 0, ch] += d
                out[k, 1, ch] += d * ((np.float64(ats[ch]) - mean[ch]) * inv[ch])


def bn_relu_max_grad_sums(g: np.ndarray, best: np.ndarray, arg: np.ndarray, at: np.ndarray, n: int, mean: np.ndarray,
                          inv: np.ndarray) -> np.ndarray:
    """``bn_relu_grad_sums`` over n rows of the dense gradient that max pooling gives (g (S, C) at
    the rows ``arg``, zero elsewhere; ``best``: the maxima, ``at``: the rows' values there): the
    same chunks of rows, in the same order."""
    c = g.shape[1]
    if n == 0:
        return np.zeros((2, c))
    parts = runs(n, -(-n // _CHUNK))
    edges = np.array([p.start for p in parts] + [n], np.int64)
    out = np.zeros((len(parts), 2, c))
    _max_grad_sums(g, best, arg, at, mean, inv, edges, out)
    return np.sum(out, axis=0)


@njit(cache=True, nogil=True)
def _max_grad_input(g, best, arg, x, w, offsets, lo, hi, mean, inv, gamma, sum_dz, sum_dzx, n, dx):
    scale = gamma * inv
    c = x.shape[1]
    for s in range(lo, hi):
        gs, bs, ags = g[s], best[s], arg[s]
        for i in range(offsets[s], offsets[s + 1]):
            f = w[i] / n
            xi, dxi = x[i], dx[i]
            for ch in range(c):
                xhat = (xi[ch] - mean[ch]) * inv[ch]
                dz = np.float64(gs[ch]) if (ags[ch] == i) & (bs[ch] > 0) else 0.0
                dxi[ch] = scale[ch] * (dz - f * (sum_dz[ch] + xhat * sum_dzx[ch]))


def bn_relu_max_grad_input(g, best, arg, x, w, offsets, mean, inv, gamma, sum_dz, sum_dzx, n, dx) -> None:
    """``bn_relu_grad_input`` of the dense gradient that max pooling gives (see
    ``bn_relu_max_grad_sums``), over runs of rows ``offsets``."""
    thread_map(lambda c: _max_grad_input(g, best, arg, x, w, offsets, c.start, c.stop, mean, inv, gamma, sum_dz, sum_dzx,
                                         n, dx), runs(len(offsets) - 1))  # fmt: skip


# --- The grouped rows: a row of per-point values minus a row of per-centre values ---------------


@njit(cache=True, nogil=True)
def _gather_diff(a, b, ia, ib, lo, hi, out):
    for r in range(lo, hi):
        ar, br, o = a[ia[r]], b[ib[r]], out[r]
        for ch in range(out.shape[1]):
            o[ch] = ar[ch] - br[ch]


def gather_diff(a: np.ndarray, b: np.ndarray, ia: np.ndarray, ib: np.ndarray) -> np.ndarray:
    """Rows a[ia] - b[ib] (R, C) of a (Na, C) and b (Nb, C)."""
    out = np.empty((len(ia), a.shape[1]), a.dtype)
    thread_map(lambda c: _gather_diff(a, b, ia, ib, c.start, c.stop, out), runs(len(ia)))
    return out


@njit(cache=True, nogil=True)
def _scatter_rows(d, idx, sign, out):
    for r in range(d.shape[0]):  # in row order: each sum adds its rows as torch's index_add does
        dr, o = d[r], out[idx[r]]
        for ch in range(d.shape[1]):
            o[ch] += sign * dr[ch]


def scatter_diff(d: np.ndarray, ia: np.ndarray, ib: np.ndarray, na: int, nb: int) -> tuple[np.ndarray, np.ndarray]:
    """The gradients (Na, C), (Nb, C) of ``gather_diff`` for the rows' gradient d (R, C): each
    row added at ia and subtracted at ib, in row order (the two on two threads)."""
    c = d.shape[1]
    da, db = np.zeros((na, c), d.dtype), np.zeros((nb, c), d.dtype)
    one = d.dtype.type(1)
    thread_map(lambda job: _scatter_rows(d, *job), [(ia, one, da), (ib, -one, db)])
    return da, db

