"""The points' chunks compressed on threads (``simlidar.formats.chunks``) are what HDF5 itself
stores: the same values read back, and chunk for chunk the same bytes once inflated as those
h5py's own filter pipeline (shuffle then zlib's deflate) stores for the same appends — HDF5's
shuffle, padding and chunking — at about the same size, whatever the pool's thread count."""

from __future__ import annotations

import zlib
from concurrent.futures import ThreadPoolExecutor

import h5py
import numpy as np
import pytest

from simlidar.formats.chunks import ChunkStream

CHUNK = 4096


def _stored(path, name: str) -> list[tuple[int, bytes]]:
    with h5py.File(path, "r") as f:
        ds = f[name]
        return [ds.id.read_direct_chunk((i * CHUNK,)) for i in range(ds.id.get_num_chunks())]


def _data(dtype: str, n: int, rng) -> np.ndarray:
    if dtype == "float32":  # noisy mantissas, as ranges and coordinates
        return (rng.normal(0, 20, n)).astype(np.float32)
    if dtype == "uint8-random":  # deflate cannot shrink it: stored deflated all the same
        return rng.integers(0, 256, n).astype(np.uint8)
    return np.repeat(rng.integers(-300, 300, n // 50 + 1), 50)[:n].astype(dtype)  # runs, as labels


@pytest.mark.parametrize("dtype", ["float32", "int16", "int32", "uint8-random"])
@pytest.mark.parametrize("workers", [1, 3])
def test_chunks_compressed_on_threads_are_what_hdf5_stores(tmp_path, dtype, workers):
    rng = np.random.default_rng(7)
    values = _data(dtype, 5 * CHUNK + 1234, rng)
    pieces = np.split(values, [1000, 1000, 9000, 17000, 21000])  # appends that cut chunks anywhere, one empty
    ours, theirs = tmp_path / "ours.h5", tmp_path / "theirs.h5"
    kw = dict(shape=(0,), maxshape=(None,), dtype=values.dtype, chunks=(CHUNK,), compression="gzip", compression_opts=1,
              shuffle=True, track_times=False)
    with h5py.File(ours, "w") as f, ThreadPoolExecutor(workers) as pool:
        stream = ChunkStream(f.create_dataset("v", **kw), pool)
        for p in pieces:
            stream.append(p)
        stream.close()
    with h5py.File(theirs, "w") as f:  # HDF5's own filter pipeline, the same appends
        ds = f.create_dataset("v", **kw)
        for p in pieces:
            n = ds.shape[0]
            ds.resize((n + len(p),))
            ds[n:] = p
    with h5py.File(ours, "r") as f:
        np.testing.assert_array_equal(f["v"][()], values)
    a, b = _stored(ours, "v"), _stored(theirs, "v")
    assert [m for m, _ in a] == [m for m, _ in b] == [0] * len(b)
    assert [zlib.decompress(x) for _, x in a] == [zlib.decompress(x) for _, x in b]
    size_a, size_b = sum(len(x) for _, x in a), sum(len(x) for _, x in b)
    assert size_a <= 1.1 * size_b, (size_a, size_b)


def test_a_stream_refuses_a_dataset_without_the_filters(tmp_path):
    with h5py.File(tmp_path / "x.h5", "w") as f, ThreadPoolExecutor(1) as pool:
        ds = f.create_dataset("v", shape=(0,), maxshape=(None,), dtype="f4", chunks=(CHUNK,), compression="gzip")
        with pytest.raises(ValueError, match="shuffle then gzip"):
            ChunkStream(ds, pool)
