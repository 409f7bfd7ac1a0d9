"""Checkpoints: one ``torch.save`` dict written atomically (model, optimiser, scheduler, epoch, config,
mean training pose), and the model rebuilt from one. The official release's ``.pth`` files
(``{"state_dict": Regressor.state_dict()}``) load too (``lidarcap.official``).

A checkpoint is read as data, never as a program: ``torch.load(weights_only=True)``, whose
unpickler builds only tensors, containers (dict, OrderedDict, list, tuple, set), numbers, strings,
booleans and None. Checkpoints this project writes hold nothing else (``plain``); those of earlier
versions stored the mean training pose as a numpy array, which the narrow allow-list
``LEGACY_GLOBALS`` (numpy's array, dtype and scalar rebuilders: numbers only, no code) still reads.
Anything else a file names (``os.system``, any class) is refused with one line naming the file and
the names, before any of it runs, whatever the layout (zip, legacy ``torch.save``, raw pickle).
"""

from __future__ import annotations

import io
import pickletools
import warnings
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import torch

from simlidar.atomic import atomic_path
from simlidar.errors import fail
from lidarcap.model import LiDARCap, ModelConfig
from lidarcap.official import FORMAT as OFFICIAL_FORMAT
from lidarcap.official import is_official, official_checkpoint_state

FORMAT = "lidarcap-checkpoint/1"
# what checkpoints of earlier versions hold beyond torch's defaults: "mean_rotmats" as a numpy
# array (numpy 2 and numpy 1 names) and numpy scalars, of numeric dtypes; each rebuilds numbers from bytes
_NUMERIC_DTYPES = [type(np.dtype(c)) for c in "?bBhHiIlLqQefdFD"]
LEGACY_GLOBALS: list = [
    np._core.multiarray._reconstruct, np.ndarray, np.dtype, np._core.multiarray.scalar, *_NUMERIC_DTYPES,
    (np._core.multiarray._reconstruct, "numpy.core.multiarray._reconstruct"),
    (np._core.multiarray.scalar, "numpy.core.multiarray.scalar"),
]  # fmt: skip
# names a data-only pickle may hold (torch's own defaults and the above): not reported as code
_DATA_NAMES = {"numpy._core.multiarray._reconstruct", "numpy.core.multiarray._reconstruct", "numpy.ndarray", "numpy.dtype",
               "numpy._core.multiarray.scalar", "numpy.core.multiarray.scalar", "collections.OrderedDict", "_codecs.encode",
               "builtins.set", "builtins.frozenset", "builtins.bytearray", "builtins.complex",
               *(f"numpy.dtypes.{t.__name__}" for t in _NUMERIC_DTYPES)}  # fmt: skip


def plain(obj: Any) -> Any:
    """``obj`` with numpy arrays as tensors, numpy scalars as Python numbers and paths as strings
    (containers recursively): what ``torch.load(weights_only=True)`` reads with no allow-list."""
    if isinstance(obj, dict):
        return type(obj)((k, plain(v)) for k, v in obj.items())
    if isinstance(obj, (list, tuple)):
        return type(obj)(plain(v) for v in obj)
    if isinstance(obj, np.ndarray):
        return torch.from_numpy(np.ascontiguousarray(obj))
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, Path):
        return str(obj)
    return obj


def save_checkpoint(path: str | Path, state: dict) -> None:
    """Write ``state`` (plus the format tag; ``plain`` types) to ``path`` atomically. The bytes are
    serialised in memory and written by Python, so a full disk is an ``OSError`` naming the file
    (``simlidar.atomic``), not torch's errno-less RuntimeError."""
    buf = io.BytesIO()
    torch.save(plain({"format": FORMAT, **state}), buf)
    with atomic_path(path, suffix=".pt") as tmp:
        tmp.write_bytes(buf.getbuffer())


def _pickle_globals(data: bytes) -> list[str]:
    """The ``module.name`` globals a pickle stream (or several in a row, as the legacy layout
    writes) names, read by ``pickletools`` without running anything; in order, without repeats."""
    names: list[str] = []
    strings: list[str] = []  # the strings pushed so far: STACK_GLOBAL takes the last two
    memo: dict[int, str] = {}
    stream = io.BytesIO(data)
    while stream.tell() < len(data):
        try:
            for op, arg, _ in pickletools.genops(stream):
                if isinstance(arg, str) and op.name not in ("GLOBAL", "INST"):
                    strings.append(arg)
                elif op.name == "MEMOIZE" and strings:
                    memo[len(memo)] = strings[-1]
                elif op.name in ("BINGET", "LONG_BINGET", "GET") and int(arg) in memo:
                    strings.append(memo[int(arg)])
                if op.name in ("GLOBAL", "INST"):
                    names.append(arg.replace(" ", "."))
                elif op.name == "STACK_GLOBAL" and len(strings) >= 2:
                    names.append(f"{strings[-2]}.{strings[-1]}")
        except Exception:  # not (or no more) pickle: the raw tensor bytes of the legacy layout
            break
    return list(dict.fromkeys(names))


def _code_named(path: Path) -> list[str]:
    """The globals ``path``'s pickle names beyond those of data (torch's and ``LEGACY_GLOBALS``)."""
    try:
        raw = path.read_bytes()
        if zipfile.is_zipfile(path):
            with zipfile.ZipFile(path) as z:
                raw = b"".join(z.read(n) for n in z.namelist() if n.endswith("data.pkl"))
    except (OSError, zipfile.BadZipFile):
        return []
    return [n for n in _pickle_globals(raw) if not n.startswith("torch.") and n not in _DATA_NAMES]


def _load_data(path: Path, map_location: str | torch.device) -> Any:
    """``torch.load`` as data only; a file that names code (or is not a checkpoint) is a one-line
    error naming the file and what it names."""
    try:
        with warnings.catch_warnings(), torch.serialization.safe_globals(LEGACY_GLOBALS):
            warnings.simplefilter("ignore")  # torch's note on pickle protocols: the error says it all
            return torch.load(path, map_location=map_location, weights_only=True)
    except Exception as e:  # torch raises many types for a damaged or hostile file
        named = _code_named(path)
        if named:
            raise fail(str(path), None, f"a checkpoint of tensors, numbers and strings; it names {', '.join(named[:5])} "
                       "(code, not data): refused, nothing in it was run") from None  # fmt: skip
        text = str(e).strip()
        if text.startswith("Weights only load failed") and "\n\n" in text:
            text = text.split("\n\n")[1].strip()  # torch's detail, after its preamble
        first = text.splitlines()[0] if text else ""
        raise fail(str(path), None, f"a lidarcap checkpoint of data only ({type(e).__name__}: {first})") from None


def load_checkpoint(path: str | Path, map_location: str | torch.device = "cpu") -> dict:
    """Read a checkpoint written by ``save_checkpoint`` (or an official ``.pth``) as data, or fail
    naming the file. ``mean_rotmats`` comes back as a numpy array, as ``train`` computed it."""
    path = Path(path)
    if not path.is_file():
        raise fail(str(path), None, "a lidarcap checkpoint (.pt) file (not found)")
    state = _load_data(path, map_location)
    if isinstance(state, dict) and "format" not in state and is_official(state):
        return official_checkpoint_state(path, state)  # the official release's {"state_dict": ...}
    if not isinstance(state, dict) or state.get("format") not in (FORMAT, OFFICIAL_FORMAT):
        raise fail(str(path), "format", f"{FORMAT!r} or the official LiDARCap release's state dict (not a lidarcap checkpoint)")
    if isinstance(state.get("mean_rotmats"), torch.Tensor):
        state["mean_rotmats"] = state["mean_rotmats"].cpu().numpy()
    return state


def model_from_checkpoint(state: dict, device: str | torch.device = "cpu") -> LiDARCap:
    """The model of a checkpoint, weights loaded, in eval mode on ``device``."""
    model = LiDARCap(ModelConfig(**state["config"]))
    model.load_state_dict(state["model"])
    return model.to(device).eval()
