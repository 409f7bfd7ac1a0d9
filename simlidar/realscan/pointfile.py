"""Strict readers of single-sweep point files from outside: raw ``.bin`` (float32 x y z intensity,
and a ring as the 5th value: nuScenes' ``.pcd.bin``), ``.pcd`` (ascii, binary), ``.ply``
(ascii, binary little/big endian; the ``vertex`` element), ``.npy`` (N, 3|4|5 floats, never a
pickle) and the project's own ``.h5``. Coordinates are taken as they are: the sensor frame.

Every malformed header, size or type is a one-line SimlidarError naming the file and the field.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from simlidar.errors import fail
from simlidar.formats.points import read_points
from simlidar.limits import read_npy as read_bounded_npy
from simlidar.realscan.frame import RealFrame, frame_from_fields

EXTENSIONS = (".bin", ".pcd", ".ply", ".npy", ".h5")
MAX_HEADER_BYTES = 64 * 1024
_COLUMNS = {3: ("x", "y", "z"), 4: ("x", "y", "z", "intensity"), 5: ("x", "y", "z", "intensity", "ring")}
_PCD_TYPES = {("F", 4): "f4", ("F", 8): "f8", ("I", 1): "i1", ("I", 2): "i2", ("I", 4): "i4", ("I", 8): "i8",
              ("U", 1): "u1", ("U", 2): "u2", ("U", 4): "u4", ("U", 8): "u8"}  # fmt: skip
_PLY_TYPES = {"char": "i1", "uchar": "u1", "short": "i2", "ushort": "u2", "int": "i4", "uint": "u4", "float": "f4",
              "double": "f8", "int8": "i1", "uint8": "u1", "int16": "i2", "uint16": "u2", "int32": "i4",
              "uint32": "u4", "float32": "f4", "float64": "f8"}  # fmt: skip


def frame_stem(path: Path) -> str:
    """A point file's frame id: its name without the extension(s) (``a.pcd.bin`` -> ``a``)."""
    name = path.name
    for ext in (".pcd.bin", *EXTENSIONS):
        if name.lower().endswith(ext):
            return name[: -len(ext)]
    return path.stem


def read_bin(path: Path, columns: int | None = None) -> dict[str, np.ndarray]:
    """A raw float32 ``.bin``: 4 values a point (x y z intensity, KITTI) or 5 (… ring, nuScenes).
    ``columns`` None: 5 for a ``.pcd.bin``, else whichever of 4 and 5 divides the size (a size
    both divide needs ``columns``)."""
    data = path.read_bytes()
    if columns is None:
        fits = [c for c in (4, 5) if len(data) % (4 * c) == 0]
        if path.name.lower().endswith(".pcd.bin") and 5 in fits:
            fits = [5]
        if len(fits) != 1:
            expected = "given as 4 or 5 floats a point (both fit)" if fits else "a multiple of 16 (x y z intensity) or 20 (x y z intensity ring) bytes"
            raise fail(str(path), f"size {len(data)} bytes", expected)
        columns = fits[0]
    if columns not in (4, 5):
        raise fail(str(path), "columns", f"4 or 5 float32 values a point, found {columns}")
    if len(data) % (4 * columns):
        raise fail(str(path), f"size {len(data)} bytes", f"a multiple of {4 * columns} ({columns} float32 a point)")
    a = np.frombuffer(data, dtype="<f4").reshape(-1, columns)
    return {k: a[:, i] for i, k in enumerate(_COLUMNS[columns])}


def read_npy(path: Path) -> dict[str, np.ndarray]:
    """An ``.npy`` of (N, 3|4|5) floats: x y z [intensity [ring]]; pickled arrays are refused."""
    a = read_bounded_npy(path, "point .npy")  # the declared shape checked against the file and memory first
    if a.ndim != 2 or a.shape[1] not in _COLUMNS or not np.issubdtype(a.dtype, np.number):
        raise fail(str(path), f"shape {a.shape} {a.dtype}", "(N, 3|4|5) numbers: x y z [intensity [ring]]")
    return {k: a[:, i] for i, k in enumerate(_COLUMNS[a.shape[1]])}


def _header(data: bytes, end_line: bytes | None, path: Path) -> tuple[list[str], int]:
    """The header's lines and the data's offset. ``end_line``: the line that ends the header
    (PLY's ``end_header``); None: PCD, whose ``DATA`` line ends it."""
    lines, pos = [], 0
    while True:
        nl = data.find(b"\n", pos, MAX_HEADER_BYTES)
        if nl < 0:
            raise fail(str(path), "header", f"a complete header within {MAX_HEADER_BYTES >> 10} KiB")
        line = data[pos:nl].decode("ascii", errors="replace").strip()
        pos = nl + 1
        lines.append(line)
        if (end_line is not None and line == end_line.decode()) or (end_line is None and line.startswith("DATA")):
            return lines, pos


def _records(data: bytes, offset: int, dtype: np.dtype, count: int, path: Path) -> np.ndarray:
    if len(data) - offset < count * dtype.itemsize:
        held = (len(data) - offset) // dtype.itemsize
        raise fail(str(path), f"{count} points declared", f"the file to hold them ({held} complete points found)")
    return np.frombuffer(data, dtype=dtype, count=count, offset=offset)


def _ascii_records(data: bytes, offset: int, dtype: np.dtype, count: int, path: Path) -> np.ndarray:
    rows = data[offset:].decode("ascii", errors="replace").split("\n")
    rows = [r for r in rows if r.strip()]
    if len(rows) < count:
        raise fail(str(path), f"{count} points declared", f"the file to hold them ({len(rows)} rows found)")
    width = len(dtype.names)
    try:
        values = np.array([r.split() for r in rows[:count]], dtype=np.float64)
    except ValueError:
        raise fail(str(path), "ascii data", f"{width} numbers on each of {count} rows") from None
    if values.ndim != 2 or values.shape[1] != width:
        raise fail(str(path), "ascii data", f"{width} numbers on each of {count} rows")
    rec = np.empty(count, dtype=dtype)
    for i, k in enumerate(dtype.names):
        rec[k] = values[:, i]
    return rec


def read_pcd(path: Path) -> dict[str, np.ndarray]:
    """A ``.pcd`` (v0.7): ``DATA ascii`` or ``binary``; every field with ``COUNT 1``."""
    data = path.read_bytes()
    lines, offset = _header(data, None, path)
    head = {ln.split()[0].upper(): ln.split()[1:] for ln in lines if ln and not ln.startswith("#")}
    for key in ("FIELDS", "SIZE", "TYPE", "POINTS", "DATA"):
        if key not in head:
            raise fail(str(path), key, "a PCD header line (FIELDS, SIZE, TYPE, POINTS, DATA)")
    names, sizes, types = head["FIELDS"], head["SIZE"], head["TYPE"]
    counts = head.get("COUNT", ["1"] * len(names))
    if not (len(names) == len(sizes) == len(types) == len(counts)):
        raise fail(str(path), "FIELDS/SIZE/TYPE/COUNT", "one entry per field in each")
    if any(c != "1" for c in counts):
        raise fail(str(path), "COUNT", f"1 for every field, found {' '.join(counts)}")
    try:
        dtype = np.dtype([(n, "<" + _PCD_TYPES[(t.upper(), int(s))]) for n, t, s in zip(names, types, sizes)])
        count = int(head["POINTS"][0])
    except (KeyError, ValueError, IndexError):
        raise fail(str(path), "TYPE/SIZE/POINTS", "F 4|8, I or U 1|2|4|8 per field and a point count") from None
    kind = head["DATA"][0].lower() if head["DATA"] else ""
    if kind == "binary":
        rec = _records(data, offset, dtype, count, path)
    elif kind == "ascii":
        rec = _ascii_records(data, offset, dtype, count, path)
    else:
        raise fail(str(path), f"DATA {kind}", "ascii or binary (binary_compressed is not read: convert it, e.g. pcl_convert_pcd_ascii_binary)")
    return {k: rec[k] for k in rec.dtype.names}


def read_ply(path: Path) -> dict[str, np.ndarray]:
    """A ``.ply``'s ``vertex`` element (the first element; scalar properties only): ascii or binary."""
    data = path.read_bytes()
    if not data.startswith(b"ply"):
        raise fail(str(path), "header", "a PLY file (starting 'ply')")
    lines, offset = _header(data, b"end_header", path)
    fmt = next((ln.split()[1:] for ln in lines if ln.startswith("format ")), None)
    elements = [ln.split() for ln in lines if ln.startswith("element ")]
    if not fmt or fmt[0] not in ("ascii", "binary_little_endian", "binary_big_endian"):
        raise fail(str(path), "format", "ascii, binary_little_endian or binary_big_endian")
    if not elements or elements[0][1:2] != ["vertex"] or len(elements[0]) != 3:
        raise fail(str(path), "element", "'element vertex N' as the first element")
    props, in_vertex = [], False
    for ln in lines:
        parts = ln.split()
        if parts[:1] == ["element"]:
            in_vertex = parts[1:2] == ["vertex"]
        elif parts[:1] == ["property"] and in_vertex:
            if parts[1] == "list" or len(parts) != 3 or parts[1] not in _PLY_TYPES:
                raise fail(str(path), f"property {' '.join(parts[1:])}", "scalar vertex properties (char ... double)")
            props.append((parts[2], _PLY_TYPES[parts[1]]))
    order = ">" if fmt[0] == "binary_big_endian" else "<"
    try:
        count = int(elements[0][2])
    except ValueError:
        raise fail(str(path), "element vertex", f"a vertex count, found {elements[0][2]!r}") from None
    dtype = np.dtype([(n, order + t) for n, t in props])
    rec = _ascii_records(data, offset, dtype, count, path) if fmt[0] == "ascii" else _records(data, offset, dtype, count, path)
    return {k: rec[k] for k in rec.dtype.names}


def read_h5(path: Path) -> dict[str, np.ndarray]:
    """The project's own ``.h5`` sweep (``simlidar scan --out x.h5``): every field of its ``points`` group."""
    try:
        return read_points(path)
    except (OSError, KeyError) as e:
        raise fail(str(path), "points", f"an HDF5 file with a 'points' group ({e.__class__.__name__})") from None


def read_point_file(path: str | Path, *, bin_columns: int | None = None) -> RealFrame:
    """One sweep from a point file (``EXTENSIONS``), as a RealFrame without boxes; its frame id is
    the file's stem. ``bin_columns``: 4 or 5 floats a point for a ``.bin`` (None: from the size)."""
    path = Path(path)
    if not path.is_file():
        raise fail(str(path), None, "no such point file")
    ext = path.suffix.lower()
    readers = {".bin": lambda p: read_bin(p, bin_columns), ".pcd": read_pcd, ".ply": read_ply, ".npy": read_npy, ".h5": read_h5}
    if ext not in readers:
        raise fail(str(path), None, f"a point file ending in {', '.join(EXTENSIONS)}")
    return frame_from_fields(readers[ext](path), str(path), frame_stem(path))
