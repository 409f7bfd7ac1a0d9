"""Build the open body (``open_body.npz``) from the ``anny`` package, re-rigged onto SMPL's skeleton.

Needs the optional extra ``anny`` (``pip install simlidar[build-body]``); ordinary use reads the
shipped file and needs neither anny nor its dependencies.

Recipe (all geometry in metres, SMPL model frame: y-up, facing +z, left at +x):
1. Sample phenotypes with anny's WHO-calibrated ``SimpleShapeDistribution`` over a morphological
   age range (adults 18-65 years; children 4-12 for ``open-child``), seeded.
2. Anny's rest mesh (z-up, facing -y, A-pose) -> SMPL frame by -90 deg about x. Its quads are
   split along the shorter diagonal by ``canonical_triangles`` (anny's own split breaks ties of the
   symmetric mesh by float rounding, which differs between CPUs).
3. Anny's 104 bones are grouped into the 24 SMPL joints (weights summed per group); SMPL joints
   sit at the heads of the anny bones listed in ``JOINT_BONES``.
4. Each sample is re-posed from the A-pose into a T-pose with our own LBS (the upper arm,
   forearm and hand segments aligned with +x on the left, -x on the right); legs and feet are
   anny's (straight, soles flat).
5. One global offset puts the mean body's pelvis joint at SMPL's place, (0, -0.22, 0.03).
6. PCA over the T-posed vertices: template = PCA mean; 10 components scaled by their standard
   deviation (beta ~ N(0, 1) reproduces the sampled population), signed so that beta_1 grows
   height, and the others so that their largest entry is positive.
7. A sparse convex joint regressor (rows >= 0, summing to 1) fitted by NNLS over the 1000
   vertices nearest each joint, across all samples.
No pose blend shapes (anny has none).

The bytes depend on the packages that compute them: the file's ``meta.built_with`` records the
versions of anny, torch, numpy and scipy that built it (``BUILD_PACKAGES``), and anny's model cache
is kept per anny version (anny's own cache key does not include its version, so a cache left by
another release would be loaded silently).
"""

from __future__ import annotations

import os
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import numpy as np
import torch
from scipy.optimize import nnls
from scipy.spatial import cKDTree

from simlidar.body.arrays import BodyArrays
from simlidar.body.lbs import forward_kinematics, skin
from simlidar.body.rotations import axis_angle_to_matrix
from simlidar.body.skeleton import JOINT_INDEX, NUM_JOINTS, SMPL_JOINT_NAMES, SMPL_PARENTS
from simlidar.errors import fail

AGE_RANGES = {"open": (18.0, 65.0), "open-child": (4.0, 12.0)}  # morphological age, years
PELVIS_AT = np.array([0.0, -0.22, 0.03])
NUM_BETAS = 10
REGRESSOR_NEIGHBOURS = 1000
BUILD_PACKAGES = ("anny", "torch", "numpy", "scipy")  # what the built arrays depend on
ATTRIBUTION = (
    "Derived from anny (NAVER LABS, Apache-2.0 code) over MakeHuman assets (CC0); "
    "re-rigged onto the SMPL skeleton by simlidar"
)

# anny bone name (side suffix stripped) prefix -> SMPL joint (side added where the bone has one)
_BONE_GROUPS: list[tuple[str, str]] = [
    ("root", "pelvis"), ("pelvis", "pelvis"), ("spine05", "pelvis"), ("spine04", "spine1"),
    ("spine03", "spine1"), ("spine02", "spine2"), ("spine01", "spine3"), ("upperleg", "hip"),
    ("lowerleg", "knee"), ("foot", "ankle"), ("toe", "foot"), ("neck", "neck"), ("head", "head"),
    ("eye", "head"), ("clavicle", "collar"), ("shoulder01", "shoulder"), ("upperarm", "shoulder"),
    ("lowerarm", "elbow"), ("wrist", "wrist"), ("metacarpal", "wrist"), ("finger", "hand"),
]  # fmt: skip

# SMPL joint -> anny bones whose heads (mean) place it ({s} = side suffix L/R)
JOINT_BONES: dict[str, list[str]] = {
    "pelvis": ["root"], "hip": ["upperleg01.{s}"], "spine1": ["spine04"], "knee": ["lowerleg01.{s}"],
    "spine2": ["spine02"], "ankle": ["foot.{s}"], "spine3": ["spine01"],
    "foot": [f"toe{i}-1.{{s}}" for i in range(1, 6)], "neck": ["neck01"], "collar": ["clavicle.{s}"],
    "head": ["head"], "shoulder": ["upperarm01.{s}"], "elbow": ["lowerarm01.{s}"], "wrist": ["wrist.{s}"],
    "hand": [f"finger{i}-1.{{s}}" for i in range(2, 6)],
}  # fmt: skip


def _smpl_joint(generic: str, side: str | None) -> int:
    if generic in JOINT_INDEX:
        return JOINT_INDEX[generic]
    return JOINT_INDEX[f"{side}_{generic}"]


def bone_to_joint(labels: list[str]) -> np.ndarray:
    """Map each anny bone label to its SMPL joint index."""
    out = []
    for name in labels:
        base, _, side = name.partition(".")
        for prefix, generic in _BONE_GROUPS:
            if base.startswith(prefix):
                out.append(_smpl_joint(generic, side or None))
                break
        else:
            raise fail("anny", name, "a bone covered by the SMPL grouping table")
    return np.array(out)


def joint_from_bones(labels: list[str]) -> np.ndarray:
    """(24, 104) averaging matrix: SMPL joint positions as means of anny bone heads."""
    idx = {n: i for i, n in enumerate(labels)}
    m = np.zeros((NUM_JOINTS, len(labels)))
    for j, name in enumerate(SMPL_JOINT_NAMES):
        side, _, generic = name.partition("_") if name[:2] in ("L_", "R_") else ("", "", name)
        bones = [b.format(s=side) for b in JOINT_BONES[generic]]
        m[j, [idx[b] for b in bones]] = 1.0 / len(bones)
    return m


def _align(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Smallest rotations (N, 3, 3) taking directions a (N, 3) onto b (3,)."""
    a = a / np.linalg.norm(a, axis=1, keepdims=True)
    axis = np.cross(a, b)
    s = np.linalg.norm(axis, axis=1, keepdims=True)
    angle = np.arctan2(s[:, 0], a @ b)
    aa = axis / np.maximum(s, 1e-12) * angle[:, None]
    return axis_angle_to_matrix(torch.from_numpy(aa)).numpy()


# arm chains: (segment start joint, segment end joint) rotated at the start joint, in order
_ARM_SEGMENTS = [("shoulder", "elbow"), ("elbow", "wrist"), ("wrist", "hand")]


def tpose_rotations(joints: np.ndarray) -> np.ndarray:
    """Local rotations (N, 24, 3, 3) that lift the A-pose arms into a T-pose (arms along +-x)."""
    n = joints.shape[0]
    local = np.tile(np.eye(3), (n, NUM_JOINTS, 1, 1))
    for side, target in (("L", np.array([1.0, 0, 0])), ("R", np.array([-1.0, 0, 0]))):
        world = np.tile(np.eye(3), (n, 1, 1))  # collar's world rotation: identity
        for a, b in _ARM_SEGMENTS:
            ja, jb = JOINT_INDEX[f"{side}_{a}"], JOINT_INDEX[f"{side}_{b}"]
            d = np.einsum("nij,nj->ni", world, joints[:, jb] - joints[:, ja])
            new_world = _align(d, target) @ world
            local[:, ja] = np.swapaxes(world, 1, 2) @ new_world
            world = new_world
    return local


def _anny_model():
    try:
        # lazy: anny is optional (the build-body extra)
        import anny
        from anny.shape_distribution import SimpleShapeDistribution
    except ImportError as e:
        raise fail("simlidar body build", "anny", "the optional extra: pip install 'simlidar[build-body]'") from e
    # lazy: anny is optional (the build-body extra)
    from anny.paths import DEFAULT_CACHE_PATH, set_anny_cache_path

    base = Path(os.environ.get("ANNY_CACHE_DIR", str(DEFAULT_CACHE_PATH)))
    set_anny_cache_path(base / f"anny-{version('anny')}")
    model = anny.Anny()
    return model, SimpleShapeDistribution(model)


def build_versions() -> dict[str, str]:
    """Installed versions of ``BUILD_PACKAGES`` ("not installed" for a missing one)."""
    out = {}
    for pkg in BUILD_PACKAGES:
        try:
            out[pkg] = version(pkg)
        except PackageNotFoundError:
            out[pkg] = "not installed"
    return out


def sample_tposed(samples: int, seed: int, ages: tuple[float, float], batch: int = 200):
    """T-posed rest vertices (N, V, 3) and joints (N, 24, 3), SMPL frame, plus rig arrays."""
    model, dist = _anny_model()
    dist.morphological_age_distribution = torch.distributions.Uniform(
        torch.tensor(ages[0], dtype=torch.float64), torch.tensor(ages[1], dtype=torch.float64)
    )
    labels = list(model.bone_labels)
    b2j = bone_to_joint(labels)
    jmix = joint_from_bones(labels)
    idx = model.vertex_bone_indices.numpy()
    w = model.vertex_bone_weights.numpy()
    weights = np.zeros((idx.shape[0], NUM_JOINTS))
    np.add.at(weights, (np.repeat(np.arange(idx.shape[0]), idx.shape[1]), b2j[idx].ravel()), w.ravel())
    weights /= weights.sum(1, keepdims=True)
    to_smpl = np.array([[1.0, 0, 0], [0, 0, 1.0], [0, -1.0, 0]])  # -90 deg about x
    torch.manual_seed(seed)
    verts, joints = [], []
    wt = torch.from_numpy(weights)
    for start in range(0, samples, batch):
        b = min(batch, samples - start)
        _, phenotypes = dist.sample(b)
        with torch.no_grad():
            out = model(pose_parameters=torch.eye(4, dtype=torch.float64).expand(b, len(labels), 4, 4), phenotype_kwargs=phenotypes)
        v = out["rest_vertices"].numpy() @ to_smpl.T
        j = np.einsum("jb,nbd->njd", jmix, out["rest_bone_heads"].numpy() @ to_smpl.T)
        rot = torch.from_numpy(tpose_rotations(j))
        posed_j, tr = forward_kinematics(rot, torch.from_numpy(j), list(SMPL_PARENTS))
        verts.append(skin(torch.from_numpy(v), tr, wt).numpy())
        joints.append(posed_j.numpy())
    faces = canonical_triangles(model.faces.numpy().astype(np.int64), model.template_vertices.numpy())
    return np.concatenate(verts), np.concatenate(joints), weights, faces


QUAD_TIE = 1e-9  # relative gap in squared diagonal length under which a quad's two diagonals are a tie


def canonical_triangles(faces: np.ndarray, vertices: np.ndarray) -> np.ndarray:
    """Anny's triangles with every quad split the same way on every machine.

    Anny splits each quad (a, b, c, d) into ``[a, b, c], [c, d, a]`` when the a-c diagonal is the
    shorter (``torch.linalg.norm(a - c) < norm(b - d)``), else into ``[a, b, d], [d, b, c]``, and
    emits the two triangles side by side. On its mirror-symmetric mesh 56 quads have diagonals equal
    to within a few ulp (the next gap is over 1e-6), so the vectorised norm's rounding decides them,
    and it differs between CPUs (AVX2 and AVX-512 split 6 quads differently). Here each quad is
    recovered from its pair and split again from squared lengths in float64 (elementwise IEEE
    arithmetic, identical everywhere): along a-c only when that diagonal is shorter by more than
    ``QUAD_TIE`` (relative), along b-d otherwise. ``faces`` (F, 3), ``vertices`` (V, 3) any frame.
    """
    if len(faces) % 2:
        raise fail("simlidar body build", "anny faces", f"triangles in quad pairs (an odd count: {len(faces)})")
    t1, t2 = faces[0::2], faces[1::2]
    split_ac = (t2[:, 0] == t1[:, 2]) & (t2[:, 2] == t1[:, 0])
    split_bd = (t2[:, 0] == t1[:, 2]) & (t2[:, 1] == t1[:, 1])
    if not np.all(split_ac ^ split_bd):
        raise fail("simlidar body build", "anny faces", "triangles emitted as quad pairs (this anny release orders them otherwise)")
    a, b = t1[:, 0], t1[:, 1]
    c = np.where(split_ac, t1[:, 2], t2[:, 2])
    d = np.where(split_ac, t2[:, 1], t1[:, 2])
    v = np.asarray(vertices, dtype=np.float64)

    def length2(i: np.ndarray, j: np.ndarray) -> np.ndarray:
        e = v[i] - v[j]
        return e[:, 0] * e[:, 0] + e[:, 1] * e[:, 1] + e[:, 2] * e[:, 2]  # no reduction: the same order everywhere

    ac, bd = length2(a, c), length2(b, d)
    along_ac = ac < bd * (1.0 - QUAD_TIE)
    first = np.where(along_ac[:, None], np.stack([a, b, c], 1), np.stack([a, b, d], 1))
    second = np.where(along_ac[:, None], np.stack([c, d, a], 1), np.stack([d, b, c], 1))
    return np.stack([first, second], 1).reshape(-1, 3)


def pca_shape_space(verts: np.ndarray, k: int = NUM_BETAS) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean (V, 3), shape directions (V, 3, k) scaled to unit-variance betas, explained variance."""
    n, nv, _ = verts.shape
    x = verts.reshape(n, -1)
    mean = x.mean(0)
    _, s, vt = np.linalg.svd(x - mean, full_matrices=False)
    sigma = s[:k] / np.sqrt(n - 1)
    dirs = vt[:k] * sigma[:, None]  # (k, V*3)
    # signs: component 1 grows height (top-to-sole extent); others: largest |entry| positive
    d1 = dirs[0].reshape(nv, 3)[:, 1]
    m1 = mean.reshape(nv, 3)[:, 1]
    if d1[m1.argmax()] - d1[m1.argmin()] < 0:
        dirs[0] = -dirs[0]
    for i in range(1, k):
        if dirs[i][np.abs(dirs[i]).argmax()] < 0:
            dirs[i] = -dirs[i]
    explained = (s[:k] ** 2).sum() / (s**2).sum()
    return mean.reshape(nv, 3), np.ascontiguousarray(dirs.reshape(k, nv, 3).transpose(1, 2, 0)), np.array(explained)


def fit_joint_regressor(verts: np.ndarray, joints: np.ndarray, template: np.ndarray) -> np.ndarray:
    """Convex sparse regressor (24, V): rows >= 0 summing to 1, NNLS over each joint's neighbours."""
    n, nv, _ = verts.shape
    tree = cKDTree(template)
    reg = np.zeros((NUM_JOINTS, nv))
    mean_j = joints.mean(0)
    penalty = 1e3  # weight of the sum-to-one row
    for j in range(NUM_JOINTS):
        _, nb = tree.query(mean_j[j], k=REGRESSOR_NEIGHBOURS)
        nb = np.sort(nb)
        a = verts[:, nb, :].transpose(0, 2, 1).reshape(n * 3, len(nb))
        y = joints[:, j, :].reshape(n * 3)
        a = np.vstack([a, penalty * np.ones((1, len(nb)))])
        y = np.concatenate([y, [penalty]])
        coef, _ = nnls(a, y, maxiter=50 * len(nb))
        reg[j, nb] = coef / coef.sum()
    return reg


def build_open_body(samples: int = 1000, seed: int = 0, variant: str = "open") -> BodyArrays:
    """Build the open body (variant "open": adults, "open-child": children) deterministically."""
    if variant not in AGE_RANGES:
        raise fail("simlidar body build", "variant", f"one of {sorted(AGE_RANGES)}")
    if samples < 2 * NUM_BETAS:
        raise fail("simlidar body build", "--samples", f"at least {2 * NUM_BETAS}")
    verts, joints, weights, faces = sample_tposed(samples, seed, AGE_RANGES[variant])
    offset = PELVIS_AT - joints[:, 0].mean(0)
    verts += offset
    joints += offset
    mean, dirs, explained = pca_shape_space(verts)
    reg = fit_joint_regressor(verts, joints, mean)
    err = np.linalg.norm(np.einsum("jv,nvd->njd", reg, verts) - joints, axis=-1)
    meta = dict(
        source=f"{variant} (anny, {samples} samples, seed {seed})",
        attribution=ATTRIBUTION,
        variant=variant,
        samples=samples,
        seed=seed,
        morphological_age_years=list(AGE_RANGES[variant]),
        template="PCA mean",
        pca_explained_variance=float(explained),
        regressor_error_mean_m=float(err.mean()),
        regressor_error_max_m=float(err.max()),
        pose_blend_shapes=False,
        built_with=build_versions(),
    )
    return BodyArrays(mean, dirs, None, reg, weights, faces, source=meta["source"], meta=meta)
