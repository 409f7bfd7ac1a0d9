"""Find what a user points a tool at: a sequence file, a dataset folder or a LiDARCap file.

Used by ``simlidar view``, ``simlidar export`` and ``simlidar report``. A dataset folder is one
written by ``simlidar generate`` / ``simlidar demo`` (``DIR/manifest.json`` and
``DIR/sequences/*.h5``, docs/FORMAT.md); its sequences are taken in manifest order (sorted file
names when there is no manifest).
"""

from __future__ import annotations

from pathlib import Path

import h5py

from simlidar.errors import fail
from simlidar.limits import read_json

# the keys that make an HDF5 file a LiDARCap-format file (docs/LIDARCAP.md, the file contract)
LIDARCAP_KEYS = ("pose", "shape", "trans", "point_clouds", "points_num")


def file_kind(path: str | Path) -> str:
    """``"sequence"`` (simlidar sequence file) or ``"lidarcap"`` (LiDARCap-format file) for an
    HDF5 file; a clear error for anything else."""
    path = Path(path)
    try:
        with h5py.File(path, "r") as f:
            if "frames/offsets" in f and "points" in f:
                return "sequence"
            if all(k in f for k in LIDARCAP_KEYS):
                return "lidarcap"
            keys = sorted(f.keys())
    except OSError as e:
        raise fail(str(path), None, f"a readable HDF5 file ({e})") from None
    raise fail(str(path), None, f"a simlidar sequence file (points/, frames/offsets) or a LiDARCap file "
               f"({', '.join(LIDARCAP_KEYS)}); found keys {keys}")  # fmt: skip


def dataset_sequences(folder: str | Path) -> list[Path]:
    """The sequence files of a dataset folder, in manifest order."""
    folder = Path(folder)
    manifest = folder / "manifest.json"
    if manifest.is_file():
        try:
            shards = read_json(manifest, "manifest")["shards"]
        except (ValueError, KeyError) as e:
            raise fail(str(manifest), "shards", f"a simlidar manifest ({e})") from None
        paths = [folder / s["file"] for s in shards]
        missing = [str(p) for p in paths if not p.is_file()]
        if missing:
            raise fail(str(manifest), "shards", f"existing sequence files; missing {missing[:3]}")
    else:
        paths = sorted((folder / "sequences").glob("*.h5"))
    if not paths:
        raise fail(str(folder), None, "a dataset folder with sequences (DIR/sequences/*.h5, as simlidar generate writes)")
    return paths


def pick_sequence(paths: list[Path], sequence: str | None) -> Path:
    """One of ``paths``: ``sequence`` is an index into them, a shard name, or a unique substring
    of one; None picks the first."""
    if sequence is None:
        return paths[0]
    if sequence.lstrip("-").isdigit():
        i = int(sequence)
        if not -len(paths) <= i < len(paths):
            raise fail("--sequence", sequence, f"an index in 0..{len(paths) - 1} or a shard name")
        return paths[i]
    exact = [p for p in paths if p.stem == sequence or p.name == sequence]
    hits = exact or [p for p in paths if sequence in p.name]
    if len(hits) != 1:
        names = ", ".join(p.stem for p in paths[:8]) + (" ..." if len(paths) > 8 else "")
        what = "matches several" if hits else "matches none"
        raise fail("--sequence", sequence, f"an index or one shard name ({what} of: {names})")
    return hits[0]


def resolve_input(path: str | Path, sequence: str | None = None, all_sequences: bool = False) -> tuple[str, list[Path]]:
    """(kind, files) for ``path``: a sequence file -> ("sequence", [it]); a LiDARCap file ->
    ("lidarcap", [it]); a dataset folder -> ("sequence", [the one ``sequence`` picks]), or every
    sequence when ``all_sequences`` and no ``sequence`` is given."""
    path = Path(path)
    if path.is_dir():
        paths = dataset_sequences(path)
        if all_sequences and sequence is None:
            return "sequence", paths
        return "sequence", [pick_sequence(paths, sequence)]
    if not path.is_file():
        raise fail(str(path), None, "an existing sequence file, dataset folder or LiDARCap file")
    if sequence is not None:
        raise fail("--sequence", sequence, "only with a dataset folder (the input is one file)")
    return file_kind(path), [path]
