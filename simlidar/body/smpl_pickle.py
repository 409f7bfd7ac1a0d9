"""Read official SMPL / SMPL-H ``.pkl`` model files safely: no chumpy, nothing from the file executed.

A pickle is a program. ``SmplUnpickler`` (``simlidar.safe_pickle``'s restricted
unpickler) lets it name only numpy's array, dtype and scalar reconstructors, a few inert builtins,
and placeholders for chumpy objects and scipy sparse matrices; the placeholders just keep their
pickled state, from which plain arrays are extracted afterwards. Any other global (``os.system``, ``builtins.eval``, ...) is refused
with a SimlidarError naming the file and the global.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import scipy.sparse

from simlidar.errors import fail
from simlidar.safe_pickle import PickledObject, RestrictedUnpickler, load_pickle, placeholder

_SPARSE_NAMES = {"csc_matrix", "csr_matrix", "coo_matrix"}


class SmplUnpickler(RestrictedUnpickler):
    """The restricted unpickler, plus placeholders for chumpy objects and scipy.sparse matrices."""

    def extra_global(self, module: str, name: str) -> type | None:
        if module == "chumpy" or module.startswith("chumpy."):
            return placeholder(module, name)
        if module.startswith("scipy.sparse") and name in _SPARSE_NAMES:
            return placeholder(module, name)
        return None


def _to_array(obj, source: str, key: str):
    """Replace placeholders by plain numpy / scipy.sparse values."""
    if not isinstance(obj, PickledObject):
        return obj
    st = obj.state if isinstance(getattr(obj, "state", None), dict) else {}
    if obj.__class__.__name__ in _SPARSE_NAMES:
        try:
            cls = getattr(scipy.sparse, obj.__class__.__name__)
            shape = tuple(st.get("_shape", st.get("shape")))
            if obj.__class__.__name__ == "coo_matrix":
                return cls((st["data"], (st["row"], st["col"])), shape=shape)
            return cls((st["data"], st["indices"], st["indptr"]), shape=shape)
        except (KeyError, TypeError, ValueError) as e:
            raise fail(source, key, f"a readable sparse matrix ({obj.qualname})") from e
    for attr in ("x", "a"):  # chumpy: Ch keeps its value in x; simple reorderings wrap a
        if attr in st:
            val = _to_array(st[attr], source, key)
            if isinstance(val, np.ndarray) or scipy.sparse.issparse(val):
                return val
    raise fail(source, key, f"a chumpy object holding a plain array (got {obj.qualname})")


def read_smpl_pickle(path: Path) -> dict:
    """Load an SMPL-format .pkl into a dict of numpy arrays / scipy.sparse matrices (latin1)."""
    data = load_pickle(path, "SMPL model pickle", SmplUnpickler)
    if not isinstance(data, dict):
        raise fail(str(path), None, f"a pickled dict of model arrays (got {type(data).__name__})")
    return {str(k): _to_array(v, str(path), str(k)) for k, v in data.items()}
