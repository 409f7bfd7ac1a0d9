"""PointNet++ sampling/grouping against brute force and the full model at the official sizes (the ST-GCN graph: test_lidarcap_official.py)."""

import numpy as np
import pytest
import torch

from simlidar.body import load_body
from lidarcap.model import LiDARCap, LiDARCapLoss, ModelConfig
from lidarcap.pointnet2 import ball_query, farthest_point_sample
from lidarcap.synthetic import write_stick_body


def test_fps_matches_a_naive_loop():
    xyz = torch.randn(3, 60, 3, generator=torch.Generator().manual_seed(0))
    got = farthest_point_sample(xyz, 10)
    for b in range(3):
        chosen, dist = [0], np.full(60, np.inf)
        pts = xyz[b].numpy()
        for _ in range(9):
            dist = np.minimum(dist, ((pts - pts[chosen[-1]]) ** 2).sum(1))
            chosen.append(int(dist.argmax()))
        assert got[b].tolist() == chosen


def test_ball_query_takes_first_neighbours_in_index_order_and_pads():
    xyz = torch.randn(2, 80, 3, generator=torch.Generator().manual_seed(1)) * 0.5
    centres = xyz[:, :5]
    idx = ball_query(0.4, 8, xyz, centres)
    for b in range(2):
        for s in range(5):
            inside = np.flatnonzero(((xyz[b] - centres[b, s]) ** 2).sum(1).numpy() < 0.16)[:8]
            want = list(inside) + [inside[0]] * (8 - len(inside))
            assert idx[b, s].tolist() == want


@pytest.mark.slow
def test_forward_backward_at_official_sizes(tmp_path):
    body = load_body(write_stick_body(tmp_path / "body.npz"))
    config = ModelConfig()
    torch.manual_seed(0)  # the initial weights (float32 Gram-Schmidt of untrained, near-parallel 6D columns)
    model = LiDARCap(config)
    g = torch.Generator().manual_seed(0)
    batch = {
        "points": 0.3 * torch.randn(8, 16, 512, 3, generator=g),
        "pose": 0.2 * torch.randn(8, 16, 72, generator=g),
        "joints": 0.3 * torch.randn(8, 16, 24, 3, generator=g),
    }
    pred = model(batch["points"])
    assert pred["joints"].shape == (8, 16, 24, 3)
    rot = pred["rotmats"]
    assert rot.shape == (8, 16, 24, 3, 3)
    eye = torch.eye(3).expand_as(rot)
    assert torch.allclose(rot @ rot.transpose(-1, -2), eye, atol=1e-4)  # a broken Gram-Schmidt is off by ~0.1-1
    assert torch.allclose(torch.linalg.det(rot), torch.ones(8, 16, 24), atol=1e-4)
    loss, parts = LiDARCapLoss(body, config)(pred, batch)
    assert set(parts) == {"loss_joints", "loss_rotmats", "loss_smpl_joints"}
    assert np.isclose(loss.item(), sum(parts.values()), rtol=1e-5)
    loss.backward()
    grads = [p.grad for p in model.parameters()]
    assert all(gr is not None and torch.isfinite(gr).all() for gr in grads)
    assert model.encoder.levels[0].mlp[0].weight.grad.abs().sum() > 0


def _channels(model: LiDARCap) -> dict:
    convs = lambda seq: [m.out_channels for m in seq if isinstance(m, torch.nn.Conv2d)]  # noqa: E731
    return {
        "sa": [convs(level.mlp) for level in model.encoder.levels],
        "gru": (model.temporal.linear.in_features, model.temporal.gru.hidden_size, model.temporal.gru.num_layers),
        "head_in": model.joints_head.in_features,
        "gcn_in": model.ik.data_bn.num_features // 24,
        "gcn": [block.gcn.conv.out_channels // 3 for block in model.ik.blocks],
    }


def test_width_one_is_the_official_architecture_and_width_scales_every_channel():
    official = {"sa": [[64, 64, 128], [128, 128, 256], [256, 512, 1024]], "gru": (1024, 1024, 2), "head_in": 2048,
                "gcn_in": 1027, "gcn": [256, 128, 64]}  # fmt: skip
    assert _channels(LiDARCap(ModelConfig())) == official
    quarter = _channels(LiDARCap(ModelConfig(width=0.25)))
    assert quarter == {"sa": [[16, 16, 32], [32, 32, 64], [64, 128, 256]], "gru": (256, 256, 2), "head_in": 512,
                       "gcn_in": 259, "gcn": [64, 32, 16]}  # fmt: skip
    with torch.no_grad():
        out = LiDARCap(ModelConfig(width=0.25)).eval()(0.3 * torch.randn(1, 16, 64, 3))
    assert out["rotmats"].shape == (1, 16, 24, 3, 3)


def test_pgru_variant_regresses_joints_only():
    model = LiDARCap(ModelConfig(variant="pgru", predict_trans=True)).eval()
    with torch.no_grad():
        out = model(0.3 * torch.randn(1, 16, 64, 3))
    assert set(out) == {"joints", "pelvis_offset"} and out["joints"].shape == (1, 16, 24, 3)
