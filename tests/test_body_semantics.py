"""SMPL semantics joint by joint, for the open body and for an SMPL-format .npz file alike."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from simlidar.body import SMPL_JOINT_NAMES, SMPL_PARENTS, load_body, read_body_arrays

J = {n: i for i, n in enumerate(SMPL_JOINT_NAMES)}


def _smpl_npz(tmp_path_factory) -> str:
    """The open body's arrays written under the official SMPL key names (no pose blend shapes)."""
    a = read_body_arrays("open")
    path = tmp_path_factory.mktemp("smpl") / "SMPL_TEST.npz"
    kintree = np.stack([np.array(SMPL_PARENTS), np.arange(24)])
    kintree[0, 0] = 4294967295  # as in the official files
    np.savez(path, v_template=a.v_template, shapedirs=a.shapedirs, J_regressor=a.j_regressor,
             weights=a.weights, kintree_table=kintree, f=a.faces.astype(np.uint32))  # fmt: skip
    return str(path)


@pytest.fixture(scope="module", params=["open", "smpl-npz"])
def body(request, tmp_path_factory):
    name = "open" if request.param == "open" else _smpl_npz(tmp_path_factory)
    return load_body(name, dtype=torch.float64)


def pose_with(*rots: tuple[str, tuple[float, float, float]]) -> torch.Tensor:
    p = torch.zeros(1, 24, 3, dtype=torch.float64)
    for name, aa in rots:
        p[0, J[name]] = torch.tensor(aa, dtype=torch.float64)
    return p.reshape(1, 72)


def joints(body, *rots) -> torch.Tensor:
    with torch.no_grad():
        return body(pose_with(*rots)).joints[0]


HALF_PI = math.pi / 2


def test_zero_pose_is_a_t_pose(body):
    with torch.no_grad():
        out = body(torch.zeros(1, 72))
    j, v = out.joints[0], out.vertices[0]
    for side, sign in (("L", 1.0), ("R", -1.0)):
        sh, el, wr = j[J[f"{side}_shoulder"]], j[J[f"{side}_elbow"]], j[J[f"{side}_wrist"]]
        assert abs(wr[1] - sh[1]) < 0.03  # wrist at shoulder height
        arm = wr - sh
        assert sign * arm[0] > 0.4 and abs(arm[2]) < 0.03  # along +x (left) / -x (right)
        assert sign * (el - sh)[0] > 0.2
        hip, knee, ankle = j[J[f"{side}_hip"]], j[J[f"{side}_knee"]], j[J[f"{side}_ankle"]]
        thigh, shin = knee - hip, ankle - knee
        bend = torch.arccos(torch.dot(thigh, shin) / thigh.norm() / shin.norm())
        assert bend < math.radians(10)  # straight leg
        assert thigh[1] < -0.3 and shin[1] < -0.3  # pointing down
        # feet flat: heel and toe undersides at the same height
        parts = body.vertex_parts
        foot = v[(parts == J[f"{side}_ankle"]) | (parts == J[f"{side}_foot"])]
        z = foot[:, 2]
        heel = foot[z < z.min() + 0.03][:, 1].min()
        toes = foot[z > z.max() - 0.03][:, 1].min()
        assert abs(heel - toes) < 0.02
    height = v[:, 1].max() - v[:, 1].min()
    assert 1.60 <= height <= 1.85
    assert torch.allclose(j[J["pelvis"]], torch.tensor([0.0, -0.22, 0.03], dtype=j.dtype), atol=0.05)


def test_left_knee_flexes_backwards(body):
    rest = joints(body)
    bent = joints(body, ("L_knee", (HALF_PI, 0, 0)))
    knee, ankle = bent[J["L_knee"]], bent[J["L_ankle"]]
    shin = (rest[J["L_ankle"]] - rest[J["L_knee"]]).norm()
    assert ankle[2] < knee[2] - 0.9 * shin  # behind the knee by about the shin length
    assert abs(ankle[1] - knee[1]) < 0.1 * shin  # at the knee's height
    assert torch.allclose(bent[J["R_ankle"]], rest[J["R_ankle"]])  # the other leg is untouched


@pytest.mark.parametrize("side", ["L", "R"])
def test_hip_swings_leg_forward(body, side):
    rest = joints(body)
    swung = joints(body, (f"{side}_hip", (-HALF_PI, 0, 0)))
    hip, ankle = swung[J[f"{side}_hip"]], swung[J[f"{side}_ankle"]]
    leg = (rest[J[f"{side}_ankle"]] - rest[J[f"{side}_hip"]]).norm()
    assert ankle[2] > hip[2] + 0.9 * leg
    assert abs(ankle[1] - hip[1]) < 0.15 * leg


@pytest.mark.parametrize("side,angle", [("L", HALF_PI), ("R", -HALF_PI)])
def test_shoulder_about_z_raises_arm(body, side, angle):
    rest = joints(body)
    up = joints(body, (f"{side}_shoulder", (0, 0, angle)))
    sh, wr = up[J[f"{side}_shoulder"]], up[J[f"{side}_wrist"]]
    arm = (rest[J[f"{side}_wrist"]] - rest[J[f"{side}_shoulder"]]).norm()
    assert wr[1] > sh[1] + 0.95 * arm
    assert abs(wr[0] - sh[0]) < 0.1 * arm


def test_left_elbow_about_minus_y_points_forearm_forward(body):
    rest = joints(body)
    out = joints(body, ("L_elbow", (0, -HALF_PI, 0)))
    el, wr = out[J["L_elbow"]], out[J["L_wrist"]]
    fore = (rest[J["L_wrist"]] - rest[J["L_elbow"]]).norm()
    assert wr[2] > el[2] + 0.95 * fore
    assert abs(wr[1] - el[1]) < 0.05


def test_neck_about_x_tips_head_forward(body):
    with torch.no_grad():
        rest = body(torch.zeros(1, 72)).vertices[0]
        tipped = body(pose_with(("neck", (HALF_PI, 0, 0)))).vertices[0]
    top = rest[:, 1].argmax()  # crown of the head
    assert tipped[top, 2] > rest[top, 2] + 0.1
    assert tipped[top, 1] < rest[top, 1] - 0.1


def test_root_about_x_stands_body_up_in_z_up_world(body):
    with torch.no_grad():
        rest = body(torch.zeros(1, 72))
        out = body(pose_with(("pelvis", (HALF_PI, 0, 0))))
    j, v = out.joints[0], out.vertices[0]
    assert torch.allclose(j[J["pelvis"]], rest.joints[0, J["pelvis"]])  # rotates about the pelvis
    assert j[J["head"], 2] > j[J["pelvis"], 2] + 0.4  # head up (+z)
    assert j[J["L_ankle"], 2] < j[J["pelvis"], 2] - 0.6  # feet down
    rest_height = rest.vertices[0, :, 1].max() - rest.vertices[0, :, 1].min()
    assert torch.isclose(v[:, 2].max() - v[:, 2].min(), rest_height)
    assert j[J["L_hip"], 0] > j[J["R_hip"], 0]  # left still at +x


def test_root_transform_is_smpl_formula(body):
    """v = R_root (v_rest - J0) + J0 + t for a pure root rotation, any betas."""
    g = torch.Generator().manual_seed(3)
    betas = torch.randn(2, body.num_betas, generator=g, dtype=torch.float64)
    root = torch.randn(2, 3, generator=g, dtype=torch.float64)
    trans = torch.randn(2, 3, generator=g, dtype=torch.float64)
    pose = torch.cat([root, torch.zeros(2, 69, dtype=torch.float64)], 1)
    with torch.no_grad():
        rest = body(torch.zeros(2, 72, dtype=torch.float64), betas)
        out = body(pose, betas, trans)
    j0 = body.rest_joints(betas)[:, :1]
    assert torch.allclose(j0, rest.joints[:, :1])
    from scipy.spatial.transform import Rotation

    r = torch.from_numpy(Rotation.from_rotvec(root.numpy()).as_matrix())
    expect = torch.einsum("bij,bvj->bvi", r, rest.vertices - j0) + j0 + trans[:, None]
    assert torch.allclose(out.vertices, expect, atol=1e-9)
