"""Shape space of the open body (height monotone in beta_1, plausible random bodies), gradients,
the open child body, and the shipped file's size/compactness."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from simlidar.body import load_body
from simlidar.body.loader import builtin_path


@pytest.fixture(scope="module")
def body():
    return load_body("open", dtype=torch.float64)


def _heights(v: torch.Tensor) -> torch.Tensor:
    return v[:, :, 1].max(1).values - v[:, :, 1].min(1).values


def test_first_shape_component_changes_height_monotonically(body):
    b1 = torch.linspace(-3, 3, 13, dtype=torch.float64)
    betas = torch.zeros(13, body.num_betas, dtype=torch.float64)
    betas[:, 0] = b1
    with torch.no_grad():
        h = _heights(body(torch.zeros(13, 72), betas).vertices)
    assert bool((h.diff() > 0).all())
    assert h[-1] - h[0] > 0.3  # +-3 sigma spans a real range of adult heights


def test_random_betas_give_plausible_bodies(body):
    g = torch.Generator().manual_seed(0)
    betas = torch.randn(32, body.num_betas, generator=g, dtype=torch.float64)
    with torch.no_grad():
        rest = body(torch.zeros(1, 72)).vertices[0]
        v = body(torch.zeros(32, 72), betas).vertices
    e = body.faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    rest_len = (rest[e[:, 0]] - rest[e[:, 1]]).norm(dim=-1)
    ratio = (v[:, e[:, 0]] - v[:, e[:, 1]]).norm(dim=-1) / rest_len
    # The strict 0.5-2x holds for >= 99.5 % of edges; the rest are small edges in creases (between
    # toes, groin, nipples, elbow) where the linear PCA extrapolated to 2-3 sigma shrinks them more.
    within = ((ratio > 0.5) & (ratio < 2.0)).all(0)
    assert within.double().mean() > 0.995
    assert float(ratio.min()) > 0.25 and float(ratio.max()) < 4.0
    h = _heights(v)
    assert float(h.min()) > 1.35 and float(h.max()) < 2.1


def test_betas_shorter_than_num_betas_are_zero_padded(body):
    betas = torch.tensor([[1.0, -0.5]], dtype=torch.float64)
    full = torch.zeros(1, body.num_betas, dtype=torch.float64)
    full[0, :2] = betas[0]
    with torch.no_grad():
        assert torch.equal(body(torch.zeros(1, 72), betas).vertices, body(torch.zeros(1, 72), full).vertices)


def test_gradients_flow_to_pose_and_betas(body):
    g = torch.Generator().manual_seed(1)
    pose = (0.3 * torch.randn(2, 72, generator=g, dtype=torch.float64)).requires_grad_()
    betas = torch.randn(2, body.num_betas, generator=g, dtype=torch.float64).requires_grad_()
    out = body(pose, betas)
    target_j = torch.randn_like(out.joints)
    ((out.joints - target_j) ** 2).sum().backward(retain_graph=True)
    assert pose.grad.abs().sum() > 0 and betas.grad.abs().sum() > 0
    pose.grad = betas.grad = None
    out.vertices[:, :, 1].sum().backward()
    assert pose.grad.abs().sum() > 0 and betas.grad.abs().sum() > 0
    # analytic vs numeric directional derivative of a joint w.r.t. the left knee angle
    p = torch.zeros(1, 72, dtype=torch.float64, requires_grad=True)
    body(p).joints[0, 7, 2].backward()  # left ankle z
    eps = 1e-6
    dp = torch.zeros(1, 72, dtype=torch.float64)
    dp[0, 12] = eps
    with torch.no_grad():
        num = (body(dp).joints[0, 7, 2] - body(-dp).joints[0, 7, 2]) / (2 * eps)
    assert torch.isclose(p.grad[0, 12], num, rtol=1e-5, atol=1e-8)


def test_numpy_inputs_float32_and_nan_errors():
    from simlidar.errors import SimlidarError

    body = load_body("open")
    out = body(np.zeros((3, 72)), np.zeros((3, 10)), np.ones((3, 3)))
    assert out.vertices.dtype == torch.float32 and out.vertices.shape == (3, body.num_vertices, 3)
    assert out.joints.shape == (3, 24, 3)
    assert body.vertex_parts.shape == (body.num_vertices,) and body.parents.tolist()[0] == -1
    with pytest.raises(SimlidarError, match="pose"):
        body(np.full((1, 72), np.nan))
    with pytest.raises(SimlidarError, match="betas"):
        body(np.zeros((1, 72)), np.zeros((1, 11)))


def test_rest_joints_match_posed_zero(body):
    betas = torch.randn(3, 10, dtype=torch.float64)
    with torch.no_grad():
        assert torch.allclose(body.rest_joints(betas), body(torch.zeros(3, 72), betas).joints)


def test_shipped_file_is_compact_and_documented():
    path = builtin_path("open")
    assert path.stat().st_size < 5e6
    meta = load_body("open").meta
    assert "anny" in meta["attribution"] and meta["pose_blend_shapes"] is False
    assert meta["regressor_error_mean_m"] < 0.01


def test_open_child_is_a_smaller_body():
    adult, child = load_body("open", dtype=torch.float64), load_body("open-child", dtype=torch.float64)
    with torch.no_grad():
        ha = _heights(adult(torch.zeros(1, 72)).vertices)[0]
        hc = _heights(child(torch.zeros(1, 72)).vertices)[0]
        j = child(torch.zeros(1, 72)).joints[0]
    assert 0.9 < hc < ha - 0.2
    assert abs(j[20, 1] - j[16, 1]) < 0.03  # T-pose too
