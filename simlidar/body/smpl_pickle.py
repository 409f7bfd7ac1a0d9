"""Read official SMPL / SMPL-H ``.pkl`` model files safely: no chumpy, nothing from the file executed.

A pickle is a program. ``RestrictedUnpickler.find_class`` lets it name only numpy's array,
dtype and scalar reconstructors, a few inert builtins, and placeholders for chumpy objects and
scipy sparse matrices; the placeholders just keep their pickled state, from which plain arrays
are extracted afterwards. Any other global (``os.system``, ``builtins.eval``, ...) is refused
with a SimlidarError naming the file and the global.
"""

from __future__ import annotations

import pickle
from pathlib import Path

import numpy as np
import scipy.sparse

try:  # numpy >= 2 (numpy.core is a deprecated alias of the same objects)
    from numpy._core import multiarray as _multiarray
except ImportError:  # numpy 1.x
    from numpy.core import multiarray as _multiarray

from simlidar.errors import fail

_NUMPY_MODULES = ("numpy.core.multiarray", "numpy._core.multiarray")
_NUMPY_GLOBALS = {"_reconstruct", "scalar"}
_SAFE_BUILTINS = {t.__name__: t for t in (set, frozenset, object, list, dict, tuple, slice, complex, bytearray)}
_SPARSE_NAMES = {"csc_matrix", "csr_matrix", "coo_matrix"}


class PickledObject:
    """Stand-in for a chumpy or scipy.sparse object: remembers its class name and pickled state."""

    qualname = "?"

    def __init__(self, *args, **kwargs):
        self.args = args

    def __setstate__(self, state):
        if isinstance(state, tuple) and len(state) == 2:  # (dict state, slot state)
            state = {**(state[0] or {}), **(state[1] or {})}
        self.state = state


def _placeholder(module: str, name: str) -> type:
    return type(name, (PickledObject,), {"qualname": f"{module}.{name}"})


def _safe_reconstructor(cls, base, state):
    """copyreg._reconstructor, limited to our placeholders and plain ``object``."""
    if not (isinstance(cls, type) and issubclass(cls, PickledObject)) or base is not object:
        raise pickle.UnpicklingError(f"copyreg._reconstructor of {cls!r}")
    return cls()


def _latin1_bytes(text: str, encoding: str = "latin1") -> bytes:
    """``_codecs.encode`` as protocol-0/1 pickles use it for bytes, limited to latin-1 text."""
    if not isinstance(text, str) or encoding not in ("latin1", "latin-1"):
        raise pickle.UnpicklingError(f"_codecs.encode with {encoding!r}")
    return text.encode("latin1")


class RestrictedUnpickler(pickle.Unpickler):
    def find_class(self, module: str, name: str):
        if module in _NUMPY_MODULES and name in _NUMPY_GLOBALS:
            return getattr(_multiarray, name)
        if module == "numpy" and name in ("ndarray", "dtype"):
            return getattr(np, name)
        if module in ("builtins", "__builtin__") and name in _SAFE_BUILTINS:
            return _SAFE_BUILTINS[name]
        if module == "_codecs" and name == "encode":
            return _latin1_bytes
        if module in ("copy_reg", "copyreg") and name == "_reconstructor":
            return _safe_reconstructor
        if module == "chumpy" or module.startswith("chumpy."):
            return _placeholder(module, name)
        if module.startswith("scipy.sparse") and name in _SPARSE_NAMES:
            return _placeholder(module, name)
        raise pickle.UnpicklingError(f"refused global {module}.{name}")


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
    try:
        with open(path, "rb") as f:
            data = RestrictedUnpickler(f, encoding="latin1").load()
    except pickle.UnpicklingError as e:
        raise fail(str(path), None, f"an SMPL model pickle of arrays only ({e})") from e
    except (EOFError, ValueError, TypeError, AttributeError, IndexError) as e:
        raise fail(str(path), None, f"a complete, readable SMPL model pickle ({type(e).__name__}: {e})") from e
    if not isinstance(data, dict):
        raise fail(str(path), None, f"a pickled dict of model arrays (got {type(data).__name__})")
    return {str(k): _to_array(v, str(path), str(k)) for k, v in data.items()}
