"""Motion files: AMASS layouts, resampling, native format, BVH export/import and retargeting."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from simlidar.errors import SimlidarError
from simlidar.motion import load_motion, make_action, save_amass
from simlidar.motion.kinematics import motion_joints


def _random_smplh(t=240, seed=0):
    rng = np.random.default_rng(seed)
    k = np.arange(t)[:, None] / 120.0
    poses = 0.3 * np.sin(2 * np.pi * (0.5 + rng.uniform(0, 1, 156)) * k + rng.uniform(0, 6, 156))
    poses[:, :3] = [np.pi / 2, 0, 0]  # stand the body up (AMASS)
    trans = np.stack([0.8 * k[:, 0], 0.1 * np.sin(k[:, 0]), 0.9 + 0 * k[:, 0]], -1)
    return poses, trans


def test_amass_smplh_round_trip_and_120_to_10_hz(tmp_path):
    poses, trans = _random_smplh()
    betas = np.linspace(-1, 1, 16)
    f = tmp_path / "a_poses.npz"
    np.savez(f, poses=poses, trans=trans, mocap_framerate=120.0, betas=betas, gender="female")
    m = load_motion(f)
    assert m.fps == 120.0 and m.gender == "female" and m.num_frames == 240
    np.testing.assert_allclose(m.poses[:, :66], poses[:, :66])
    assert np.all(m.poses[:, 66:] == 0)  # SMPL's hand joints: rest (fingers dropped)
    np.testing.assert_allclose(m.betas, betas[:10])
    back = tmp_path / "back.npz"
    save_amass(m, back)
    m2 = load_motion(back)
    np.testing.assert_allclose(m2.poses, m.poses)
    np.testing.assert_allclose(m2.trans, m.trans)
    native = m.save(tmp_path / "native.npz")
    m3 = load_motion(native)
    np.testing.assert_array_equal(m3.poses, m.poses)
    assert m3.gender == "female" and m3.fps == 120.0
    low = load_motion(f, fps=10.0)
    assert low.num_frames == 20
    j_hi = motion_joints(m.poses[::12], m.trans[::12], m.betas)
    j_lo = motion_joints(low.poses, low.trans, low.betas)
    assert np.abs(j_hi - j_lo).max() < 1e-3


def test_smplx_layout_and_between_frame_interpolation(tmp_path):
    poses, trans = _random_smplh(60)
    f = tmp_path / "x.npz"
    np.savez(f, root_orient=poses[:, :3], pose_body=poses[:, 3:66], trans=trans, mocap_frame_rate=60.0, gender="male")
    m = load_motion(f)
    np.testing.assert_allclose(m.poses[:, :66], poses[:, :66])
    # halfway between two frames: the slerp midpoint R0 * exp(0.5 log(R0^T R1)) per joint
    p, t = m.at_times([10.5 / 60.0])
    r0 = Rotation.from_rotvec(m.poses[10].reshape(24, 3))
    r1 = Rotation.from_rotvec(m.poses[11].reshape(24, 3))
    mid = r0 * Rotation.from_rotvec(0.5 * (r0.inv() * r1).as_rotvec())
    assert np.degrees((mid.inv() * Rotation.from_rotvec(p.reshape(24, 3))).magnitude()).max() < 1e-6
    np.testing.assert_allclose(t[0], 0.5 * (m.trans[10] + m.trans[11]))
    # clamped outside the span for a file motion
    p_end, _ = m.at_times([100.0])
    np.testing.assert_allclose(p_end[0], m.poses[-1], atol=1e-9)


def test_bad_amass_files_name_file_and_field(tmp_path):
    poses, trans = _random_smplh(20)
    bad = poses.copy()
    bad[7, 10] = np.nan
    f = tmp_path / "nan.npz"
    np.savez(f, poses=bad, trans=trans, mocap_framerate=120.0)
    with pytest.raises(SimlidarError, match=r"nan\.npz: poses: .*frame 7"):
        load_motion(f)
    g = tmp_path / "norate.npz"
    np.savez(g, poses=poses, trans=trans)
    with pytest.raises(SimlidarError, match=r"norate\.npz: mocap_framerate"):
        load_motion(g)
    h = tmp_path / "notrans.npz"
    np.savez(h, poses=poses, mocap_framerate=30.0)
    with pytest.raises(SimlidarError, match=r"notrans\.npz: trans"):
        load_motion(h)


def test_crop_resample_mirror():
    m = make_action("waving", duration_s=4.0, fps=30.0)
    c = m.crop(1.0, 2.0)
    assert c.num_frames == 31 and not c.loop
    np.testing.assert_allclose(c.poses[0], m.poses[30])
    j = motion_joints(m.poses, m.trans)
    mm = m.mirror()
    jm = motion_joints(mm.poses, mm.trans)
    perm = [0, 2, 1, 3, 5, 4, 6, 8, 7, 9, 11, 10, 12, 14, 13, 15, 17, 16, 19, 18, 21, 20, 23, 22]
    flipped = j[:, perm] * [1, -1, 1]
    assert np.abs(jm - flipped).max() < 0.03  # the body itself is symmetric to a few cm
    r = m.resample(100.0)
    assert abs(r.duration_s - m.duration_s) < 0.011


# ------------------------------------------------------------------------------------ BVH


def test_bvh_export_round_trip(tmp_path):
    m = make_action("boxing", duration_s=2.0, fps=30.0)
    path = m.to_bvh(tmp_path / "box.bvh")
    back = load_motion(path)
    assert back.num_frames == m.num_frames and abs(back.fps - 30.0) < 1e-6
    err = np.abs(motion_joints(back.poses, back.trans) - motion_joints(m.poses, m.trans)).max()
    assert err < 0.01


# joint table: name, parent, offset in metres (y-up, T-pose, facing +z)
def _skeleton(style: str):
    up = ("Hips", "Spine", "Spine1", "Spine2", "Neck", "Head")
    legs = {
        "humanik": ("{S}UpLeg", "{S}Leg", "{S}Foot", "{S}ToeBase"),
        "mixamo": ("mixamorig:{S}UpLeg", "mixamorig:{S}Leg", "mixamorig:{S}Foot", "mixamorig:{S}ToeBase"),
        "biovision": ("{S}Hip", "{S}Knee", "{S}Ankle", None),
        "cmu": ("{S}UpLeg", "{S}Leg", "{S}Foot", "{S}ToeBase"),
    }[style]
    arms = {
        "humanik": ("{S}Shoulder", "{S}Arm", "{S}ForeArm", "{S}Hand"),
        "mixamo": ("mixamorig:{S}Shoulder", "mixamorig:{S}Arm", "mixamorig:{S}ForeArm", "mixamorig:{S}Hand"),
        "biovision": ("{S}Collar", "{S}Shoulder", "{S}Elbow", "{S}Wrist"),
        "cmu": ("{S}Shoulder", "{S}Arm", "{S}ForeArm", "{S}Hand"),
    }[style]
    pre = "mixamorig:" if style == "mixamo" else ""
    spine = [pre + s for s in up]
    if style == "biovision":
        spine = ["Hips", "Chest", "Neck", "Head"]
    if style == "cmu":
        spine = ["Hips", "LowerBack", "Spine", "Spine1", "Neck", "Head"]
    j = [(spine[0], None, (0, 0.95, 0))]
    seg = 0.5 / (len(spine) - 2)
    for k in range(1, len(spine)):
        j.append((spine[k], spine[k - 1], (0, seg if k < len(spine) - 1 else 0.12, 0.01)))
    chest = spine[-3]
    for S, sx in (("Left", 1), ("Right", -1)):
        hip = legs[0].format(S=S)
        j.append((hip, spine[0], (sx * 0.1, -0.05, 0)))
        j.append((legs[1].format(S=S), hip, (0, -0.42, 0.01)))
        j.append((legs[2].format(S=S), legs[1].format(S=S), (0, -0.42, -0.02)))
        if legs[3]:
            j.append((legs[3].format(S=S), legs[2].format(S=S), (0, -0.06, 0.14)))
        names = [a.format(S=S) for a in arms]
        j.append((names[0], chest, (sx * 0.05, 0.08, 0)))
        j.append((names[1], names[0], (sx * 0.12, 0, 0)))
        j.append((names[2], names[1], (sx * 0.28, 0, 0)))
        j.append((names[3], names[2], (sx * 0.25, 0, 0)))
    return j


def _write_bvh(path, joints, order, scale, a_pose, frames=12, seed=0):
    """Write a BVH with random joint rotations; return source joint positions (F, J, 3) in metres, y-up."""
    rng = np.random.default_rng(seed)
    names = [n for n, _, _ in joints]
    parent = {n: p for n, p, _ in joints}
    offset = {n: np.array(o, dtype=float) for n, _, o in joints}
    if a_pose:  # arms 45 deg down in the rest pose
        for n in names:
            if parent[n] and any(k in parent[n] for k in ("Arm", "Shoulder", "ForeArm", "Elbow")) and "Collar" not in n and parent[n] != "Chest":
                o = offset[n]
                offset[n] = np.array([o[0] * 0.7071, -abs(o[0]) * 0.7071, o[2]])
    children = {n: [c for c in names if parent[c] == n] for n in names}
    lines = ["HIERARCHY"]

    def emit(n, d):
        pad = "\t" * d
        lines.append(f"{pad}{'ROOT' if parent[n] is None else 'JOINT'} {n}")
        lines.append(pad + "{")
        lines.append(pad + "\tOFFSET " + " ".join(f"{x * scale:.6f}" for x in offset[n]))
        ch = " ".join(f"{a}rotation" for a in order)
        lines.append(pad + (f"\tCHANNELS 6 Xposition Yposition Zposition {ch}" if parent[n] is None else f"\tCHANNELS 3 {ch}"))
        for c in children[n]:
            emit(c, d + 1)
        if not children[n]:
            lines.extend([pad + "\tEnd Site", pad + "\t{", pad + "\t\tOFFSET 0 0.05 0", pad + "\t}"])
        lines.append(pad + "}")

    emit(names[0], 0)
    dfs = []

    def walk(n):
        dfs.append(n)
        for c in children[n]:
            walk(c)

    walk(names[0])
    ang = {n: rng.uniform(-35, 35, (frames, 3)) for n in dfs}
    root_pos = np.stack([np.linspace(0, 0.5, frames), np.full(frames, 0.95), np.zeros(frames)], -1)
    lines += ["MOTION", f"Frames: {frames}", "Frame Time: 0.0333333"]
    for f in range(frames):
        vals = list(root_pos[f] * scale)
        for n in dfs:
            vals += list(ang[n][f])
        lines.append(" ".join(f"{v:.6f}" for v in vals))
    path.write_text("\n".join(lines) + "\n")
    pos = {}
    glob = {}
    for n in dfs:  # independent FK with scipy (intrinsic order, as BVH defines)
        r = Rotation.from_euler(order.upper(), ang[n], degrees=True)
        if parent[n] is None:
            glob[n], pos[n] = r, root_pos
        else:
            glob[n] = glob[parent[n]] * r
            pos[n] = pos[parent[n]] + glob[parent[n]].apply(offset[n])
    return {n: pos[n] for n in names}


_BONES = [  # (SMPL parent, SMPL child, source parent suffix, source child suffix) per family
    ("L_hip", "L_knee", 0, 1), ("L_knee", "L_ankle", 1, 2), ("R_hip", "R_knee", 0, 1), ("R_knee", "R_ankle", 1, 2),
    ("L_shoulder", "L_elbow", 1, 2), ("L_elbow", "L_wrist", 2, 3), ("R_shoulder", "R_elbow", 1, 2), ("R_elbow", "R_wrist", 2, 3),
]  # fmt: skip


@pytest.mark.parametrize(
    "style,order,scale,a_pose",
    [("humanik", "ZXY", 100.0, False), ("mixamo", "XYZ", 1.0, True), ("biovision", "YXZ", 1 / 0.0254, False), ("cmu", "ZYX", 100.0, True)],
)
def test_bvh_families_retarget_bone_directions(tmp_path, style, order, scale, a_pose):
    from simlidar.body import SMPL_JOINT_NAMES

    joints = _skeleton(style)
    path = tmp_path / f"{style}.bvh"
    src = _write_bvh(path, joints, order, scale, a_pose)
    m = load_motion(path)
    j = motion_joints(m.poses, m.trans)
    legs = {"humanik": ("UpLeg", "Leg", "Foot"), "mixamo": ("UpLeg", "Leg", "Foot"), "biovision": ("Hip", "Knee", "Ankle"), "cmu": ("UpLeg", "Leg", "Foot")}[style]
    arms = {"biovision": ("Collar", "Shoulder", "Elbow", "Wrist")}.get(style, ("Shoulder", "Arm", "ForeArm", "Hand"))
    pre = "mixamorig:" if style == "mixamo" else ""
    errs = []
    to_z_up = np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]])
    for a, b, pa, pb in _BONES:
        side = "Left" if a.startswith("L") else "Right"
        chain = legs if "hip" in a or "knee" in a else arms
        sa, sb = (pre + side + chain[pa], pre + side + chain[pb])
        vs = (src[sb] - src[sa]) @ to_z_up.T
        vt = j[:, SMPL_JOINT_NAMES.index(b)] - j[:, SMPL_JOINT_NAMES.index(a)]
        cos = (vs * vt).sum(1) / np.linalg.norm(vs, axis=1) / np.linalg.norm(vt, axis=1)
        errs.append(np.degrees(np.arccos(np.clip(cos, -1, 1))))
    assert np.mean(errs) < 10.0, np.mean(errs)


def test_bad_bvh_files_name_file_and_line(tmp_path):
    joints = _skeleton("humanik")
    good = tmp_path / "good.bvh"
    _write_bvh(good, joints, "ZXY", 100.0, False, frames=5)
    text = good.read_text().splitlines()
    trunc = tmp_path / "trunc.bvh"
    trunc.write_text("\n".join(text[:-2]) + "\n")
    with pytest.raises(SimlidarError, match=r"trunc\.bvh: line \d+: .*5 frames.*truncated"):
        load_motion(trunc)
    wrong = tmp_path / "wrong.bvh"
    bad = list(text)
    bad[-1] = " ".join(bad[-1].split()[:-1])
    wrong.write_text("\n".join(bad) + "\n")
    with pytest.raises(SimlidarError, match=rf"wrong\.bvh: line {len(text)}: frame 5 channel values"):
        load_motion(wrong)
    chan = tmp_path / "chan.bvh"
    c = [ln.replace("CHANNELS 3", "CHANNELS 4", 1) if "CHANNELS 3" in ln else ln for ln in text]
    chan.write_text("\n".join(c) + "\n")
    with pytest.raises(SimlidarError, match=r"chan\.bvh: line \d+: 4 channel names"):
        load_motion(chan)
    odd = tmp_path / "odd.bvh"
    odd.write_text(good.read_text().replace("LeftUpLeg", "Bein_L").replace("RightUpLeg", "Bein_R"))
    with pytest.raises(SimlidarError, match=r"odd\.bvh: joints: .*L_hip.*Bein_L.*mapping"):
        load_motion(odd)
    yml = tmp_path / "map.yaml"
    yml.write_text("Bein_L: L_hip\nBein_R: R_hip\n")
    m = load_motion(odd, mapping=str(yml))
    assert m.num_frames == 5 and np.isfinite(m.poses).all()
