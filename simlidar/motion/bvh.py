"""BVH reading: a strict parser (any channel set and rotation order) and forward kinematics.

BVH semantics: each joint has an OFFSET from its parent (rest pose: all channels zero) and
CHANNELS; rotation channels compose intrinsically in the listed order (``Zrotation Xrotation
Yrotation`` gives R = Rz Rx Ry), angles in degrees; position channels replace the offset's
components. Positions are in the file's own units and axes (converted later by retargeting).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np

from simlidar.errors import fail
from simlidar.limits import check_declared, check_memory
from simlidar.motion import rot

_CHANNELS = ("Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation")
TEXT_BYTES_PER_BYTE = 4  # the file's text, its lines and their words, while parsing
VALUE_BYTES = 40  # a channel value parsed: a Python float in a list, then its float64
JOINT_FRAME_BYTES = 4 * 12 * 8  # forward kinematics: local and global rotations and translations


@dataclass
class BvhData:
    """A parsed BVH file. ``offsets`` (J, 3), ``channels[j]`` names, ``frames`` (F, C) raw values."""

    path: str
    names: list[str]
    parents: list[int]
    offsets: np.ndarray
    channels: list[list[str]]
    frames: np.ndarray
    frame_time: float
    end_sites: dict[int, np.ndarray] = field(default_factory=dict)  # joint -> end-site offset

    @property
    def num_frames(self) -> int:
        return int(self.frames.shape[0])

    def rest_positions(self) -> np.ndarray:
        """Joint positions (J, 3) with every channel zero (file units and axes)."""
        pos = np.zeros((len(self.names), 3))
        for j, p in enumerate(self.parents):
            pos[j] = self.offsets[j] + (pos[p] if p >= 0 else 0.0)
        return pos

    def local_transforms(self) -> tuple[np.ndarray, np.ndarray]:
        """Per-frame local rotations (F, J, 3, 3) and local translations (F, J, 3)."""
        nf, nj = self.num_frames, len(self.names)
        rots = np.broadcast_to(np.eye(3), (nf, nj, 3, 3)).copy()
        trans = np.broadcast_to(self.offsets, (nf, nj, 3)).copy()
        col = 0
        for j, chans in enumerate(self.channels):
            vals = self.frames[:, col : col + len(chans)]
            col += len(chans)
            order = "".join(c[0] for c in chans if c.endswith("rotation"))
            if order:
                idx = [i for i, c in enumerate(chans) if c.endswith("rotation")]
                rots[:, j] = rot.euler(order, np.radians(vals[:, idx]))
            for i, c in enumerate(chans):
                if c.endswith("position"):
                    trans[:, j, "XYZ".index(c[0])] = vals[:, i]
        return rots, trans

    def forward_kinematics(self) -> tuple[np.ndarray, np.ndarray]:
        """Global joint positions (F, J, 3) and rotations (F, J, 3, 3), file units and axes."""
        lr, lt = self.local_transforms()
        gr = np.empty_like(lr)
        gp = np.empty_like(lt)
        for j, p in enumerate(self.parents):
            if p < 0:
                gr[:, j], gp[:, j] = lr[:, j], lt[:, j]
            else:
                gr[:, j] = gr[:, p] @ lr[:, j]
                gp[:, j] = gp[:, p] + (gr[:, p] @ lt[:, j, :, None])[..., 0]
        return gp, gr


def _floats(path: str, lineno: int, words: list[str], n: int, what: str) -> list[float]:
    if len(words) != n:
        raise fail(path, f"line {lineno}", f"{what}: {n} numbers, got {len(words)}")
    try:
        return [float(w) for w in words]
    except ValueError as e:
        raise fail(path, f"line {lineno}", f"{what}: numbers, got {' '.join(words)!r}") from e


def parse_bvh(path: str | os.PathLike) -> BvhData:
    """Parse a BVH file strictly; any malformation raises SimlidarError naming the line. A
    ``Frames:`` count the text after it could not hold (each channel value takes at least a digit
    and a separator), or frames whose arrays could not fit in memory, are refused before reading
    any frame."""
    path = str(path)
    lines = _read_lines(path)
    hierarchy, i = _parse_hierarchy(path, lines)
    frames, frame_time = _parse_motion(path, lines, i, hierarchy)
    return BvhData(path, hierarchy.names, hierarchy.parents, np.array(hierarchy.offsets), hierarchy.channels, frames,
                   frame_time, hierarchy.end_sites)


def _read_lines(path: str) -> list[str]:
    try:
        size = os.path.getsize(path)
        check_memory(path, None, TEXT_BYTES_PER_BYTE * size, f"a BVH file of {size:,} bytes")
        with open(path, encoding="utf-8", errors="replace") as f:
            return f.read().splitlines()
    except OSError as e:
        raise fail(path, None, f"a readable BVH file ({e.strerror})") from e


@dataclass
class _Hierarchy:
    """The HIERARCHY section as read: per joint its name, parent index (-1: the root), OFFSET and
    CHANNELS; End Site offsets by their joint."""

    names: list[str] = field(default_factory=list)
    parents: list[int] = field(default_factory=list)
    offsets: list[list[float]] = field(default_factory=list)
    channels: list[list[str]] = field(default_factory=list)
    end_sites: dict[int, np.ndarray] = field(default_factory=dict)


def _words(line: str) -> list[str]:
    return line.replace("{", " { ").replace("}", " } ").split()


def _parse_hierarchy(path: str, lines: list[str]) -> tuple[_Hierarchy, int]:
    """The HIERARCHY section and the index of the line after its MOTION keyword."""
    h = _Hierarchy()
    stack: list[int] = []  # joint indices; -2 - joint - 1 marks the End Site block of a joint
    pending: int | None = None  # joint whose "{" is expected next (-2: an End Site's)
    i, n = 0, len(lines)
    while i < n and not lines[i].strip():
        i += 1
    if i >= n or _words(lines[i])[:1] != ["HIERARCHY"]:
        raise fail(path, f"line {i + 1}", "the BVH keyword HIERARCHY")
    for lineno in range(i + 2, n + 1):  # 1-based numbers of the lines after HIERARCHY
        w = _words(lines[lineno - 1])
        if not w:
            continue
        key = w[0]
        if key in ("ROOT", "JOINT"):
            if (key == "ROOT") != (not stack) or len(w) < 2:
                raise fail(path, f"line {lineno}", f"{key} <name> in the right place")
            h.names.append(" ".join(w[1:]))
            h.parents.append(stack[-1] if stack else -1)
            h.offsets.append([0.0, 0.0, 0.0])
            h.channels.append([])
            pending = len(h.names) - 1
        elif key == "End":
            if not stack or stack[-1] < 0:
                raise fail(path, f"line {lineno}", "End Site inside a joint")
            pending = -2
        elif key == "{":
            if pending is None:
                raise fail(path, f"line {lineno}", "'{' after ROOT/JOINT/End Site")
            stack.append(pending if pending != -2 else -2 - stack[-1] - 1)
            pending = None
        elif key == "}":
            if not stack:
                raise fail(path, f"line {lineno}", "no unmatched '}'")
            stack.pop()
        elif key == "OFFSET":
            if not stack:
                raise fail(path, f"line {lineno}", "OFFSET inside a joint block")
            vals = _floats(path, lineno, w[1:], 3, "OFFSET")
            if stack[-1] >= 0:
                h.offsets[stack[-1]] = vals
            else:
                h.end_sites[-(stack[-1] + 2) - 1] = np.array(vals)
        elif key == "CHANNELS":
            if not stack or stack[-1] < 0:
                raise fail(path, f"line {lineno}", "CHANNELS inside a joint block")
            try:
                count = int(w[1])
            except (IndexError, ValueError) as e:
                raise fail(path, f"line {lineno}", "CHANNELS <count> <names...>") from e
            chans = w[2:]
            if len(chans) != count or any(c not in _CHANNELS for c in chans):
                raise fail(path, f"line {lineno}", f"{count} channel names from {', '.join(_CHANNELS)}, got {chans}")
            h.channels[stack[-1]] = chans
        elif key == "MOTION":
            if stack or not h.names:
                raise fail(path, f"line {lineno}", "MOTION after a complete, balanced HIERARCHY")
            return h, lineno
        else:
            raise fail(path, f"line {lineno}", f"a HIERARCHY keyword, got {key!r}")
    raise fail(path, f"line {n}", "a MOTION section (file truncated inside the HIERARCHY?)")


def _parse_motion(path: str, lines: list[str], i: int, h: _Hierarchy) -> tuple[np.ndarray, float]:
    """The MOTION section from line index ``i``: (frames, channel values) and the frame time, s;
    the declared frame count checked against the text and memory before any frame is read."""
    n = len(lines)

    def header(prefix: str) -> str:
        nonlocal i
        while i < n and not lines[i].strip():
            i += 1
        if i >= n or not lines[i].strip().startswith(prefix):
            raise fail(path, f"line {min(i + 1, n)}", f"'{prefix} ...' in the MOTION section")
        i += 1
        return lines[i - 1].split(":", 1)[1].strip()

    try:
        nframes = int(header("Frames:"))
        frames_line = i
        frame_time = float(header("Frame Time:"))
    except ValueError as e:
        raise fail(path, f"line {i}", "a number after 'Frames:' / 'Frame Time:'") from e
    if nframes < 1 or not frame_time > 0:
        raise fail(path, f"line {i}", f"Frames >= 1 and Frame Time > 0, got {nframes}, {frame_time}")
    ncols = sum(len(c) for c in h.channels)
    text_left = sum(map(len, lines[i:])) + (n - i)  # the characters after 'Frame Time:', line ends included
    check_declared(path, f"line {frames_line}: Frames", nframes, 2 * max(ncols, 1), text_left)
    check_memory(path, f"line {frames_line}: Frames", float(nframes) * (ncols * VALUE_BYTES + len(h.names) * JOINT_FRAME_BYTES),
                 f"{nframes:,} frames of {ncols} channels and {len(h.names)} joints")
    rows: list[list[float]] = []
    while i < n and len(rows) < nframes:
        w = lines[i].split()
        i += 1
        if w:
            rows.append(_floats(path, i, w, ncols, f"frame {len(rows) + 1} channel values"))
    if len(rows) < nframes:
        raise fail(path, f"line {n}", f"{nframes} frames as 'Frames:' says, the file ends after {len(rows)} (truncated)")
    frames = np.array(rows, dtype=np.float64).reshape(nframes, ncols)
    if not np.isfinite(frames).all():
        raise fail(path, "MOTION", "finite channel values (found NaN or inf)")
    return frames, frame_time
