"""Mesh files from outside (scene meshes, point clouds read by trimesh): their declared counts are
checked before trimesh allocates anything.

trimesh trusts a file's header: a PLY's ``element vertex N`` or a binary STL's triangle count. A
header declaring more records than the bytes after it could hold (each record at least its
binary size, or in ASCII a character and a separator per value), or records whose arrays could
not fit in memory, is refused in one line naming the file and the element. OBJ and ASCII STL
declare no counts (what they hold is bounded by their size); GLB's accessors are checked against
its buffers by trimesh itself.
"""

from __future__ import annotations

from pathlib import Path

from simlidar.errors import fail
from simlidar.limits import check_declared, check_memory

MAX_HEADER_BYTES = 64 * 1024
RECORD_MEMORY_BYTES = 3 * 3 * 8 * 3  # a vertex or face as trimesh holds it (3 float64 or int64), three copies
STL_HEADER_BYTES, STL_TRIANGLE_BYTES = 84, 50  # 80-byte comment + uint32 count; normal, 3 vertices, attribute
_PLY_SIZES = {"char": 1, "uchar": 1, "short": 2, "ushort": 2, "int": 4, "uint": 4, "float": 4, "double": 8,
              "int8": 1, "uint8": 1, "int16": 2, "uint16": 2, "int32": 4, "uint32": 4, "float32": 4, "float64": 8}  # fmt: skip


def _ply_elements(head: bytes, source: str) -> tuple[str, list[tuple[str, int, int, int]], int]:
    """A PLY header's format, its elements (name, count, binary bytes and values of a record
    at the least: a list property counts its length alone) and the header's length."""
    end = head.find(b"end_header")
    if end < 0:
        raise fail(source, "header", f"a PLY header ending in 'end_header' within {MAX_HEADER_BYTES >> 10} KiB")
    nl = head.find(b"\n", end)
    offset = len(head) if nl < 0 else nl + 1
    fmt, elements = "", []
    for line in head[:end].decode("ascii", errors="replace").splitlines():
        words = line.split()
        if words[:1] == ["format"] and len(words) > 1:
            fmt = words[1]
        elif words[:1] == ["element"]:
            try:
                elements.append([words[1], int(words[2]), 0, 0])
            except (IndexError, ValueError):
                raise fail(source, f"header: {line.strip()!r}", "'element NAME COUNT'") from None
        elif words[:1] == ["property"] and elements:
            size_type = words[2] if words[1:2] == ["list"] and len(words) > 2 else words[1] if len(words) > 1 else ""
            if size_type not in _PLY_SIZES:
                raise fail(source, f"header: {line.strip()!r}", f"a property type from {', '.join(_PLY_SIZES)}")
            elements[-1][2] += _PLY_SIZES[size_type]
            elements[-1][3] += 1
    return fmt, [tuple(e) for e in elements], offset


def check_mesh_header(path: str | Path) -> None:
    """Refuse a PLY or binary STL ``path`` whose declared counts the file could not hold or whose
    arrays could not fit in memory; other files, and counts that fit, pass unread past the header."""
    path = Path(path)
    source, size = str(path), path.stat().st_size
    with open(path, "rb") as f:
        head = f.read(MAX_HEADER_BYTES)
    suffix = path.suffix.lower()
    if suffix == ".ply" and head.startswith(b"ply"):
        fmt, elements, offset = _ply_elements(head, source)
        records = 0
        for name, count, binary_bytes, values in elements:
            check_declared(source, f"element {name}", count, binary_bytes if fmt.startswith("binary") else 2 * values,
                           size - offset)  # fmt: skip
            records += count
        check_memory(source, "header", float(records) * RECORD_MEMORY_BYTES, f"a mesh of {records:,} vertices and faces")
    elif suffix == ".stl" and not head.lstrip().startswith(b"solid") and len(head) >= STL_HEADER_BYTES:
        count = int.from_bytes(head[80:84], "little")
        check_declared(source, "triangle count", count, STL_TRIANGLE_BYTES, size - STL_HEADER_BYTES)
