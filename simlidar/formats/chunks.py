"""Appending to a compressed 1-D HDF5 dataset with its chunks compressed on threads.

HDF5 compresses a chunk when it leaves the chunk cache, in the calling thread, with the GIL held,
through zlib: for a sequence file's points that was most of the cost of writing it.
``ChunkStream`` applies the dataset's filters itself — HDF5's shuffle (the chunk's bytes regrouped
by byte position), then deflate in the zlib format HDF5's deflate filter reads — one whole chunk
at a time on a thread pool, and writes the results in order with ``write_direct_chunk`` — in an
order that depends only on the appends, never on which thread finished first, so that the file's
bytes (where HDF5 places each chunk) are the same in every run. The
deflate is ISA-L's (``isal``, level ``ISAL_LEVEL``): about 7x zlib's level 1 on these chunks for
the same size (measured on a drive-by's points: 85 vs 625 ms, 26.3 vs 26.0 MB). Any HDF5 reader
decodes the chunks with its own zlib (the stream is standard deflate); the values are the same,
the compressed bytes are not zlib's. The last chunk, partial, is padded with the fill value (0)
as HDF5 pads it.
"""

from __future__ import annotations

from collections import deque
from concurrent.futures import Executor

import h5py
import numpy as np
from isal import isal_zlib

ISAL_LEVEL = 2  # ISA-L's levels are 0-3; 2 compresses these chunks as zlib's level 1 does
MAX_PENDING = 16  # chunks of one dataset handed over and not yet written


def shuffled(chunk: np.ndarray) -> bytes:
    """HDF5's shuffle filter: byte k of every element, for k = 0 .. itemsize - 1, in turn."""
    if chunk.itemsize == 1:
        return chunk.tobytes()
    return chunk.view(np.uint8).reshape(-1, chunk.itemsize).T.tobytes()


def encoded(chunk: np.ndarray) -> bytes:
    """The stored bytes of one whole chunk under shuffle + deflate (zlib format)."""
    return isal_zlib.compress(shuffled(chunk), ISAL_LEVEL)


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
            self.pending.append((start + a, self.pool.submit(encoded, np.ascontiguousarray(data[a : a + self.chunk]))))
        self.tail = data[whole:].copy()
        self.size += len(values)
        self.ds.resize((self.size,))
        # Written when more than MAX_PENDING wait, never as soon as one is done: HDF5 places a chunk
        # where the file ends when it is written, so writing in completion order would lay the
        # datasets' chunks out in the threads' timing (the same values, other file bytes).
        while len(self.pending) > MAX_PENDING:  # memory stays flat when compressing lags behind
            self._write_oldest()

    def close(self) -> None:
        """Hand over the last, partial chunk and write every chunk still pending."""
        if len(self.tail):
            last = np.zeros(self.chunk, self.ds.dtype)
            last[: len(self.tail)] = self.tail
            self.pending.append((self.size - len(self.tail), self.pool.submit(encoded, last)))
            self.tail = self.tail[:0]
        while self.pending:
            self._write_oldest()

    def drop(self) -> None:
        """Forget the chunks handed over and not yet written (the file is being thrown away)."""
        self.pending.clear()
        self.tail = self.tail[:0]

    def _write_oldest(self) -> None:
        offset, job = self.pending.popleft()
        self.ds.id.write_direct_chunk((offset,), job.result())
