"""``load_body``: the open body (default), the open child body, or a real SMPL .pkl/.npz file."""

from __future__ import annotations

import functools
import os
from pathlib import Path

import torch

from simlidar.body.arrays import BodyArrays, from_smpl_dict, read_smpl_npz
from simlidar.body.model import BodyModel
from simlidar.body.smpl_pickle import read_smpl_pickle
from simlidar.errors import fail

DATA_DIR = Path(__file__).parent / "data"
BUILTIN_BODIES = {"open": "open_body.npz", "open-child": "open_child.npz"}


def builtin_path(name: str) -> Path:
    """Path of a built-in body file ("open", "open-child")."""
    return DATA_DIR / BUILTIN_BODIES[name]


@functools.lru_cache(maxsize=8)
def _read_cached(path: str, mtime_ns: int) -> BodyArrays:
    p = Path(path)
    if p.suffix == ".npz":
        return read_smpl_npz(p)

    return from_smpl_dict(read_smpl_pickle(p), str(p))


def read_body_arrays(name_or_path: str | os.PathLike = "open") -> BodyArrays:
    """Read (cached) the arrays of a named built-in body or of an SMPL-format file."""
    key = str(name_or_path)
    if key in BUILTIN_BODIES:
        path = builtin_path(key)
        if not path.exists():
            raise fail(str(path), None, f"the built body file for {key!r} (run `simlidar body build`)")
    else:
        path = Path(key)
        if path.suffix not in (".pkl", ".npz"):
            raise fail(key, None, f"a body name {sorted(BUILTIN_BODIES)} or an SMPL .pkl/.npz path")
        if not path.is_file():
            raise fail(key, None, "an existing SMPL model file")
    return _read_cached(str(path.resolve()), path.stat().st_mtime_ns)


def load_body(
    name_or_path: str | os.PathLike = "open", device: torch.device | str | None = None, dtype: torch.dtype = torch.float32
) -> BodyModel:
    """Load an SMPL-format body model as a torch module (see ``BodyModel``).

    ``name_or_path``: "open" (the default open body, adults), "open-child" (children), or a path
    to an official SMPL/SMPL-H ``.pkl`` (read without chumpy, nothing executed) or an ``.npz``
    conversion with the official key names.
    """
    return BodyModel(read_body_arrays(name_or_path), device=device, dtype=dtype)
