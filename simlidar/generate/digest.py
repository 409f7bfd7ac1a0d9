"""The digests a generation's manifest records: of a sequence file, of a camera's frames."""

from __future__ import annotations

import hashlib
from pathlib import Path

from simlidar.camera.sequence import FILES


def sha256_file(path: str | Path) -> str:
    """The SHA-256 of a file's bytes (hex): what the manifest records per sequence file."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def camera_digest(folder: str | Path, frames: int) -> str:
    """SHA-256 over every file of a camera's ``frames`` frames under ``folder`` (one line "relative
    path, its sha256" per file, in frame and kind order): what the manifest records per camera."""
    h = hashlib.sha256()
    for k in range(frames):
        for pattern in FILES.values():
            rel = pattern.format(k)
            h.update(f"{rel} {sha256_file(Path(folder) / rel)}\n".encode())
    return h.hexdigest()
