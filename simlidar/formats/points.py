"""Single-sweep point files: ``.h5`` (every field), ``.ply`` and ``.pcd`` (binary, every field by
name), KITTI ``.bin`` (x, y, z, intensity as float32). All writes are atomic.

Coordinates are in the sensor frame (x forward, y left, z up), metres; ``time`` is seconds since
the sweep's start. KITTI intensity is scaled to [0, 1].
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import h5py
import numpy as np

from simlidar.atomic import atomic_path
from simlidar.errors import fail

FORMATS = (".h5", ".ply", ".pcd", ".bin")

_PLY_TYPES = {"float32": "float", "float64": "double", "int8": "char", "uint8": "uchar",
              "int16": "short", "uint16": "ushort", "int32": "int", "uint32": "uint"}
_PCD_TYPES = {"float32": ("F", 4), "float64": ("F", 8), "int8": ("I", 1), "uint8": ("U", 1),
              "int16": ("I", 2), "uint16": ("U", 2), "int32": ("I", 4), "uint32": ("U", 4)}


def _structured(fields: dict[str, np.ndarray]) -> np.ndarray:
    dtype = np.dtype([(k, np.asarray(v).dtype.newbyteorder("<")) for k, v in fields.items()])
    n = len(next(iter(fields.values())))
    out = np.empty(n, dtype=dtype)
    for k, v in fields.items():
        out[k] = v
    return out


def write_points(path: str | os.PathLike, fields: dict[str, np.ndarray], attrs: dict | None = None) -> Path:
    """Write one sweep's points (a dict of equal-length arrays, ``x, y, z`` first) to ``path``,
    in the format its extension names."""
    path = Path(path)
    ext = path.suffix.lower()
    if ext not in FORMATS:
        raise fail(str(path), None, f"unknown point-file extension {ext!r}; expected one of {', '.join(FORMATS)}")
    with atomic_path(path) as tmp:
        if ext == ".h5":
            with h5py.File(tmp, "w") as f:
                g = f.create_group("points")
                for k, v in fields.items():
                    g.create_dataset(k, data=v, compression="gzip", compression_opts=4, shuffle=True)
                for k, v in (attrs or {}).items():
                    f.attrs[k] = v if isinstance(v, (int, float, str)) else json.dumps(v)
        elif ext == ".bin":
            inten = np.asarray(fields["intensity"], dtype=np.float32)
            scale = float(inten.max()) if len(inten) and inten.max() > 1 else 1.0
            arr = np.stack([fields["x"], fields["y"], fields["z"], inten / scale], axis=1).astype("<f4")
            tmp.write_bytes(arr.tobytes())
        elif ext == ".ply":
            rec = _structured(fields)
            header = ["ply", "format binary_little_endian 1.0", f"element vertex {len(rec)}"]
            header += [f"property {_PLY_TYPES[rec.dtype[k].name]} {k}" for k in rec.dtype.names]
            header.append("end_header")
            tmp.write_bytes(("\n".join(header) + "\n").encode() + rec.tobytes())
        else:  # .pcd
            rec = _structured(fields)
            names = rec.dtype.names
            types = [_PCD_TYPES[rec.dtype[k].name] for k in names]
            header = [
                "# .PCD v0.7 - Point Cloud Data file format", "VERSION 0.7",
                "FIELDS " + " ".join(names), "SIZE " + " ".join(str(s) for _, s in types),
                "TYPE " + " ".join(t for t, _ in types), "COUNT " + " ".join("1" for _ in names),
                f"WIDTH {len(rec)}", "HEIGHT 1", "VIEWPOINT 0 0 0 1 0 0 0", f"POINTS {len(rec)}", "DATA binary",
            ]
            tmp.write_bytes(("\n".join(header) + "\n").encode() + rec.tobytes())
    return path


def read_points(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Read a file written by :func:`write_points` back into a dict of arrays."""
    path = Path(path)
    ext = path.suffix.lower()
    data = path.read_bytes() if ext != ".h5" else b""
    if ext == ".h5":
        with h5py.File(path, "r") as f:
            return {k: f["points"][k][()] for k in f["points"]}
    if ext == ".bin":
        a = np.frombuffer(data, dtype="<f4").reshape(-1, 4)
        return {"x": a[:, 0], "y": a[:, 1], "z": a[:, 2], "intensity": a[:, 3]}
    end = data.index(b"end_header\n") + len(b"end_header\n") if ext == ".ply" else data.index(b"DATA binary\n") + len(b"DATA binary\n")
    lines = data[:end].decode().splitlines()
    if ext == ".ply":
        inv = {v: k for k, v in _PLY_TYPES.items()}
        dt = [(ln.split()[2], np.dtype(inv[ln.split()[1]]).newbyteorder("<")) for ln in lines if ln.startswith("property")]
    else:
        head = {ln.split()[0]: ln.split()[1:] for ln in lines if ln and not ln.startswith("#")}
        inv = {v: k for k, v in _PCD_TYPES.items()}
        dt = [(n, np.dtype(inv[(t, int(s))]).newbyteorder("<")) for n, t, s in zip(head["FIELDS"], head["TYPE"], head["SIZE"])]
    rec = np.frombuffer(data[end:], dtype=np.dtype(dt))
    return {k: rec[k] for k in rec.dtype.names}
