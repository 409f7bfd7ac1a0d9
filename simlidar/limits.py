"""Limits on what the tools read and plan: hostile or absurd input is refused up front, in one line.

Text inputs (every YAML or JSON file the tools read: generation configs, sensors, scenes, studies,
camera calibrations, manifests, and the YAML/JSON records inside our HDF5 files) go through
:func:`read_yaml` / :func:`parse_yaml` / :func:`read_json` / :func:`parse_json`, which refuse:

* a file larger than ``MAX_INPUT_BYTES`` (16 MiB; the largest file the project ships is 30 kB),
  checked before parsing;
* nesting deeper than ``MAX_DEPTH`` (64 levels; configs nest 5 or 6), checked while composing,
  before Python's recursion limit is near;
* more than ``MAX_NODES`` values (1,000,000) once every YAML alias is expanded: counted on the
  composed node graph, each node once, so a "billion laughs" alias bomb is refused in
  milliseconds instead of being expanded by whatever walks the result; a recursive alias (an
  anchor used inside itself) is refused too.

Planned work is checked against the machine (:func:`check_memory`, :func:`check_free_space`) and
headers that declare counts against the bytes that could hold them (:func:`check_declared`); NumPy
files (:func:`read_npy`, :func:`read_npz`, :func:`npz_members`) have each array's declared shape
checked against its stored bytes, and all of them against memory, before any array is read.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import zipfile
import zlib
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from simlidar.errors import SimlidarError, fail

MAX_INPUT_BYTES = 16 << 20
MAX_DEPTH = 64
MAX_NODES = 1_000_000
_LIMITS_NOTE = "refused (a limit of every YAML or JSON input: docs/CONVENTIONS.md)"


class InputLimit(yaml.YAMLError):
    """A YAML/JSON document past one of the limits above (``problem``; ``line`` 1-based or None)."""

    def __init__(self, problem: str, line: int | None = None):
        super().__init__(problem)
        self.problem, self.line = problem, line


def _children(node: yaml.Node) -> list[yaml.Node]:
    if isinstance(node, yaml.MappingNode):
        return [n for pair in node.value for n in pair]
    return list(node.value) if isinstance(node, yaml.SequenceNode) else []


def expanded_nodes(root: yaml.Node, limit: int = MAX_NODES) -> int:
    """How many nodes the document ``root`` holds with every alias expanded, counted on the node
    graph (each node once, iteratively); past ``limit`` or on a cycle, an ``InputLimit``."""
    size: dict[int, int] = {}
    open_: set[int] = set()  # nodes whose subtree is being counted: their ancestors' path
    stack: list[tuple[yaml.Node, bool]] = [(root, False)]
    while stack:
        node, closing = stack.pop()
        key = id(node)
        if closing:
            open_.discard(key)
            size[key] = 1 + sum(size[id(c)] for c in _children(node))
            if size[key] > limit:
                raise InputLimit(f"more than {limit:,} values once its aliases are expanded", node.start_mark.line + 1)
        elif key in open_:
            raise InputLimit("a recursive alias (an anchor used inside itself)", node.start_mark.line + 1)
        elif key not in size:
            open_.add(key)
            stack.append((node, True))
            stack.extend((c, False) for c in _children(node))
    return size[id(root)]


class BoundedLoader(yaml.SafeLoader):
    """PyYAML's SafeLoader (plain data, no tags that build objects) with the module's limits:
    the nesting depth counted while composing, the expanded size before constructing."""

    def __init__(self, stream: str | bytes):
        super().__init__(stream)
        self._depth = 0

    def compose_node(self, parent: yaml.Node | None, index: Any) -> yaml.Node:
        self._depth += 1
        try:
            if self._depth > MAX_DEPTH:
                raise InputLimit(f"nested deeper than {MAX_DEPTH} levels", self.peek_event().start_mark.line + 1)
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def construct_document(self, node: yaml.Node) -> Any:
        expanded_nodes(node)
        return super().construct_document(node)


def _limit_error(source: str, e: InputLimit) -> SimlidarError:
    return fail(source, f"line {e.line}" if e.line else None, f"{e.problem}: {_LIMITS_NOTE}")


def read_text_bounded(path: str | Path, what: str) -> str:
    """The UTF-8 text of ``path``, refused past ``MAX_INPUT_BYTES`` without reading further; a
    missing or unreadable file is a one-line error naming it."""
    path = Path(path)
    try:
        with open(path, "rb") as f:
            data = f.read(MAX_INPUT_BYTES + 1)
    except FileNotFoundError:
        raise fail(str(path), None, f"no such {what} file") from None
    except OSError as e:
        raise fail(str(path), None, f"cannot read {what} file ({e.__class__.__name__})") from None
    if len(data) > MAX_INPUT_BYTES:
        raise fail(str(path), None, f"a {what} file of at most {MAX_INPUT_BYTES >> 20} MiB: {_LIMITS_NOTE}")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        raise fail(str(path), None, f"cannot read {what} file (UnicodeDecodeError)") from None


def parse_yaml(text: str, source: str, loader: type[BoundedLoader] = BoundedLoader, line_offset: int = 0) -> Any:
    """One YAML document from ``text`` (``loader``: ``BoundedLoader`` or a subclass adding tags);
    malformed or past the limits, a one-line error naming ``source`` (and the line, shifted by
    ``line_offset`` where the caller dropped leading lines)."""
    if len(text) > MAX_INPUT_BYTES:
        raise fail(source, None, f"a YAML text of at most {MAX_INPUT_BYTES >> 20} MiB: {_LIMITS_NOTE}")
    try:
        return yaml.load(text, Loader=loader)  # noqa: S506 (a SafeLoader subclass)
    except InputLimit as e:
        raise _limit_error(source, InputLimit(e.problem, e.line and e.line + line_offset)) from None
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f"line {mark.line + 1 + line_offset}" if mark else None
        raise fail(source, where, f"malformed YAML ({getattr(e, 'problem', e)})") from None


def read_yaml(path: str | Path, what: str = "YAML") -> Any:
    """Parse a YAML file within the limits; a missing, unreadable, malformed or oversized file is a
    one-line error naming it."""
    return parse_yaml(read_text_bounded(path, what), str(path))


def check_tree(data: Any, source: str) -> Any:
    """``data`` (parsed JSON) if it nests at most ``MAX_DEPTH`` levels and holds at most
    ``MAX_NODES`` values (walked iteratively), else a one-line error."""
    count, stack = 0, [(data, 1)]
    while stack:
        value, depth = stack.pop()
        count += 1
        if depth > MAX_DEPTH or count > MAX_NODES:
            problem = f"nested deeper than {MAX_DEPTH} levels" if depth > MAX_DEPTH else f"more than {MAX_NODES:,} values"
            raise _limit_error(source, InputLimit(problem))
        if isinstance(value, dict):
            stack.extend((v, depth + 1) for v in value.values())
        elif isinstance(value, list):
            stack.extend((v, depth + 1) for v in value)
    return data


def parse_json(text: str, source: str) -> Any:
    """JSON ``text`` within the limits (Python's parser recurses: deep nesting is caught as one
    line, not a RecursionError); malformed, a one-line error naming ``source``."""
    if len(text) > MAX_INPUT_BYTES:
        raise fail(source, None, f"a JSON text of at most {MAX_INPUT_BYTES >> 20} MiB: {_LIMITS_NOTE}")
    try:
        return check_tree(json.loads(text), source)
    except RecursionError:
        raise _limit_error(source, InputLimit(f"nested deeper than {MAX_DEPTH} levels")) from None
    except json.JSONDecodeError as e:
        raise fail(source, f"line {e.lineno}", f"malformed JSON ({e.msg})") from None


def read_json(path: str | Path, what: str = "JSON") -> Any:
    """Parse a JSON file within the limits, or a one-line error naming it."""
    return parse_json(read_text_bounded(path, what), str(path))


# --- planned work against the machine --------------------------------------------------------------
def memory_bytes() -> int:
    """The machine's physical memory in bytes."""
    return os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")


def _size(n: float) -> str:
    for unit in ("B", "kB", "MB", "GB", "TB", "PB"):
        if abs(n) < 1000 or unit == "PB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1000
    raise AssertionError("unreachable")


def check_memory(source: str, field: str | None, need_bytes: float, what: str) -> None:
    """Refuse work whose one allocation (``what``, ``need_bytes``) exceeds the machine's memory."""
    have = memory_bytes()
    if need_bytes > have:
        raise fail(source, field, f"{what} that fits in memory: it needs {_size(need_bytes)}, this machine has {_size(have)}")


def check_dataset(source: str, ds) -> None:
    """Refuse an HDF5 dataset (``h5py.Dataset``) whose declared shape could not be read into this
    machine's memory: a crafted file may declare any shape over a few bytes of storage."""
    check_memory(source, ds.name.lstrip("/"), float(np.prod(ds.shape, dtype=np.float64)) * ds.dtype.itemsize,
                 f"a dataset of shape {ds.shape}")


def free_bytes(folder: str | Path) -> int:
    """Free bytes for an unprivileged writer on the filesystem that holds (or will hold) ``folder``."""
    p = Path(folder).absolute()
    while not p.exists():
        p = p.parent
    return shutil.disk_usage(p).free


def check_free_space(folder: str | Path, need_bytes: float, what: str, override: str) -> None:
    """Refuse, in one line with the estimate and the free space, when ``need_bytes`` (``what``)
    exceeds the free space where ``folder`` is; ``override`` names the flag that skips the check."""
    free = free_bytes(folder)
    if need_bytes > free:
        raise fail(str(folder), None, f"room for {what}: about {_size(need_bytes)} estimated, {_size(free)} free "
                   f"(free some space, choose another folder, or pass {override} to write anyway)")  # fmt: skip


def check_declared(source: str, field: str, count: int, min_bytes_each: float, file_bytes: int) -> None:
    """Refuse a header that declares ``count`` items of at least ``min_bytes_each`` bytes each when
    the file (``file_bytes``) could not hold them: a huge declared count is never allocated."""
    if count < 0 or count * min_bytes_each > file_bytes:
        raise fail(source, field, f"a count the file can hold: it declares {count:,}, and {file_bytes:,} bytes "
                   f"hold at most {int(file_bytes // max(min_bytes_each, 1e-9)):,}")  # fmt: skip


# --- NumPy files: declared shapes before any array is read -----------------------------------------
def _npy_header(f: Any, source: str, field: str | None, stored_bytes: int) -> tuple[tuple[int, ...], np.dtype]:
    """The declared shape and dtype of the ``.npy`` stream ``f`` from its header alone (NumPy bounds
    the header's size), refused in one line when it is no array header, holds Python objects (a
    pickle), or declares more bytes than the ``stored_bytes`` that hold it."""
    try:
        version = np.lib.format.read_magic(f)
        read = np.lib.format.read_array_header_1_0 if version == (1, 0) else np.lib.format.read_array_header_2_0
        shape, _, dtype = read(f)
    except (ValueError, EOFError, OSError, zipfile.BadZipFile, zlib.error) as e:
        raise fail(source, field, f"a NumPy array header ({e})") from None
    if dtype.hasobject:
        raise fail(source, field, "a plain numeric array (an array of pickled Python objects is refused)")
    check_declared(source, f"{field or 'array'} of shape {shape}", math.prod(shape), dtype.itemsize, stored_bytes)
    return shape, dtype


def npz_members(path: str | Path, what: str) -> dict[str, tuple[tuple[int, ...], np.dtype]]:
    """Each array of the ``.npz`` ``path`` (a ``what``) by name: its declared shape and dtype, read
    from the members' headers only. A member declaring more than its stored size holds, an object
    array, or arrays that together could not fit in memory (a zip member may compress a thousand
    times) are refused in one line naming the file; so is an unreadable archive."""
    source, members, total = str(path), {}, 0.0
    try:
        with zipfile.ZipFile(path) as zf:
            for info in zf.infolist():
                if not info.filename.endswith(".npy"):  # NumPy reads any other member as raw bytes
                    total += info.file_size
                    continue
                name = info.filename[: -len(".npy")]
                with zf.open(info) as f:
                    shape, dtype = _npy_header(f, source, name, info.file_size)
                members[name] = (shape, dtype)
                total += float(math.prod(shape)) * dtype.itemsize
    except FileNotFoundError:
        raise fail(source, None, f"no such {what} file") from None
    except (OSError, zipfile.BadZipFile, zlib.error, EOFError) as e:
        raise fail(source, None, f"a readable .npz {what} ({e.__class__.__name__}: {e})") from None
    check_memory(source, None, total, f"an .npz {what}")
    return members


def read_npz(path: str | Path, what: str) -> dict[str, np.ndarray]:
    """Every array of the ``.npz`` ``path`` (a ``what``), once :func:`npz_members` has checked their
    declared shapes; never a pickle. Any read failure is one line naming the file."""
    npz_members(path, what)
    try:
        with np.load(path, allow_pickle=False) as z:
            return {k: z[k] for k in z.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, zlib.error) as e:
        raise fail(str(path), None, f"a readable .npz {what} ({e})") from None


def read_npy(path: str | Path, what: str) -> np.ndarray:
    """The array of the ``.npy`` ``path`` (a ``what``), its declared shape checked against the file's
    size and the machine's memory first; never a pickle. Any read failure is one line."""
    source = str(path)
    try:
        f = open(path, "rb")
    except FileNotFoundError:
        raise fail(source, None, f"no such {what} file") from None
    except OSError as e:
        raise fail(source, None, f"cannot read {what} file ({e.__class__.__name__})") from None
    with f:
        shape, dtype = _npy_header(f, source, None, os.fstat(f.fileno()).st_size)
    check_memory(source, None, float(math.prod(shape)) * dtype.itemsize, f"a {what} array of shape {shape}")
    try:
        return np.load(path, allow_pickle=False)
    except (OSError, ValueError, EOFError) as e:
        raise fail(source, None, f"a readable .npy {what} ({e})") from None
