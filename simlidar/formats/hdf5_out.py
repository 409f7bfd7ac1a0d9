"""New HDF5 files written atomically, and closed safely when writing them fails.

HDF5 keeps metadata in memory and writes it when the file closes. After a failed write (a full
disk: h5py's ``OSError`` ENOSPC) that closing flush fails too; the file stays open inside the
library, and freeing any of its datasets afterwards crashes the process (a segmentation fault in
``H5D_close``). :func:`discard` empties the temporary file first (``os.truncate`` frees its bytes),
so the flush finds room and the file closes; its caller then removes it.
"""

from __future__ import annotations

import contextlib
import os
from pathlib import Path
from typing import Iterator

import h5py

from simlidar.atomic import atomic_path


def discard(f: h5py.File, path: str | os.PathLike) -> None:
    """Close ``f`` (open for writing at ``path``, about to be removed) whatever its writes left:
    ``path`` is emptied first so HDF5's closing flush has room; what closing still raises is
    dropped (the file is being thrown away)."""
    with contextlib.suppress(OSError):
        os.truncate(path, 0)
    with contextlib.suppress(Exception):
        f.close()


@contextlib.contextmanager
def hdf5_atomic(final: str | os.PathLike, suffix: str | None = None, **kwargs) -> Iterator[h5py.File]:
    """A new HDF5 file (``h5py.File`` keyword arguments ``kwargs``) under a temporary name,
    renamed to ``final`` once closed (``simlidar.atomic.atomic_path``); on any failure, closing
    included, it is discarded and removed, and the error raised."""
    with atomic_path(Path(final), suffix=suffix) as tmp:
        f = h5py.File(tmp, "w", **kwargs)
        try:
            yield f
            f.close()
        except BaseException:
            discard(f, tmp)
            raise
