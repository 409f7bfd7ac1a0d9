"""Joint-name families of common BVH skeletons -> SMPL joints.

Names are normalised (namespace before the last ':' dropped — ``mixamorig:LeftArm`` -> ``leftarm``
— lower case, '_', '-', ' ' and '.' removed). Families:
- ``smpl``: SMPL's own names (our BVH exporter), e.g. ``L_hip``.
- ``humanik``: MotionBuilder / HumanIK / Mixamo / CMU (cgspeed) BVH: ``LeftUpLeg LeftLeg LeftFoot
  LeftToeBase``, ``LeftShoulder`` (clavicle) ``LeftArm LeftForeArm LeftHand``, ``Spine*``, ``Neck``, ``Head``.
- ``biovision``: ``LeftHip LeftKnee LeftAnkle``, ``LeftCollar LeftShoulder LeftElbow LeftWrist``, ``Chest``.
- ``cmu_asf``: CMU's ASF names: ``lfemur ltibia lfoot ltoes``, ``lclavicle lhumerus lradius lwrist lhand``.
The spine joints between the pelvis and the neck are found along the chain (see retarget.py).
"""

from __future__ import annotations

from simlidar.body import SMPL_JOINT_NAMES


def normalise(name: str) -> str:
    base = name.rsplit(":", 1)[-1]
    for ch in "_- .":
        base = base.replace(ch, "")
    return base.lower()


def _sided(table: dict[str, list[str]]) -> dict[str, list[str]]:
    out = {}
    for smpl, cands in table.items():
        if "{s}" in smpl:
            for side, long, short in (("L", "left", "l"), ("R", "right", "r")):
                out[smpl.format(s=side)] = [c.format(side=long, sd=short) for c in cands]
        else:
            out[smpl] = cands
    return out


FAMILIES: dict[str, dict[str, list[str]]] = {
    "smpl": {n: [normalise(n)] for n in SMPL_JOINT_NAMES},
    "humanik": _sided({
        "pelvis": ["hips", "hip", "pelvis"],
        "{s}_hip": ["{side}upleg", "{side}thigh", "{side}hip"],
        "{s}_knee": ["{side}leg", "{side}shin", "{side}knee"],
        "{s}_ankle": ["{side}foot", "{side}ankle"],
        "{s}_foot": ["{side}toebase", "{side}toe", "{side}toes"],
        "neck": ["neck", "neck1"],
        "head": ["head"],
        "{s}_collar": ["{side}shoulder", "{side}clavicle"],
        "{s}_shoulder": ["{side}arm", "{side}upperarm"],
        "{s}_elbow": ["{side}forearm", "{side}lowerarm"],
        "{s}_wrist": ["{side}hand"],
        "{s}_hand": ["{side}handmiddle1", "{side}fingerbase", "{side}handindex1"],
    }),
    "biovision": _sided({
        "pelvis": ["hips", "hip", "pelvis"],
        "{s}_hip": ["{side}hip", "{side}upleg"],
        "{s}_knee": ["{side}knee"],
        "{s}_ankle": ["{side}ankle"],
        "{s}_foot": ["{side}toe", "{side}toes"],
        "neck": ["neck"],
        "head": ["head"],
        "{s}_collar": ["{side}collar"],
        "{s}_shoulder": ["{side}shoulder", "{side}upperarm"],
        "{s}_elbow": ["{side}elbow"],
        "{s}_wrist": ["{side}wrist"],
    }),
    "cmu_asf": _sided({
        "pelvis": ["root", "hips", "pelvis"],
        "{s}_hip": ["{sd}femur"],
        "{s}_knee": ["{sd}tibia"],
        "{s}_ankle": ["{sd}foot"],
        "{s}_foot": ["{sd}toes"],
        "neck": ["lowerneck", "neck"],
        "head": ["head"],
        "{s}_collar": ["{sd}clavicle"],
        "{s}_shoulder": ["{sd}humerus"],
        "{s}_elbow": ["{sd}radius"],
        "{s}_wrist": ["{sd}wrist"],
        "{s}_hand": ["{sd}hand"],
    }),
}

# what a family must have to be recognised (normalised names)
_SIGNATURES = {
    "smpl": ["lhip", "lknee", "lshoulder", "lelbow"],
    "biovision": ["leftcollar", "leftelbow", "leftknee"],
    "cmu_asf": ["lfemur", "lhumerus"],
    "humanik": ["leftupleg", "leftforearm"],
}

REQUIRED = ("pelvis", "L_hip", "R_hip", "L_knee", "R_knee", "L_ankle", "R_ankle",
            "L_shoulder", "R_shoulder", "L_elbow", "R_elbow", "L_wrist", "R_wrist", "head")  # fmt: skip
SPINE = ("spine1", "spine2", "spine3")


def detect_family(names: list[str]) -> str | None:
    """The family whose signature names all appear, else the one matching most joints (>= 6), or None."""
    norm = {normalise(n) for n in names}
    for fam, sig in _SIGNATURES.items():
        if all(s in norm for s in sig):
            return fam
    score = {fam: len(map_by_family(names, fam)) for fam in FAMILIES}
    best = max(score, key=score.get)
    return best if score[best] >= 6 else None


def map_by_family(names: list[str], family: str) -> dict[str, int]:
    """SMPL joint name -> source joint index for the named family (spine excluded)."""
    norm = [normalise(n) for n in names]
    out: dict[str, int] = {}
    for smpl, cands in FAMILIES[family].items():
        for c in cands:
            if c in norm:
                out[smpl] = norm.index(c)
                break
    return out
