"""The points' chunks compressed on threads (``simlidar.formats.chunks``) are what HDF5 itself
stores: the same values read back, and chunk for chunk the same bytes once inflated as those
h5py's own filter pipeline (shuffle then zlib's deflate) stores for the same appends — HDF5's
shuffle, padding and chunking — at about the same size, whatever the pool's thread count."""

from __future__ import annotations

import time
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


class _Shuffled(ThreadPoolExecutor):
    """A pool whose jobs finish in a seeded random order: each sleeps 0-20 ms before it runs."""

    def __init__(self, seed: int):
        super().__init__(4)
        self.rng = np.random.default_rng(seed)

    def submit(self, fn, *args):
        delay = float(self.rng.uniform(0, 0.02))

        def late():
            time.sleep(delay)
            return fn(*args)

        return super().submit(late)


def test_the_file_bytes_do_not_depend_on_which_chunk_finished_first(tmp_path):
    """Three datasets appended in turn, each with many chunks: whatever order the pool's jobs finish
    in, the file is the same bytes (HDF5 places a chunk where the file ends when it is written, so
    the order of the writes is the file's layout)."""
    rng = np.random.default_rng(3)
    columns = {name: _data(dtype, 40 * CHUNK + 77, rng) for name, dtype in
               (("x", "float32"), ("ring", "int16"), ("label", "uint8-random"))}
    files = []
    for seed in (0, 1, 2):
        path = tmp_path / f"{seed}.h5"
        with h5py.File(path, "w", libver=("earliest", "v110"), track_order=False) as f, _Shuffled(seed) as pool:
            streams = {n: ChunkStream(f.create_dataset(n, shape=(0,), maxshape=(None,), dtype=v.dtype, chunks=(CHUNK,),
                                                       compression="gzip", compression_opts=1, shuffle=True,
                                                       track_times=False), pool)
                       for n, v in columns.items()}
            for a in range(0, 40 * CHUNK + 77, 3 * CHUNK + 5):  # appends across chunk boundaries, in turn
                for n, s in streams.items():
                    s.append(columns[n][a : a + 3 * CHUNK + 5])
            for s in streams.values():
                s.close()
        with h5py.File(path, "r") as f:
            assert all(np.array_equal(f[n][:], v) for n, v in columns.items())
        files.append(path.read_bytes())
    assert files[0] == files[1] == files[2]
