"""The arrays that define an SMPL-format body, read from SMPL-keyed dicts and from our compact file.

``BodyArrays`` is the one in-memory form every loader produces (numpy, float64 geometry):
v_template (V, 3) m, shapedirs (V, 3, K) m per unit beta, posedirs (V, 3, 207) or None,
j_regressor (24, V) dense rows, weights (V, 24), parents (24,), faces (F, 3). Frame: SMPL model
frame (y-up, facing +z, left at +x), T-pose rest.

SMPL-H (52 joints) and SMPL-X (55 joints) files are reduced to SMPL's 24 joints: the first 22
body joints are shared; each hand's finger joints fold into L_hand / R_hand (weights summed,
joint at the middle finger's base); SMPL-X jaw and eyes fold into head.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import scipy.sparse

from simlidar.body.skeleton import NUM_JOINTS, SMPL_PARENTS
from simlidar.errors import fail

OPEN_FORMAT = "simlidar-open-body/1"
SMPL_KEYS = ("v_template", "shapedirs", "J_regressor", "weights", "kintree_table", "f")


@dataclass
class BodyArrays:
    v_template: np.ndarray
    shapedirs: np.ndarray
    posedirs: np.ndarray | None
    j_regressor: np.ndarray
    weights: np.ndarray
    faces: np.ndarray
    parents: np.ndarray = field(default_factory=lambda: np.array(SMPL_PARENTS, dtype=np.int64))
    source: str = ""
    meta: dict = field(default_factory=dict)

    @property
    def num_vertices(self) -> int:
        return int(self.v_template.shape[0])

    @property
    def num_betas(self) -> int:
        return int(self.shapedirs.shape[2])


# SMPL-H / SMPL-X -> SMPL: for each of the 24 joints, the source joints whose weights it takes,
# and the source joint whose regressor row gives its position.
def _collapse_plan(n: int) -> tuple[list[list[int]], list[int]] | None:
    if n == NUM_JOINTS:
        return None
    if n == 52:  # SMPL-H: 22 body, 15 left-hand (22..36), 15 right-hand (37..51) joints
        left, right, extra_head = list(range(22, 37)), list(range(37, 52)), []
        l_mid, r_mid = 25, 40  # left_middle1, right_middle1
    elif n == 55:  # SMPL-X: 22 body, jaw, eyes, 15 + 15 hand joints
        left, right, extra_head = list(range(25, 40)), list(range(40, 55)), [22, 23, 24]
        l_mid, r_mid = 28, 43
    else:
        return None
    groups = [[j] for j in range(22)] + [left, right]
    groups[15] = [15] + extra_head
    return groups, list(range(22)) + [l_mid, r_mid]


def _dense(a, source: str, key: str) -> np.ndarray:
    if scipy.sparse.issparse(a):
        return np.ascontiguousarray(a.toarray(), dtype=np.float64)
    try:
        return np.ascontiguousarray(a, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise fail(source, key, f"a numeric array (got {type(a).__name__})") from e


def from_smpl_dict(d: dict, source: str) -> BodyArrays:
    """Build BodyArrays from a dict with the official SMPL key names (pickle or .npz)."""
    missing = [k for k in SMPL_KEYS if k not in d]
    if missing:
        raise fail(source, missing[0], f"an SMPL model key (file has {sorted(map(str, d))[:12]})")
    v_template = _dense(d["v_template"], source, "v_template")
    nv = v_template.shape[0]
    if v_template.ndim != 2 or v_template.shape[1] != 3:
        raise fail(source, "v_template", f"shape (V, 3), got {v_template.shape}")
    shapedirs = _dense(d["shapedirs"], source, "shapedirs")
    if shapedirs.ndim != 3 or shapedirs.shape[:2] != (nv, 3):
        raise fail(source, "shapedirs", f"shape ({nv}, 3, K), got {shapedirs.shape}")
    weights = _dense(d["weights"], source, "weights")
    jreg = _dense(d["J_regressor"], source, "J_regressor")
    kt = np.asarray(d["kintree_table"]).astype(np.int64)
    nj = weights.shape[1] if weights.ndim == 2 else -1
    if weights.shape != (nv, nj) or jreg.shape != (nj, nv) or kt.shape != (2, nj):
        raise fail(source, "weights/J_regressor/kintree_table", f"shapes (V, J)/(J, V)/(2, J) with V={nv}")
    faces = np.asarray(d["f"]).astype(np.int64)
    if faces.ndim != 2 or faces.shape[1] != 3 or faces.min() < 0 or faces.max() >= nv:
        raise fail(source, "f", f"(F, 3) vertex indices in [0, {nv})")
    posedirs = _dense(d["posedirs"], source, "posedirs") if d.get("posedirs") is not None else None
    plan = _collapse_plan(nj)
    if plan is not None:
        groups, reg_rows = plan
        weights = np.stack([weights[:, g].sum(1) for g in groups], axis=1)
        jreg = jreg[reg_rows]
        if posedirs is not None:  # keep the 21 body joints' correctives; hands get none
            posedirs = np.concatenate([posedirs[:, :, : 21 * 9], np.zeros((nv, 3, 18))], axis=2)
    elif nj != NUM_JOINTS:
        raise fail(source, "kintree_table", f"24 (SMPL), 52 (SMPL-H) or 55 (SMPL-X) joints, got {nj}")
    if plan is None:
        parents = kt[0].copy()
        parents[0] = -1
        if tuple(parents.tolist()) != SMPL_PARENTS:
            raise fail(source, "kintree_table", f"the SMPL tree {list(SMPL_PARENTS)}")
    if posedirs is not None and posedirs.shape != (nv, 3, (NUM_JOINTS - 1) * 9):
        raise fail(source, "posedirs", f"shape ({nv}, 3, 207), got {posedirs.shape}")
    return BodyArrays(v_template, shapedirs, posedirs, jreg, weights, faces, source=source)


def read_smpl_npz(path: Path) -> BodyArrays:
    """Read an SMPL .npz conversion (official key names) or our compact open-body file."""
    try:
        with np.load(path, allow_pickle=False) as z:
            d = {k: z[k] for k in z.files}
    except ValueError as e:
        raise fail(str(path), None, f"an .npz without pickled objects ({e})") from e
    except (OSError, EOFError) as e:
        raise fail(str(path), None, f"a readable .npz file ({e})") from e
    if "format" in d:
        return _from_open_dict(d, str(path))
    return from_smpl_dict(d, str(path))


def write_open_npz(path: Path, a: BodyArrays) -> None:
    """Write BodyArrays compactly: float32 geometry, sparse skin weights and regressor, uint16 faces."""
    from simlidar.atomic import atomic_path

    k = int((a.weights > 0).sum(1).max())
    order = np.argsort(-a.weights, axis=1, kind="stable")[:, :k]
    w_val = np.take_along_axis(a.weights, order, axis=1)
    jr = scipy.sparse.coo_matrix(a.j_regressor)
    arrays = dict(
        format=np.array(OPEN_FORMAT),
        meta=np.array(json.dumps(a.meta, sort_keys=True)),
        v_template=a.v_template.astype(np.float32),
        shapedirs=a.shapedirs.astype(np.float32),
        faces=a.faces.astype(np.uint16 if a.num_vertices < 65536 else np.int32),
        weight_joints=order.astype(np.uint8),
        weight_values=w_val.astype(np.float32),
        jreg_rows=jr.row.astype(np.uint8),
        jreg_cols=jr.col.astype(np.int32),
        jreg_values=jr.data.astype(np.float64),
    )
    with atomic_path(path, suffix=".npz") as tmp:
        with open(tmp, "wb") as f:
            np.savez_compressed(f, **arrays)
        tmp.chmod(0o644)  # a package data file: readable by all (mkstemp makes it 0600)


def _from_open_dict(d: dict, source: str) -> BodyArrays:
    if str(d["format"]) != OPEN_FORMAT:
        raise fail(source, "format", f"{OPEN_FORMAT!r}, got {str(d['format'])!r}")
    v_template = d["v_template"].astype(np.float64)
    nv = v_template.shape[0]
    weights = np.zeros((nv, NUM_JOINTS))
    np.put_along_axis(weights, d["weight_joints"].astype(np.int64), d["weight_values"].astype(np.float64), axis=1)
    jreg = np.zeros((NUM_JOINTS, nv))
    jreg[d["jreg_rows"].astype(np.int64), d["jreg_cols"].astype(np.int64)] = d["jreg_values"]
    meta = json.loads(str(d["meta"]))
    return BodyArrays(
        v_template=v_template,
        shapedirs=d["shapedirs"].astype(np.float64),
        posedirs=None,
        j_regressor=jreg,
        weights=weights,
        faces=d["faces"].astype(np.int64),
        source=meta.get("source", source),
        meta=meta,
    )
