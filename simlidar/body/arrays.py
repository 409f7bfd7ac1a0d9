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

from simlidar.atomic import atomic_path
from simlidar.body.skeleton import NUM_JOINTS, SMPL_PARENTS
from simlidar.errors import fail
from simlidar.limits import check_memory, npz_members, parse_json, read_npz

OPEN_FORMAT = "simlidar-open-body/1"
SMPL_KEYS = ("v_template", "shapedirs", "J_regressor", "weights", "kintree_table", "f")
OPEN_KEYS = ("v_template", "shapedirs", "faces", "weight_joints", "weight_values", "jreg_rows", "jreg_cols", "jreg_values")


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


def _shape(a) -> tuple[int, ...]:
    """The shape of an array or a scipy.sparse matrix (read, not converted), or of a nested list;
    ``()`` for a ragged list or any other value (a wrong shape wherever an array is expected)."""
    shape = getattr(a, "shape", None)
    if shape is None:
        try:
            shape = np.shape(a)
        except ValueError:  # ragged
            return ()
    return tuple(int(n) for n in shape)


def _check_body_memory(source: str, nv: int, floats_per_vertex: int, nf: int) -> None:
    """Refuse a body whose float64 arrays (``floats_per_vertex`` values a vertex) and faces could
    not fit in memory: a compressed file may declare any vertex count over a few bytes."""
    check_memory(source, "v_template", 8.0 * (nv * floats_per_vertex + 3 * nf), f"a body model of {nv:,} vertices")


def check_smpl_shapes(shapes: dict[str, tuple[int, ...]], source: str) -> None:
    """Refuse, in one line and before any array is converted, SMPL arrays whose shapes do not agree
    with each other (V vertices, J joints, K betas, F faces) or whose float64 copies could not fit
    in memory. ``shapes``: key -> shape of an SMPL-keyed dict."""
    missing = [k for k in SMPL_KEYS if k not in shapes]
    if missing:
        raise fail(source, missing[0], f"an SMPL model key (file has {sorted(map(str, shapes))[:12]})")
    vt = shapes["v_template"]
    if len(vt) != 2 or vt[1] != 3 or vt[0] < 1:
        raise fail(source, "v_template", f"shape (V, 3) with V >= 1, got {vt}")
    nv = vt[0]
    sd = shapes["shapedirs"]
    if len(sd) != 3 or sd[:2] != (nv, 3):
        raise fail(source, "shapedirs", f"shape ({nv}, 3, K), got {sd}")
    w, jr, kt = shapes["weights"], shapes["J_regressor"], shapes["kintree_table"]
    nj = w[1] if len(w) == 2 else -1
    if w != (nv, nj) or jr != (nj, nv) or kt != (2, nj):
        raise fail(source, "weights/J_regressor/kintree_table", f"shapes (V, J)/(J, V)/(2, J) with V={nv}, got {w}/{jr}/{kt}")
    f = shapes["f"]
    if len(f) != 2 or f[1] != 3 or f[0] < 1:
        raise fail(source, "f", f"shape (F, 3) with F >= 1, got {f}")
    pd = shapes.get("posedirs")
    if pd is not None and (len(pd) != 3 or pd[:2] != (nv, 3)):
        raise fail(source, "posedirs", f"shape ({nv}, 3, P), got {pd}")
    _check_body_memory(source, nv, 3 + 3 * sd[2] + 2 * nj + (3 * pd[2] if pd else 0), f[0])


def from_smpl_dict(d: dict, source: str) -> BodyArrays:
    """Build BodyArrays from a dict with the official SMPL key names (pickle or .npz)."""
    check_smpl_shapes({k: _shape(v) for k, v in d.items() if v is not None}, source)
    v_template = _dense(d["v_template"], source, "v_template")
    nv = v_template.shape[0]
    shapedirs = _dense(d["shapedirs"], source, "shapedirs")
    weights = _dense(d["weights"], source, "weights")
    jreg = _dense(d["J_regressor"], source, "J_regressor")
    kt = np.asarray(d["kintree_table"]).astype(np.int64)
    nj = weights.shape[1]
    faces = np.asarray(d["f"]).astype(np.int64)
    if faces.min() < 0 or faces.max() >= nv:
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
    """Read an SMPL .npz conversion (official key names) or our compact open-body file; the
    arrays' declared shapes are checked (against the file, each other and memory) before any is read."""
    shapes = {k: shape for k, (shape, _) in npz_members(path, "body model").items()}
    if "format" in shapes:
        _check_open_shapes(shapes, str(path))
    else:
        check_smpl_shapes(shapes, str(path))
    d = read_npz(path, "body model")
    if "format" in d:
        return _from_open_dict(d, str(path))
    return from_smpl_dict(d, str(path))


def write_open_npz(path: Path, a: BodyArrays) -> None:
    """Write BodyArrays compactly: float32 geometry, sparse skin weights and regressor, uint16 faces."""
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


def _check_open_shapes(shapes: dict[str, tuple[int, ...]], source: str) -> None:
    """Refuse, in one line, an open-body file whose arrays' shapes do not agree (V vertices, F faces,
    k weights a vertex, one row, column and value a regressor entry) or could not fit in memory."""
    missing = [k for k in OPEN_KEYS if k not in shapes]
    if missing:
        raise fail(source, missing[0], f"a key of a {OPEN_FORMAT!r} file (file has {sorted(shapes)[:12]})")
    vt, sd, faces = shapes["v_template"], shapes["shapedirs"], shapes["faces"]
    if len(vt) != 2 or vt[1] != 3 or vt[0] < 1:
        raise fail(source, "v_template", f"shape (V, 3) with V >= 1, got {vt}")
    nv = vt[0]
    if len(sd) != 3 or sd[:2] != (nv, 3):
        raise fail(source, "shapedirs", f"shape ({nv}, 3, K), got {sd}")
    if len(faces) != 2 or faces[1] != 3 or faces[0] < 1:
        raise fail(source, "faces", f"shape (F, 3) with F >= 1, got {faces}")
    wj, wv = shapes["weight_joints"], shapes["weight_values"]
    if len(wj) != 2 or wj[0] != nv or wv != wj:
        raise fail(source, "weight_joints/weight_values", f"two arrays of shape ({nv}, k), got {wj}/{wv}")
    rows, cols, vals = shapes["jreg_rows"], shapes["jreg_cols"], shapes["jreg_values"]
    if len(rows) != 1 or cols != rows or vals != rows:
        raise fail(source, "jreg_rows/jreg_cols/jreg_values", f"three arrays of one shape (N,), got {rows}/{cols}/{vals}")
    _check_body_memory(source, nv, 3 + 3 * sd[2] + 2 * NUM_JOINTS, faces[0])


def _from_open_dict(d: dict, source: str) -> BodyArrays:
    if str(d["format"]) != OPEN_FORMAT:
        raise fail(source, "format", f"{OPEN_FORMAT!r}, got {str(d['format'])!r}")
    _check_open_shapes({k: _shape(d[k]) for k in OPEN_KEYS if k in d}, source)
    v_template = d["v_template"].astype(np.float64)
    nv = v_template.shape[0]
    joints, rows, cols = (d[k].astype(np.int64) for k in ("weight_joints", "jreg_rows", "jreg_cols"))
    faces = d["faces"].astype(np.int64)
    for key, a, end in (("weight_joints", joints, NUM_JOINTS), ("jreg_rows", rows, NUM_JOINTS), ("jreg_cols", cols, nv),
                        ("faces", faces, nv)):  # fmt: skip
        if a.size and (a.min() < 0 or a.max() >= end):
            raise fail(source, key, f"indices in [0, {end})")
    weights = np.zeros((nv, NUM_JOINTS))
    np.put_along_axis(weights, joints, d["weight_values"].astype(np.float64), axis=1)
    jreg = np.zeros((NUM_JOINTS, nv))
    jreg[rows, cols] = d["jreg_values"]
    meta = parse_json(str(d["meta"]), f"{source}: meta") if "meta" in d else {}
    if not isinstance(meta, dict):
        raise fail(source, "meta", "a JSON object")
    return BodyArrays(
        v_template=v_template,
        shapedirs=d["shapedirs"].astype(np.float64),
        posedirs=None,
        j_regressor=jreg,
        weights=weights,
        faces=faces,
        source=meta.get("source", source),
        meta=meta,
    )
