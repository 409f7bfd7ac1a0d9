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
    for i in range(x.shape[0]):
        for ch in range(x.shape[1]):
            if y[i, ch] > 0:
                d = np.float64(dy[i, ch])
                out[0, ch] += d
                out[1, ch] += d * (np.float64(x[i, ch]) - mean[ch]) * inv[ch]


def bn_relu_grad_sums(dy: np.ndarray, y: np.ndarray, x: np.ndarray, mean: np.ndarray, inv: np.ndarray) -> np.ndarray:
    """(2, C) float64: sum of dz and of dz xhat, with dz = dy where y > 0 (the ReLU) and
    xhat = (x - mean) inv."""
    return _chunked_sums(_grad_sums, (dy, y, x), (mean, inv))


@njit(cache=True, nogil=True)
def _grad_input(dy, y, x, w, mean, inv, gamma, sum_dz, sum_dzx, n, dx):
    for i in range(x.shape[0]):
        f = w[i] / n
        for ch in range(x.shape[1]):
            xhat = (x[i, ch] - mean[ch]) * inv[ch]
            dz = dy[i, ch] if y[i, ch] > 0 else 0
            dx[i, ch] = gamma[ch] * inv[ch] * (dz - f * (sum_dz[ch] + xhat * sum_dzx[ch]))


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
