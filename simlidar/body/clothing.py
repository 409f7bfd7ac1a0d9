"""Clothing: a documented catalogue of garments and outfits, dressed onto an SMPL-format body.

All geometry is in the body's model frame (y up, facing +z, left at +x), metres, at the rest
(T-)pose of one person's betas. Two kinds of garment, both posed with the body by the one LBS
(``BodyModel.skin_points``: the body's forward kinematics and ``simlidar.body.lbs.skin``):

- **offset garments** (tops, trousers, coat, hair): every body vertex moves along its rest normal
  (area-weighted vertex normal of the shaped T-pose body) by ``thickness_m x cover``, where the
  cover in [0, 1] is the summed skin weight of the garment's SMPL joints, each windowed along its
  bone (joint -> child joint) with a smooth 3 cm edge, so a sleeve or a trouser leg ends softly.
  The body keeps its vertices, triangles and skin weights; only the main surface is dressed (the
  open body's eyes and teeth are separate shells and get no cover).
- **tube garments** (skirt): a proxy mesh, a cone-like tube from the waist to above the knees. Each
  ring is the convex hull of the body's cross-section at its height (so it bridges the legs),
  never narrower than the rings above it (it hangs from the hips), plus a clearance and a flare
  growing to the hem. Its vertices take the inverse-distance blend of the skin weights of their
  8 nearest body vertices, restricted to the anchor joints (pelvis, spine1, hips: the hem follows
  the thighs, not the shins), and label their nearest body vertex.

- **carried things** (backpack, shoulder bag): a proxy box held rigidly by one joint (its skin
  weight 1 on that joint: it turns with the torso or the hips, it does not swing), placed from the
  person's rest body (the backpack against the back, below the shoulders; the bag against the
  right hip), its vertices labelled by their nearest body vertex. A person carries one with the
  probability a config asks (``draw_outfit``'s ``carried``); none by default.

An outfit is a set of garments, each with a near-infrared reflectivity band (the fraction of a
905/865 nm beam a fabric returns: black denim and dark wool ~0.05, white cotton ~0.8); a person's
reflectivity per garment is drawn from its band (``draw_outfit``). Uncovered skin keeps the
person's own reflectivity. docs/BODY.md lists the catalogue and what each garment adds.
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass

import numpy as np
import torch
from scipy import sparse
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from simlidar.body.lbs import shape_vertices
from simlidar.body.skeleton import JOINT_INDEX, NUM_JOINTS

EDGE_M = 0.03  # width of the smooth border of a garment's cover along a bone, m

# the far end of each joint's bone: the axis a cover's window runs along (joint -> this joint)
_BONE_END = {
    "pelvis": "spine1", "spine1": "spine2", "spine2": "spine3", "spine3": "neck", "neck": "head", "head": "head",
    "L_hip": "L_knee", "R_hip": "R_knee", "L_knee": "L_ankle", "R_knee": "R_ankle",
    "L_collar": "L_shoulder", "R_collar": "R_shoulder", "L_shoulder": "L_elbow", "R_shoulder": "R_elbow",
    "L_elbow": "L_wrist", "R_elbow": "R_wrist",
}  # fmt: skip


@dataclass(frozen=True)
class Cover:
    """The skin weight of ``joint``, kept between fractions ``start`` and ``end`` of its bone
    (0 at the joint, 1 at the bone's far joint, ``_BONE_END``; None: unbounded)."""

    joint: str
    start: float | None = None
    end: float | None = None


@dataclass(frozen=True)
class Tube:
    """A skirt-like proxy: from ``top_m`` above the pelvis joint down to ``hem`` (fraction of the
    thigh, hip joint -> knee joint), ``clearance_m`` off the body, widening by ``flare_m`` at the
    hem; ``rings`` x ``segments`` vertices."""

    top_m: float = 0.05
    hem: float = 0.85
    clearance_m: float = 0.01
    flare_m: float = 0.05
    rings: int = 12
    segments: int = 48
    anchors: tuple[str, ...] = ("pelvis", "spine1", "L_hip", "R_hip")


@dataclass(frozen=True)
class Carried:
    """A box carried rigidly by ``joint``: ``size_m`` (x width, y height, z depth, model frame),
    on the body's ``side`` ("back": behind the torso, its centre ``drop_m`` below the joint;
    "right_hip": beside the right hip at the hip joints' height), ``gap_m`` off the skin."""

    joint: str
    size_m: tuple[float, float, float]
    side: str
    drop_m: float = 0.0
    gap_m: float = 0.01


@dataclass(frozen=True)
class Garment:
    """One garment: an offset layer (``thickness_m`` over ``cover``) or a ``tube`` proxy.
    ``hairline``: below this fraction of the cover's bone the cover leaves the part more than
    2-6 cm forward of the joint free (hair leaves the face free). ``reflectivity``: default band."""

    name: str
    description: str
    reflectivity: tuple[float, float]
    thickness_m: float = 0.0
    cover: tuple[Cover, ...] = ()
    hairline: float | None = None
    tube: Tube | None = None
    carried: Carried | None = None


def _pair(joint: str, start: float | None = None, end: float | None = None) -> tuple[Cover, Cover]:
    return Cover(f"L_{joint}", start, end), Cover(f"R_{joint}", start, end)


_TORSO = (Cover("spine1"), Cover("spine2"), Cover("spine3"), *_pair("collar"))

GARMENTS: dict[str, Garment] = {g.name: g for g in (
    Garment("tight_top", "T-shirt: torso, short sleeves to 45 % of the upper arm, hem 4 cm below the pelvis joint",
            (0.3, 0.7), 0.008, (Cover("pelvis", -0.5), *_TORSO, *_pair("shoulder", None, 0.45))),
    Garment("loose_top", "sweater: torso and hips, long sleeves to the wrist, 3 cm of loose knit",
            (0.2, 0.6), 0.03, (Cover("pelvis", -1.0), *_TORSO, *_pair("shoulder"), *_pair("elbow", None, 0.9))),
    Garment("long_trousers", "trousers or jeans: hips and legs down to the ankle",
            (0.1, 0.4), 0.012, (Cover("pelvis"), *_pair("hip"), *_pair("knee", None, 0.95))),
    Garment("short_trousers", "shorts: hips and 55 % of the thighs",
            (0.2, 0.5), 0.015, (Cover("pelvis"), *_pair("hip", None, 0.55))),
    Garment("coat", "coat: torso, collar, sleeves to the wrist, skirts to 45 % of the thighs, 5 cm thick",
            (0.1, 0.5), 0.05, (Cover("pelvis"), *_TORSO, Cover("neck", None, 0.3), *_pair("shoulder"),
                               *_pair("elbow", None, 0.95), *_pair("hip", None, 0.45))),
    Garment("skirt", "knee-length A-line skirt: a proxy tube from the waist to 85 % of the thigh, bridging the legs",
            (0.2, 0.6), tube=Tube()),
    Garment("hair", "short hair: 1.5 cm over the scalp from the nape up, the face left free",
            (0.05, 0.2), 0.015, (Cover("head", -0.2),), hairline=0.85),
    Garment("backpack", "backpack (carried): a 30 x 42 x 16 cm box against the back, held by the upper spine",
            (0.1, 0.5), carried=Carried("spine3", (0.30, 0.42, 0.16), "back", drop_m=0.12)),
    Garment("shoulder_bag", "shoulder bag (carried): an 8 x 28 x 34 cm box against the right hip, held by the pelvis",
            (0.05, 0.5), carried=Carried("pelvis", (0.08, 0.28, 0.34), "right_hip")),
)}  # fmt: skip
CARRIED = tuple(g.name for g in GARMENTS.values() if g.carried is not None)  # what a person may carry


@dataclass(frozen=True)
class Outfit:
    """A named set of garments, each with the reflectivity band a person's garment is drawn from."""

    name: str
    description: str
    garments: dict[str, tuple[float, float]]


def _outfit(name: str, description: str, *garments: str, **bands: tuple[float, float]) -> Outfit:
    return Outfit(name, description, {g: bands.get(g, GARMENTS[g].reflectivity) for g in garments})


OUTFITS: dict[str, Outfit] = {o.name: o for o in (
    _outfit("tshirt_jeans", "T-shirt, jeans, short hair", "tight_top", "long_trousers", "hair"),
    _outfit("tshirt_shorts", "T-shirt, shorts, short hair", "tight_top", "short_trousers", "hair"),
    _outfit("sweater_trousers", "sweater, trousers, short hair", "loose_top", "long_trousers", "hair"),
    _outfit("coat_trousers", "coat over trousers, short hair", "coat", "long_trousers", "hair"),
    _outfit("dark_coat", "black coat and trousers (weak returns), short hair", "coat", "long_trousers", "hair",
            coat=(0.03, 0.06), long_trousers=(0.04, 0.08)),
    _outfit("top_skirt", "T-shirt and knee-length skirt, short hair", "tight_top", "skirt", "hair"),
)}  # fmt: skip


def clothing_names() -> list[str]:
    """Every valid ``bodies.clothing`` entry: the outfits, then each garment worn alone."""
    return [*OUTFITS, *GARMENTS]


def check_clothing_name(name: str) -> str:
    """``name`` if it is an outfit or a garment of the catalogue, else ValueError naming the valid ones."""
    if name in OUTFITS or name in GARMENTS:
        return name
    close = difflib.get_close_matches(name, clothing_names(), n=1, cutoff=0.6)
    hint = f" (nearest: {close[0]})" if close else ""
    raise ValueError(f"one of {', '.join(clothing_names())}{hint}")


def outfit_bands(name: str) -> dict[str, tuple[float, float]]:
    """The garments of an outfit (or of one garment worn alone) with their reflectivity bands."""
    if name in OUTFITS:
        return dict(OUTFITS[name].garments)
    return {name: GARMENTS[check_clothing_name(name)].reflectivity}


def draw_outfit(entries: list[str] | tuple[str, ...], seed: int | tuple[int, ...],
                carried: tuple[tuple[str, ...], float] | None = None) -> dict:
    """One person's clothing: an entry drawn uniformly from ``entries`` (outfit or garment names;
    none: nothing worn) and a reflectivity per garment from its band, with a generator of its own
    seeded by ``seed`` (the person's seed, or a tuple of seeds); with ``carried`` (items of
    ``CARRIED``, probability), then with that probability one item, drawn uniformly, and its
    reflectivity (drawn after the outfit's: the outfit is the same with or without).
    JSON-able: ``{"outfit": name, "reflectivity": {garment: r}}``."""
    rng = np.random.default_rng([*(int(s) for s in np.atleast_1d(seed)), 0xC1071E])
    name, refl = "none", {}
    if entries:
        name = entries[int(rng.integers(len(entries)))]
        refl = {g: float(np.round(rng.uniform(lo, hi), 4)) for g, (lo, hi) in outfit_bands(name).items()}
    if carried is not None and carried[0]:
        items, probability = carried
        hold, pick, u = rng.uniform(), int(rng.integers(len(items))), rng.uniform()
        if hold < probability:
            lo, hi = GARMENTS[items[pick]].reflectivity
            refl[items[pick]] = float(np.round(lo + u * (hi - lo), 4))
    return {"outfit": name, "reflectivity": refl}


@dataclass(frozen=True)
class ClothedBody:
    """A person's clothing at rest: the body's vertices (moved by the offset garments), then the
    proxy garments' vertices.

    ``rest_vertices`` (N, 3) model frame, m, for the person's betas; ``weights`` (N, 24) skin
    weights; ``faces`` (F, 3) int32, the body's triangles first; ``vertex_body`` (N,) the body
    vertex each vertex stands for (itself, or a proxy vertex's nearest); ``face_garment`` (F,)
    index into ``garments`` of the outermost garment covering each triangle, -1 for bare skin;
    ``reflectivity`` (G,) each garment's; ``offset_m`` (V,) how far each body vertex moved along
    its rest normal.
    """

    outfit: str
    garments: tuple[str, ...]
    reflectivity: tuple[float, ...]
    rest_vertices: np.ndarray
    weights: np.ndarray
    faces: np.ndarray
    vertex_body: np.ndarray
    face_garment: np.ndarray
    offset_m: np.ndarray

    def face_reflectivity(self, skin: float) -> np.ndarray:
        """(F,) float32 reflectivity of every triangle: its garment's, ``skin`` where bare."""
        refl = np.append(np.asarray(self.reflectivity, dtype=np.float32), np.float32(skin))
        return refl[self.face_garment]  # index -1 (bare skin) picks the appended skin value


def _smoothstep(x: np.ndarray) -> np.ndarray:
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(V, 3) unit area-weighted vertex normals (the sum of the adjacent triangles' cross products)."""
    tri = vertices[faces]
    fn = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n = np.zeros_like(vertices)
    for k in range(3):
        np.add.at(n, faces[:, k], fn)
    return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)


def main_surface(faces: np.ndarray, n_vertices: int) -> np.ndarray:
    """(V,) bool: the vertices of the mesh's largest connected component (the skin)."""
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]]])
    graph = sparse.coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(n_vertices, n_vertices))
    _, label = connected_components(graph, directed=False)
    return label == np.argmax(np.bincount(label))


def garment_cover(garment: Garment, rest: np.ndarray, weights: np.ndarray, joints: np.ndarray) -> np.ndarray:
    """(V,) cover in [0, 1] of an offset garment over rest vertices ``rest`` (V, 3) with skin
    weights (V, 24) and rest joints (24, 3), model frame, metres."""
    cover = np.zeros(len(rest))
    for c in garment.cover:  # a handful of regions per garment
        j, end = JOINT_INDEX[c.joint], JOINT_INDEX[_BONE_END[c.joint]]
        axis = joints[end] - joints[j] if end != j else joints[j] - joints[JOINT_INDEX["neck"]]
        length = float(np.linalg.norm(axis))
        s = (rest - joints[j]) @ (axis / length)  # m along the bone from the joint
        window = np.ones(len(rest))
        if c.start is not None:
            window *= _smoothstep((s - c.start * length) / EDGE_M + 0.5)
        if c.end is not None:
            window *= _smoothstep((c.end * length - s) / EDGE_M + 0.5)
        if garment.hairline is not None:  # the face: more than 2-6 cm forward of the joint, below the hairline
            face = _smoothstep((rest[:, 2] - joints[j, 2] - 0.02) / 0.04) * _smoothstep((garment.hairline * length - s) / EDGE_M + 0.5)
            window *= 1.0 - face
        cover += weights[:, j] * window
    return np.clip(cover, 0.0, 1.0)


_BOX_FACES = np.array([[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7], [0, 1, 5], [0, 5, 4],
                       [2, 3, 7], [2, 7, 6], [1, 2, 6], [1, 6, 5], [0, 4, 7], [0, 7, 3]], np.int32)  # outward


def carried_mesh(item: Carried, rest: np.ndarray, joints: np.ndarray,
                 skin: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The box of a carried ``item`` beside a rest body (model frame: y up, facing +z, left +x):
    vertices (8, 3), faces (12, 3) (outward normals), skin weights (8, 24) (1 on its joint) and the
    nearest skin vertex of each corner (8,)."""
    sx, sy, sz = (0.5 * v for v in item.size_m)
    j = joints[JOINT_INDEX[item.joint]]
    body = rest[skin]
    if item.side == "back":  # behind the torso at the box's height: the back's surface there
        cy = j[1] - item.drop_m
        near = body[(np.abs(body[:, 1] - cy) < sy) & (np.abs(body[:, 0] - j[0]) < sx)]
        centre = np.array([j[0], cy, near[:, 2].min() - item.gap_m - sz])
    elif item.side == "right_hip":  # beside the right hip (the body's right is -x)
        hip = joints[JOINT_INDEX["R_hip"]]
        near = body[(np.abs(body[:, 1] - hip[1]) < sy) & (np.abs(body[:, 2] - hip[2]) < sz)]
        centre = np.array([near[:, 0].min() - item.gap_m - sx, hip[1], hip[2]])
    else:
        raise ValueError(f"a side 'back' or 'right_hip', got {item.side!r}")
    corners = np.array([[-1, -1, -1], [1, -1, -1], [1, 1, -1], [-1, 1, -1],
                        [-1, -1, 1], [1, -1, 1], [1, 1, 1], [-1, 1, 1]], np.float64)
    verts = centre + corners * np.array([sx, sy, sz])
    w = np.zeros((8, NUM_JOINTS))
    w[:, JOINT_INDEX[item.joint]] = 1.0
    skin_idx = np.flatnonzero(skin)
    nearest = skin_idx[cKDTree(rest[skin_idx]).query(verts)[1]]
    return verts, _BOX_FACES.copy(), w, nearest.astype(np.int32)


def tube_mesh(tube: Tube, rest: np.ndarray, weights: np.ndarray, joints: np.ndarray,
              skin: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The proxy tube around a rest body: vertices (P, 3), faces (Fp, 3) (outward normals),
    skin weights (P, 24) and the nearest skin vertex of each proxy vertex (P,)."""
    anchors = [JOINT_INDEX[a] for a in tube.anchors]
    hip, knee = joints[[1, 2]].mean(0), joints[[4, 5]].mean(0)
    y_top = joints[0, 1] + tube.top_m
    y_hem = hip[1] + tube.hem * (knee[1] - hip[1])
    ys = np.linspace(y_top, y_hem, tube.rings)
    parts = weights.argmax(1)
    lower = skin & np.isin(parts, [0, 1, 2, 3, 4, 5]) & (rest[:, 1] <= y_top + 0.02) & (rest[:, 1] >= y_hem - 0.02)
    centre = joints[0, [0, 2]]
    p = rest[lower][:, [0, 2]] - centre                        # (C, 2) horizontal offsets from the pelvis axis
    slab = np.abs(rest[lower][None, :, 1] - ys[:, None]) < 0.02  # (R, C) the cross-section of each ring
    phi = np.linspace(0.0, 2 * np.pi, 4 * tube.segments, endpoint=False)
    proj = p @ np.stack([np.cos(phi), np.sin(phi)])  # (C, Phi) each point's extent along each direction
    support = np.stack([proj[ring].max(0) if ring.any() else np.full(len(phi), -np.inf) for ring in slab])  # (R, Phi)
    support = np.maximum.accumulate(support, axis=0)  # never narrower than the rings above: it hangs from the hips
    theta = np.linspace(0.0, 2 * np.pi, tube.segments, endpoint=False)
    cosd = np.cos(theta[:, None] - phi[None])  # (K, Phi)
    # radius of the convex hull along theta: the nearest of the support lines it crosses
    radius = np.where(cosd > 0.2, support[:, None, :] / np.where(cosd > 0.2, cosd, 1.0), np.inf).min(2)  # (R, K)
    radius += tube.clearance_m + tube.flare_m * np.linspace(0.0, 1.0, tube.rings)[:, None]
    verts = np.stack([centre[0] + radius * np.cos(theta), np.broadcast_to(ys[:, None], radius.shape),
                      centre[1] + radius * np.sin(theta)], axis=-1).reshape(-1, 3)
    k, r = tube.segments, np.arange(tube.rings - 1)[:, None] * tube.segments
    a = r + np.arange(k)
    b = r + (np.arange(k) + 1) % k
    faces = np.concatenate([np.stack([a, b, a + k], -1).reshape(-1, 3), np.stack([b, b + k, a + k], -1).reshape(-1, 3)])
    idx = np.flatnonzero(lower)
    dist, near = cKDTree(rest[idx]).query(verts, k=8)
    w = weights[idx[near]][..., anchors] / np.maximum(dist, 1e-6)[..., None]  # (P, 8, A)
    w = w.sum(1)
    blended = np.zeros((len(verts), NUM_JOINTS))
    blended[:, anchors] = w / w.sum(1, keepdims=True)
    skin_idx = np.flatnonzero(skin)
    nearest = skin_idx[cKDTree(rest[skin_idx]).query(verts)[1]]
    return verts, faces.astype(np.int32), blended, nearest.astype(np.int32)


def dress(body, betas: np.ndarray, clothing: dict) -> ClothedBody:
    """Dress ``body`` (a ``simlidar.body.BodyModel``) of shape ``betas`` (K,) at rest in
    ``clothing`` (``draw_outfit``'s record: ``{"outfit": name, "reflectivity": {garment: r}}``;
    garments in catalogue order, whatever the record's): see the module docstring."""
    garments = [g for g in GARMENTS if g in clothing["reflectivity"]]
    unknown = sorted(set(clothing["reflectivity"]) - set(garments))
    if not garments or unknown:
        raise ValueError(f"garments of the catalogue ({', '.join(GARMENTS)}), got {list(clothing['reflectivity'])}")
    b = torch.as_tensor(np.asarray(betas, dtype=np.float64)[None])
    with torch.no_grad():
        rest = shape_vertices(b, body.v_template.double(), body.shapedirs_flat[: b.shape[1]].double())[0].numpy()
        joints = body.rest_joints(b).double()[0].numpy()
    faces = body.faces_np
    weights = body.weights.double().cpu().numpy()
    skin = main_surface(faces, len(rest))
    normals = vertex_normals(rest, faces)
    layers = [GARMENTS[g] for g in garments]
    covers = np.stack([skin * garment_cover(g, rest, weights, joints) if g.tube is None and g.carried is None
                       else np.zeros(len(rest)) for g in layers], axis=1)  # (V, G)
    thick = np.array([g.thickness_m for g in layers])
    offset = (covers * thick).max(1)
    # a triangle wears the outermost garment whose mean cover over its corners reaches one half
    face_cover = covers[faces].mean(1)  # (F, G)
    outer = np.argmax(face_cover * thick, axis=1)
    covered = np.take_along_axis(face_cover, outer[:, None], 1)[:, 0] >= 0.5
    face_garment = np.where(covered, outer, -1).astype(np.int16)
    verts, all_faces, all_weights = [rest + offset[:, None] * normals], [faces], [weights]
    vertex_body, all_garments = [np.arange(len(rest), dtype=np.int32)], [face_garment]
    for gi, g in enumerate(layers):
        if g.tube is None and g.carried is None:
            continue
        n = sum(len(v) for v in verts)
        proxy = tube_mesh(g.tube, rest, weights, joints, skin) if g.tube is not None else carried_mesh(g.carried, rest, joints, skin)
        tv, tf, tw, near = proxy
        verts.append(tv); all_faces.append(tf + n); all_weights.append(tw); vertex_body.append(near)
        all_garments.append(np.full(len(tf), gi, dtype=np.int16))
    return ClothedBody(str(clothing["outfit"]), tuple(garments), tuple(float(clothing["reflectivity"][g]) for g in garments),
                       np.concatenate(verts), np.concatenate(all_weights),
                       np.concatenate(all_faces).astype(np.int32), np.concatenate(vertex_body),
                       np.concatenate(all_garments), offset)
