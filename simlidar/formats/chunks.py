"""Appending to a compressed 1-D HDF5 dataset with its chunks compressed on threads.

HDF5 compresses a chunk when it leaves the chunk cache, in the calling thread, with the GIL held:
for a sequence file's points that is most of the cost of writing it. ``ChunkStream`` applies the
dataset's own filters itself — HDF5's shuffle (the chunk's bytes regrouped by byte position)
then deflate at the dataset's level, with the zlib h5py's HDF5 is built on, whose ``compress``
releases the GIL — one whole chunk at a time on a thread pool, and writes the results in order
with ``write_direct_chunk``. A reader sees the same filters and the same values; the last chunk,
partial, is padded with the fill value (0) as HDF5 pads it; a chunk deflate cannot shrink is
stored deflated all the same, as HDF5 stores it.
"""

from __future__ import annotations

import zlib
from collections import deque
from concurrent.futures import Executor

import h5py
import numpy as np

MAX_PENDING = 16  # chunks of one dataset handed over and not yet written


def shuffled(chunk: np.ndarray) -> bytes:
    """HDF5's shuffle filter: byte k of every element, for k = 0 .. itemsize - 1, in turn."""
    if chunk.itemsize == 1:
        return chunk.tobytes()
    return chunk.view(np.uint8).reshape(-1, chunk.itemsize).T.tobytes()


def encoded(chunk: np.ndarray, level: int) -> bytes:
    """The stored bytes of one whole chunk under shuffle + deflate ``level``."""
    return zlib.compress(shuffled(chunk), level)


class ChunkStream:
    """Appends values to the resizable 1-D dataset ``ds`` (chunked, ``shuffle=True``,
    ``compression="gzip"``), compressing each whole chunk on ``pool``; ``close`` writes the rest.
    Only the calling thread touches the file."""

    def __init__(self, ds: h5py.Dataset, pool: Executor):
        filters = ds.id.get_create_plist()
        names = [filters.get_filter(i)[0] for i in range(filters.get_nfilters())]
        if names != [h5py.h5z.FILTER_SHUFFLE, h5py.h5z.FILTER_DEFLATE] or ds.ndim != 1:
            raise ValueError(f"{ds.name}: a ChunkStream needs a 1-D dataset with shuffle then gzip")
        self.ds, self.pool = ds, pool
        self.level = int(ds.compression_opts)
        self.chunk = int(ds.chunks[0])
        self.size = int(ds.shape[0])
        if self.size % self.chunk:
            raise ValueError(f"{ds.name}: a ChunkStream appends after whole chunks only")
        self.tail = np.zeros(0, ds.dtype)  # values after the last whole chunk, not yet handed over
        self.pending: deque = deque()  # (offset, future of its bytes), in file order

    def append(self, values: np.ndarray) -> None:
        values = np.asarray(values, dtype=self.ds.dtype)
        data = np.concatenate([self.tail, values]) if len(self.tail) else values
        start = self.size - len(self.tail)
        whole = len(data) // self.chunk * self.chunk
        for a in range(0, whole, self.chunk):
            self.pending.append((start + a, self.pool.submit(encoded, np.ascontiguousarray(data[a : a + self.chunk]), self.level)))
        self.tail = data[whole:].copy()
        self.size += len(values)
        self.ds.resize((self.size,))
        self._write(wait=False)
        while len(self.pending) > MAX_PENDING:  # memory stays flat when compressing lags behind
            self._write_oldest()

    def close(self) -> None:
        """Hand over the last, partial chunk and write every chunk still pending."""
        if len(self.tail):
            last = np.zeros(self.chunk, self.ds.dtype)
            last[: len(self.tail)] = self.tail
            self.pending.append((self.size - len(self.tail), self.pool.submit(encoded, last, self.level)))
            self.tail = self.tail[:0]
        self._write(wait=True)

    def _write(self, wait: bool) -> None:
        while self.pending and (wait or self.pending[0][1].done()):
            self._write_oldest()

    def _write_oldest(self) -> None:
        offset, job = self.pending.popleft()
        self.ds.id.write_direct_chunk((offset,), job.result())
