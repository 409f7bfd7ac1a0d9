"""Motion -> BVH: the SMPL skeleton of the body (with the motion's betas), y-up, centimetres.

Joint names are SMPL's (``pelvis``, ``L_hip``, ...); every joint has ``Zrotation Yrotation
Xrotation`` channels (R = Rz Ry Rx), the root also ``X/Y/Zposition``. The z-up world is turned
to BVH's y-up by a -90 degree rotation about x. Reading the file back gives the same joints.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from simlidar.atomic import write_text_atomic
from simlidar.body import SMPL_JOINT_NAMES, SMPL_PARENTS
from simlidar.motion import kinematics, rot

_TO_Y_UP = np.array([[1.0, 0, 0], [0, 0, 1.0], [0, -1.0, 0]])  # world z-up -> BVH y-up
_ORDER = "ZYX"
_CM = 100.0
_END_SITES = {15: (0, 10.0, 0), 10: (0, 0, 5.0), 11: (0, 0, 5.0), 22: (8.0, 0, 0), 23: (-8.0, 0, 0)}


def save_bvh(motion, path: str | os.PathLike, body: str = "open") -> Path:
    """Write ``motion`` to a BVH file (atomic) and return its path."""
    path = Path(path)
    rest = kinematics.rest_joints(motion.betas, body)
    children = {j: [c for c in range(24) if SMPL_PARENTS[c] == j] for j in range(24)}
    lines = ["HIERARCHY"]

    def fmt(v) -> str:
        return " ".join(f"{x:.6f}" for x in v)

    def emit(j: int, depth: int) -> None:
        pad = "  " * depth
        p = SMPL_PARENTS[j]
        off = (rest[j] - (rest[p] if p >= 0 else 0.0)) * _CM
        lines.append(f"{pad}{'ROOT' if p < 0 else 'JOINT'} {SMPL_JOINT_NAMES[j]}")
        lines.append(f"{pad}{{")
        lines.append(f"{pad}  OFFSET {fmt(off)}")
        chans = "Zrotation Yrotation Xrotation"
        lines.append(f"{pad}  CHANNELS 6 Xposition Yposition Zposition {chans}" if p < 0 else f"{pad}  CHANNELS 3 {chans}")
        for c in children[j]:
            emit(c, depth + 1)
        if not children[j]:
            lines.extend([f"{pad}  End Site", f"{pad}  {{", f"{pad}    OFFSET {fmt(_END_SITES.get(j, (0, 5.0, 0)))}", f"{pad}  }}"])
        lines.append(f"{pad}}}")

    emit(0, 0)
    n = motion.num_frames
    local = rot.aa_to_mat(motion.poses.reshape(n, 24, 3))
    local[:, 0] = _TO_Y_UP @ local[:, 0]
    order = [j for j in _dfs(children)]
    angles = np.degrees(rot.to_euler(_ORDER, local[:, order]))  # (T, 24, 3)
    root_pos = (motion.trans + rest[0]) @ _TO_Y_UP.T * _CM
    values = np.concatenate([root_pos, angles.reshape(n, -1)], axis=1)
    lines += ["MOTION", f"Frames: {n}", f"Frame Time: {1.0 / motion.fps:.12g}"]
    lines += [" ".join(f"{x:.6f}" for x in row) for row in values]
    write_text_atomic(path, "\n".join(lines) + "\n")
    return path


def _dfs(children: dict[int, list[int]], j: int = 0):
    yield j
    for c in children[j]:
        yield from _dfs(children, c)
