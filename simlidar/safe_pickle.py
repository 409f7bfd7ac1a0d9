"""Read pickles from outside safely: nothing in the file is executed.

A pickle is a program: every global it names is called. ``RestrictedUnpickler.find_class`` lets a
file name only numpy's array (``_reconstruct``, protocol 5's ``_frombuffer``), dtype and scalar reconstructors, inert builtin containers and
``_codecs.encode`` limited to latin-1 (how protocol-0/1 pickles spell bytes); a subclass may allow
more through ``extra_global`` (SMPL files: placeholders for chumpy and scipy.sparse objects,
``simlidar.body.smpl_pickle``). Any other global (``os.system``, ``builtins.eval``, ...) is refused.
"""

from __future__ import annotations

import pickle
from pathlib import Path
from typing import Any

import numpy as np

try:  # numpy >= 2 (numpy.core is a deprecated alias of the same objects)
    from numpy._core import multiarray as _multiarray
    from numpy._core.numeric import _frombuffer
except ImportError:  # numpy 1.x
    from numpy.core import multiarray as _multiarray
    from numpy.core.numeric import _frombuffer

from simlidar.errors import fail

_NUMPY_MODULES = ("numpy.core.multiarray", "numpy._core.multiarray")
_NUMPY_GLOBALS = {"_reconstruct", "scalar"}
_NUMERIC_MODULES = ("numpy.core.numeric", "numpy._core.numeric")  # _frombuffer: protocol-5 arrays (bytes -> array)
_SAFE_BUILTINS = {t.__name__: t for t in (set, frozenset, object, list, dict, tuple, slice, complex, bytearray)}
MAX_PICKLE_BYTES = 512 * 1024 * 1024  # an info or model pickle is far smaller; a bigger file is refused before reading


class PickledObject:
    """Stand-in for an object of a class the reader does not import: keeps its class name
    (``qualname``), constructor arguments (``args``) and pickled state (``state``)."""

    qualname = "?"

    def __init__(self, *args, **kwargs):
        self.args = args

    def __setstate__(self, state):
        if isinstance(state, tuple) and len(state) == 2:  # (dict state, slot state)
            state = {**(state[0] or {}), **(state[1] or {})}
        self.state = state


def placeholder(module: str, name: str) -> type:
    """A fresh ``PickledObject`` subclass named ``name`` standing in for ``module.name``."""
    return type(name, (PickledObject,), {"qualname": f"{module}.{name}"})


def _safe_reconstructor(cls, base, state):
    """copyreg._reconstructor, limited to placeholders and plain ``object``."""
    if not (isinstance(cls, type) and issubclass(cls, PickledObject)) or base is not object:
        raise pickle.UnpicklingError(f"copyreg._reconstructor of {cls!r}")
    return cls()


def _latin1_bytes(text: str, encoding: str = "latin1") -> bytes:
    """``_codecs.encode`` as protocol-0/1 pickles use it for bytes, limited to latin-1 text."""
    if not isinstance(text, str) or encoding not in ("latin1", "latin-1"):
        raise pickle.UnpicklingError(f"_codecs.encode with {encoding!r}")
    return text.encode("latin1")


class RestrictedUnpickler(pickle.Unpickler):
    """An unpickler that constructs only numpy arrays, dtypes and scalars and builtin containers
    (plus whatever ``extra_global`` allows); any other global raises ``pickle.UnpicklingError``."""

    def extra_global(self, module: str, name: str) -> Any | None:
        """A subclass's further allowed globals: the object for ``module.name``, or None to refuse."""
        return None

    def find_class(self, module: str, name: str):
        if module in _NUMPY_MODULES and name in _NUMPY_GLOBALS:
            return getattr(_multiarray, name)
        if module in _NUMERIC_MODULES and name == "_frombuffer":
            return _frombuffer
        if module == "numpy" and name in ("ndarray", "dtype"):
            return getattr(np, name)
        if module in ("builtins", "__builtin__") and name in _SAFE_BUILTINS:
            return _SAFE_BUILTINS[name]
        if module == "_codecs" and name == "encode":
            return _latin1_bytes
        if module in ("copy_reg", "copyreg") and name == "_reconstructor":
            return _safe_reconstructor
        allowed = self.extra_global(module, name)
        if allowed is None:
            raise pickle.UnpicklingError(f"refused global {module}.{name}")
        return allowed


def load_pickle(path: str | Path, what: str, unpickler: type[RestrictedUnpickler] = RestrictedUnpickler) -> Any:
    """Load ``path`` with a restricted unpickler (latin1 for Python 2 strings). A refused global,
    a truncated or malformed file is a one-line SimlidarError naming the file and ``what`` it should be."""
    path = Path(path)
    try:
        size = path.stat().st_size
    except OSError as e:
        raise fail(str(path), None, f"a readable {what} ({e.__class__.__name__})") from None
    if size > MAX_PICKLE_BYTES:
        raise fail(str(path), None, f"a {what} of at most {MAX_PICKLE_BYTES >> 20} MiB (it has {size >> 20} MiB)")
    try:
        with open(path, "rb") as f:
            return unpickler(f, encoding="latin1").load()
    except pickle.UnpicklingError as e:
        raise fail(str(path), None, f"a {what} of arrays only ({e})") from e
    except (EOFError, ValueError, TypeError, AttributeError, IndexError, KeyError, MemoryError) as e:
        raise fail(str(path), None, f"a complete, readable {what} ({type(e).__name__}: {e})") from e
