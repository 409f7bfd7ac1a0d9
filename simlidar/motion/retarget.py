"""BVH -> SMPL retargeting: units, up axis, joint mapping, rest-pose correction.

Method. Source FK gives global rotations Q_j (F frames, file axes). A fixed rotation A carries
the file's up axis to +z. At the source's rest (all channels zero) the SMPL joint j is given the
global rotation G_j^rest = D_j M, where M stands the SMPL body in the source's rest facing and
D_j turns SMPL's rest bones from j onto the source's rest bones (the smallest rotation for one
child, a least-squares fit for several): this absorbs T- versus A-pose and any bone layout. Then
G_j(t) = A Q_j(t) A^T G_j^rest, so every bone turns exactly as the source's does, and local
rotations are G_parent^T G_j. SMPL joints with no source joint keep their parent's orientation
(identity local rotation). The root trajectory is scaled by SMPL's leg length over the source's
so that feet stay put on the ground.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from simlidar.body import SMPL_JOINT_NAMES, SMPL_PARENTS
from simlidar.errors import SimlidarError, fail
from simlidar.limits import read_yaml
from simlidar.motion import kinematics, rot
from simlidar.motion.bvh import BvhData
from simlidar.motion.motion import Motion
from simlidar.motion.skeleton_names import REQUIRED, SPINE, detect_family, map_by_family

UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001, "in": 0.0254, "ft": 0.3048}
_TYPICAL_HEIGHT_M = 1.6  # rest-skeleton extent used to guess units
_IDX = {n: i for i, n in enumerate(SMPL_JOINT_NAMES)}


def read_mapping(mapping, source: str) -> dict[str, str]:
    """A user mapping (dict or YAML path): source joint name -> SMPL joint name."""
    if isinstance(mapping, (str, os.PathLike)):
        source, mapping = str(mapping), read_yaml(mapping, "joint mapping")  # bounded: simlidar.limits
    if not isinstance(mapping, dict):
        raise fail(source, "mapping", "a YAML mapping of source joint name -> SMPL joint name")
    bad = [v for v in mapping.values() if v not in _IDX]
    if bad:
        raise fail(source, "mapping", f"SMPL joint names from {list(SMPL_JOINT_NAMES)}, got {bad}")
    return {str(k): str(v) for k, v in mapping.items()}


def joint_map(bvh: BvhData, mapping=None) -> dict[str, int]:
    """SMPL joint name -> source joint index (name families, spine chain, user mapping on top)."""
    family = detect_family(bvh.names)
    found = map_by_family(bvh.names, family) if family else {}
    if mapping is not None:
        user = read_mapping(mapping, bvh.path)
        unknown = [k for k in user if k not in bvh.names]
        if unknown:
            raise fail(bvh.path, "mapping", f"source joints of this file, unknown: {unknown}")
        for src, smpl in user.items():
            found[smpl] = bvh.names.index(src)
    if "pelvis" in found and "neck" in found and not any(s in found for s in SPINE):
        chain = []
        j = bvh.parents[found["neck"]]
        while j >= 0 and j != found["pelvis"]:
            chain.append(j)
            j = bvh.parents[j]
        chain = chain[::-1]
        picks = {1: {"spine3": 0}, 2: {"spine1": 0, "spine3": 1}}.get(len(chain))
        if picks is None and chain:
            picks = {"spine1": 0, "spine2": len(chain) // 2, "spine3": len(chain) - 1}
        for smpl, k in (picks or {}).items():
            found[smpl] = chain[k]
    missing = [n for n in REQUIRED if n not in found]
    if missing:
        used = set(found.values())
        unmapped = [n for i, n in enumerate(bvh.names) if i not in used]
        raise SimlidarError(
            f"{bvh.path}: joints: cannot map SMPL joints {missing} (skeleton family "
            f"{family or 'unknown'}); unmapped source joints: {unmapped}. Pass a YAML mapping "
            f"'source joint: SMPL joint' with load_motion(path, mapping='map.yaml') "
            f"or `--mapping map.yaml`"
        )
    return found


def _up_rotation(rest: np.ndarray, up_vec: np.ndarray) -> np.ndarray:
    """A proper rotation whose third row is the file's dominant up axis (maps it to +z)."""
    k = int(np.argmax(np.abs(up_vec)))
    r3 = np.zeros(3)
    r3[k] = np.sign(up_vec[k])
    r1 = np.zeros(3)
    r1[0 if k != 0 else 1] = 1.0  # y-up files: x stays x, -z becomes y (a +90 deg turn about x)
    r2 = np.cross(r3, r1)
    return np.stack([r1, r2, r3])


def _fit_rotation(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Rotation D with D a_i ~ b_i (unit rows), Kabsch for >= 2 pairs, smallest rotation for 1."""
    if len(a) == 1:
        return rot.aim(a[0], b[0])
    u, _, vt = np.linalg.svd(b.T @ a)
    d = np.sign(np.linalg.det(u @ vt))
    return u @ np.diag([1.0, 1.0, d]) @ vt


def guess_units(rest: np.ndarray) -> str:
    """The unit whose reading of the rest skeleton's largest extent is nearest a human height."""
    extent = float(np.ptp(rest, axis=0).max())
    return min(UNITS, key=lambda u: abs(np.log(max(extent * UNITS[u], 1e-9) / _TYPICAL_HEIGHT_M)))


def retarget_bvh(bvh: BvhData, mapping=None, units: str | None = None, betas=None, body: str = "open") -> Motion:
    """Retarget a parsed BVH onto the SMPL skeleton of ``body`` -> Motion at the file's frame rate."""
    found = joint_map(bvh, mapping)
    rest_src = bvh.rest_positions()
    if units is None:
        units = guess_units(rest_src)
    if units not in UNITS:
        raise fail(bvh.path, "units", f"one of {list(UNITS)}, got {units!r}")
    scale = UNITS[units]
    src = {k: v for k, v in found.items()}
    ankles = (rest_src[src["L_ankle"]] + rest_src[src["R_ankle"]]) / 2
    a = _up_rotation(rest_src, rest_src[src["head"]] - ankles)
    rest_w = rest_src @ a.T * scale  # source rest in the z-up world, metres
    rest_smpl = kinematics.rest_joints(betas, body)

    left = rest_w[src["L_hip"]] - rest_w[src["R_hip"]]
    left[2] = 0.0
    left /= np.linalg.norm(left)
    up = np.array([0.0, 0.0, 1.0])
    m = np.stack([left, up, np.cross(left, up)], axis=1)  # body frame -> world at the source's rest

    children = {j: [c for c in range(24) if SMPL_PARENTS[c] == j] for j in range(24)}

    def mapped_descendant(c: int) -> int | None:
        while c not in [_IDX[n] for n in src]:
            if not children[c]:
                return None
            c = children[c][0]
        return c

    names = {_IDX[n]: i for n, i in src.items()}
    g_rest = np.empty((24, 3, 3))
    orient_src = np.empty(24, dtype=int)
    for j in range(24):
        p = SMPL_PARENTS[j]
        if j not in names:
            g_rest[j] = g_rest[p]
            orient_src[j] = orient_src[p]
            continue
        orient_src[j] = names[j]
        pairs_s, pairs_t = [], []
        for c in children[j]:
            d = mapped_descendant(c)
            if d is None:
                continue
            vs = rest_w[names[d]] - rest_w[names[j]]
            vt = m @ (rest_smpl[d] - rest_smpl[j])
            if np.linalg.norm(vs) > 1e-6 and np.linalg.norm(vt) > 1e-6:
                pairs_s.append(vs / np.linalg.norm(vs))
                pairs_t.append(vt / np.linalg.norm(vt))
        if pairs_s:
            g_rest[j] = _fit_rotation(np.array(pairs_t), np.array(pairs_s)) @ m
        else:
            g_rest[j] = g_rest[p] if p >= 0 else m

    pos, q = bvh.forward_kinematics()
    g = a @ q[:, orient_src] @ a.T @ g_rest  # (F, 24, 3, 3) SMPL global rotations, world
    local = g.copy()
    parents = np.array(SMPL_PARENTS[1:])
    local[:, 1:] = np.swapaxes(g[:, parents], -1, -2) @ g[:, 1:]

    def leg(r, ids) -> float:
        return sum(float(np.linalg.norm(r[ids[k]] - r[ids[k + 1]])) for k in range(2))

    leg_src = leg(rest_w, [src["L_hip"], src["L_knee"], src["L_ankle"]])
    leg_smpl = leg(rest_smpl, [_IDX["L_hip"], _IDX["L_knee"], _IDX["L_ankle"]])
    pelvis_w = pos[:, src["pelvis"]] @ a.T * scale * (leg_smpl / leg_src)
    trans = pelvis_w - rest_smpl[0]
    poses = rot.mat_to_aa(local).reshape(-1, 72)
    fps = 1.0 / bvh.frame_time
    if abs(fps - round(fps)) < 1e-4 * fps:  # "0.0333333" means 30 Hz
        fps = float(round(fps))
    return Motion(poses, trans, fps, betas=betas, name=Path(bvh.path).stem, source=bvh.path)
