"""``Motion``: a sequence of SMPL poses and root translations in the z-up world, and its edits.

Frames: ``poses`` (T, 72) axis-angle, root first; the root rotation carries the y-up SMPL body
into the z-up world (AMASS convention). ``trans`` (T, 3) metres (SMPL semantics: the body
rotates about its pelvis joint, then ``trans`` is added). Time of frame i is ``i / fps`` seconds.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, replace
from functools import cached_property
from pathlib import Path

import numpy as np

from simlidar.atomic import atomic_path
from simlidar.errors import fail
from simlidar.motion import rot
from simlidar.motion.bvh_export import save_bvh
from simlidar.motion.kinematics import rest_joints

NATIVE_FORMAT = "simlidar-motion/1"
# left/right joint pairs in SMPL order, for mirroring
_MIRROR_PERM = np.array([0, 2, 1, 3, 5, 4, 6, 8, 7, 9, 11, 10, 12, 14, 13, 15, 17, 16, 19, 18, 21, 20, 23, 22])
_FLIP_BODY = np.diag([-1.0, 1.0, 1.0])  # body frame: left (+x) <-> right
_FLIP_WORLD = np.diag([1.0, -1.0, 1.0])  # world: mirror across the x-z plane


@dataclass
class Motion:
    """SMPL motion: poses (T, 72) rad, trans (T, 3) m in the z-up world, fps in Hz.

    ``loop`` marks a motion whose frame T would equal frame 0 (library actions): ``at_times``
    then wraps time instead of clamping it, carrying the per-cycle horizontal displacement.
    """

    poses: np.ndarray
    trans: np.ndarray
    fps: float
    betas: np.ndarray | None = None
    gender: str | None = None
    name: str = ""
    source: str = ""
    loop: bool = False

    def __post_init__(self) -> None:
        src = self.source or self.name or "motion"
        self.poses = np.asarray(self.poses, dtype=np.float64)
        self.trans = np.asarray(self.trans, dtype=np.float64)
        if self.poses.ndim != 2 or self.poses.shape[1] != 72 or self.poses.shape[0] < 1:
            raise fail(src, "poses", f"shape (T, 72) with T >= 1, got {self.poses.shape}")
        if self.trans.shape != (self.poses.shape[0], 3):
            raise fail(src, "trans", f"shape ({self.poses.shape[0]}, 3), got {self.trans.shape}")
        if not (np.isfinite(self.poses).all() and np.isfinite(self.trans).all()):
            raise fail(src, "poses/trans", "finite numbers (found NaN or inf)")
        if not (np.isfinite(self.fps) and self.fps > 0):
            raise fail(src, "fps", f"a positive frame rate, got {self.fps}")
        self.fps = float(self.fps)
        if self.betas is not None:
            b = np.asarray(self.betas, dtype=np.float64).reshape(-1)[:10]
            self.betas = np.pad(b, (0, 10 - b.size))
            if not np.isfinite(self.betas).all():
                raise fail(src, "betas", "finite numbers (found NaN or inf)")

    @property
    def num_frames(self) -> int:
        return int(self.poses.shape[0])

    @property
    def duration_s(self) -> float:
        """Covered time in seconds: T / fps for a loop (one period), (T - 1) / fps otherwise."""
        return (self.num_frames if self.loop else self.num_frames - 1) / self.fps

    @property
    def times(self) -> np.ndarray:
        return np.arange(self.num_frames) / self.fps

    def loop_offset(self) -> np.ndarray:
        """Horizontal root displacement (3,) over one loop period (z is 0), extrapolating the last step."""
        if self.num_frames < 2:
            return np.zeros(3)
        d = self.trans[-1] + (self.trans[-1] - self.trans[-2]) - self.trans[0]
        d[2] = 0.0
        return d

    @cached_property
    def _segments(self) -> tuple[np.ndarray, np.ndarray]:
        """Cached local rotations (T, 24, 3, 3) and the axis-angle from frame i to i+1 (wrapping)."""
        r = rot.aa_to_mat(self.poses.reshape(-1, 24, 3))
        return r, rot.mat_to_aa(np.swapaxes(r, -1, -2) @ np.roll(r, -1, axis=0))

    def at_times(self, times_s, loop: bool | None = None, rotmats: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """Poses (N, 72) and trans (N, 3) at arbitrary times (s), vectorised.

        Rotations are slerped per joint between the two neighbouring frames, translation is
        linear. ``loop`` (default ``self.loop``) wraps time modulo the period T / fps and adds
        ``loop_offset()`` per completed cycle; otherwise times are clamped to [0, (T-1)/fps].
        ``rotmats=True`` returns local rotation matrices (N, 24, 3, 3) instead of axis-angle
        (what the body model accepts directly; saves a conversion). Treat a Motion's arrays as
        read-only: the per-frame rotations are cached.
        """
        t = np.asarray(times_s, dtype=np.float64).reshape(-1)
        if not np.isfinite(t).all():
            raise fail(self.source or self.name or "motion", "times", "finite times in seconds")
        loop = self.loop if loop is None else loop
        n = self.num_frames
        f = t * self.fps
        if loop:
            cycles = np.floor(f / n)
            f = f - cycles * n
            i0 = np.minimum(np.floor(f).astype(np.int64), n - 1)
            i1 = (i0 + 1) % n
            offset = cycles[:, None] * self.loop_offset()
            wrap = (i1 == 0)[:, None] * self.loop_offset()
        else:
            f = np.clip(f, 0.0, n - 1)
            i0 = np.minimum(np.floor(f).astype(np.int64), max(n - 2, 0))
            i1 = np.minimum(i0 + 1, n - 1)
            offset = wrap = 0.0
        alpha = f - i0
        r, seg = self._segments
        mats = r[i0] @ rot.aa_to_mat(seg[i0] * alpha[:, None, None])
        trans = (1 - alpha)[:, None] * self.trans[i0] + alpha[:, None] * (self.trans[i1] + wrap) + offset
        if rotmats:
            return mats, trans
        return rot.mat_to_aa(mats).reshape(-1, 72), trans

    def resample(self, fps: float) -> Motion:
        """The same motion at ``fps`` Hz over the same time span (slerp rotations, linear trans)."""
        if not (np.isfinite(fps) and fps > 0):
            raise fail(self.source or self.name or "motion", "fps", f"a positive frame rate, got {fps}")
        n = max(1, int(np.floor(self.duration_s * fps + 1e-9)) + (0 if self.loop else 1))
        poses, trans = self.at_times(np.arange(n) / fps)
        return replace(self, poses=poses, trans=trans, fps=float(fps))

    def crop(self, t0: float, t1: float) -> Motion:
        """Frames with time in [t0, t1] seconds (the result starts at time 0 and does not loop)."""
        keep = (self.times >= t0 - 1e-9) & (self.times <= t1 + 1e-9)
        if not keep.any():
            raise fail(self.source or self.name or "motion", "crop", f"a window inside [0, {self.duration_s:.3f}] s")
        return replace(self, poses=self.poses[keep], trans=self.trans[keep], loop=False)

    def mirror(self, rest_pelvis: np.ndarray | None = None) -> Motion:
        """Left/right mirror image: joints swapped, body frame flipped in x, world flipped in y.

        ``rest_pelvis`` (3,) is the pelvis rest joint J0 (model frame; default: the open body's
        for these betas); the translation is mirrored about it (docs/CONVENTIONS.md: rotation about J0).
        """
        n = self.num_frames
        r = rot.aa_to_mat(self.poses.reshape(n, 24, 3))[:, _MIRROR_PERM]
        r[:, 1:] = _FLIP_BODY @ r[:, 1:] @ _FLIP_BODY
        r[:, 0] = _FLIP_WORLD @ r[:, 0] @ _FLIP_BODY
        if rest_pelvis is None:
            rest_pelvis = rest_joints(self.betas)[0]
        j0 = np.asarray(rest_pelvis, dtype=np.float64)
        trans = (self.trans + j0) @ _FLIP_WORLD.T - j0
        return replace(self, poses=rot.mat_to_aa(r).reshape(n, 72), trans=trans, name=f"{self.name}_mirrored")

    def save(self, path: str | os.PathLike) -> Path:
        """Write the native .npz (atomic). Keys: poses, trans, fps, betas, gender, name, source, loop, format."""
        path = Path(path)
        if path.suffix != ".npz":
            raise fail(str(path), None, "a .npz file name for the native motion format")
        with atomic_path(path, suffix=".npz") as tmp:
            with open(tmp, "wb") as f:
                np.savez(
                    f, format=NATIVE_FORMAT, poses=self.poses, trans=self.trans, fps=self.fps,
                    betas=np.zeros(0) if self.betas is None else self.betas, gender=self.gender or "",
                    name=self.name, source=self.source, loop=self.loop,
                )  # fmt: skip
        return path

    def to_bvh(self, path: str | os.PathLike, body: str = "open") -> Path:
        """Export to BVH (SMPL skeleton of ``body`` with these betas, y-up, centimetres)."""
        return save_bvh(self, path, body=body)


def load_native(path: str | os.PathLike, data: dict) -> Motion:
    """Build a Motion from an opened native .npz (``data`` maps key -> array)."""
    for key in ("poses", "trans", "fps"):
        if key not in data:
            raise fail(str(path), key, "a key of the native motion format")
    betas = np.asarray(data["betas"]) if "betas" in data else np.zeros(0)
    return Motion(
        poses=data["poses"], trans=data["trans"], fps=float(data["fps"]),
        betas=betas if betas.size else None, gender=str(data.get("gender", "")) or None,
        name=str(data.get("name", Path(path).stem)), source=str(path), loop=bool(data.get("loop", False)),
    )  # fmt: skip
