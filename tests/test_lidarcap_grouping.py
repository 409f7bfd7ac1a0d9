"""The CPU training path of PointNet++: compiled sampling and grouping against the torch reference
index for index, the distinct-row plan against a count of the dense rows, and the encoder on
distinct rows against the dense encoder (outputs, gradients, BatchNorm statistics)."""

from __future__ import annotations

import copy
from collections import Counter

import numpy as np
import pytest
import torch

from simlidar.body import load_body
from lidarcap import grouping
from lidarcap.bench import filled_clouds
from lidarcap.data import LiDARCapWindows
from lidarcap import pointnet2
from lidarcap.model import LiDARCap, ModelConfig
from lidarcap.pointnet2 import PointNet2Encoder, SetAbstraction, gather_points, reference_groups
from lidarcap.synthetic import write_stick_body, write_synthetic_lidarcap


def _clouds() -> np.ndarray:
    """Tie-heavy 512-point fills of 20..512 returns (the official in-place repeat) and plain clouds."""
    rng = np.random.default_rng(7)
    filled = filled_clouds(160, seed=1, returns=(20, 513))
    plain = (0.3 * rng.normal(size=(40, 512, 3))).astype(np.float32)
    grid = (np.round(rng.normal(size=(20, 512, 3)) * 8) / 40).astype(np.float32)  # many equal distances
    return np.concatenate([filled, plain, grid])


def test_fewer_points_than_centres_repeat_as_the_reference_does():
    few = (0.3 * np.random.default_rng(2).normal(size=(3, 100, 3))).astype(np.float32)  # 100 < 256 centres
    want = reference_groups(torch.from_numpy(few))
    got = grouping.group_frames(few)
    for key in grouping.GROUP_KEYS:
        assert np.array_equal(got[key], want[key].numpy()), key


def test_compiled_sampling_and_grouping_equal_the_torch_reference_index_for_index():
    clouds = _clouds()
    want = {k: v.numpy() for k, v in reference_groups(torch.from_numpy(clouds)).items()}
    for parallel in (False, True):
        got = grouping.group_frames(clouds, parallel=parallel)
        for key in grouping.GROUP_KEYS:
            bad = np.flatnonzero((got[key] != want[key]).reshape(len(clouds), -1).any(1))
            assert bad.size == 0, f"{key}: clouds {bad[:10]} differ from the torch reference"
    assert np.array_equal(grouping.farthest_point_sample(clouds, 256), want["fps1"])
    centres = np.take_along_axis(clouds, want["fps1"][..., None], axis=1)
    assert np.array_equal(grouping.ball_query(0.2, 32, clouds, centres), want["ball1"])


def test_distinct_row_plan_counts_every_dense_row_once():
    clouds = filled_clouds(12, seed=4)
    groups = grouping.group_frames(clouds)
    plan = grouping.dedupe_plan(clouds, groups)
    flat = clouds.reshape(-1, 3)
    for f in range(len(clouds)):  # level 1: (centre, neighbour) coordinates of the dense S1 x K1 rows
        c = clouds[f][groups["fps1"][f]]
        dense = Counter((tuple(c[s]), tuple(clouds[f][j])) for s in range(256) for j in groups["ball1"][f, s])
        rows = np.flatnonzero(plan["u1_point"][plan["p1_centre"]] // 512 == f)
        got = Counter()
        for r in rows:
            key = (tuple(flat[plan["u1_point"][plan["p1_centre"][r]]]), tuple(flat[plan["p1_point"][r]]))
            got[key] += int(plan["p1_weight"][r])
        assert got == dense
    assert plan["p1_weight"].sum() == len(clouds) * 256 * 32
    assert plan["p2_weight"].sum() == len(clouds) * 128 * 32
    assert np.bincount(plan["u2_frame"], weights=plan["u2_weight"]).tolist() == [128.0] * len(clouds)
    assert len(plan["p1_point"]) < 0.6 * len(clouds) * 256 * 32  # the fill's repeats are real savings


def test_encoder_on_distinct_rows_equals_the_dense_encoder():
    torch.manual_seed(0)
    dense = PointNet2Encoder(0.25, dedupe=False).double()
    rows = copy.deepcopy(dense)
    rows.dedupe = True
    x = torch.from_numpy(filled_clouds(24, seed=3)).double()
    for step in range(2):  # two training steps: the BatchNorm running statistics follow too
        a, b = dense(x), rows(x)
        assert torch.allclose(a, b, rtol=1e-9, atol=1e-9)
        ga = torch.autograd.grad((a * a.detach().sin()).sum(), list(dense.parameters()))
        gb = torch.autograd.grad((b * b.detach().sin()).sum(), list(rows.parameters()))
        for p, q in zip(ga, gb):
            assert torch.allclose(p, q, rtol=1e-7, atol=1e-9)
    for p, q in zip(dense.buffers(), rows.buffers()):
        assert torch.allclose(p.double(), q.double(), rtol=1e-9, atol=1e-12)
    dense.eval(), rows.eval()
    with torch.no_grad():
        assert torch.allclose(dense(x), rows(x), rtol=1e-9, atol=1e-12)


def test_model_on_distinct_rows_equals_the_dense_model():
    """The whole model (PointNet++ on distinct rows, GRU, ST-GCN) against the dense reference
    path the CUDA path runs: outputs and every parameter's gradient, float64."""
    torch.manual_seed(0)
    dense = LiDARCap(ModelConfig(width=0.125)).double()
    rows = copy.deepcopy(dense)
    dense.encoder.dedupe = False
    assert rows.encoder.dedupe and list(rows.state_dict()) == list(dense.state_dict())
    x = torch.from_numpy(filled_clouds(32, seed=5)).double().reshape(2, 16, 512, 3)
    outs = []
    for model in (dense, rows):
        torch.manual_seed(1)  # the same dropout masks
        out = model(x)
        weights = torch.Generator().manual_seed(2)
        loss = sum((v * torch.randn(v.shape, generator=weights, dtype=v.dtype)).sum() for v in out.values())
        outs.append((out, torch.autograd.grad(loss, list(model.parameters()))))
    (a, ga), (b, gb) = outs
    # the encoder agrees to ~2e-11; ST-GCN's BatchNorm over 32 frames amplifies that to ~1e-9 in the
    # rotations and the gradients (relative to each tensor's largest entry), and the biases before a
    # BatchNorm have a zero gradient (both sides ~1e-13 of rounding)
    for key in a:
        assert torch.allclose(a[key], b[key], rtol=1e-7, atol=1e-8), key
    for (name, _), p, q in zip(dense.named_parameters(), ga, gb):
        assert (p - q).abs().max() <= 1e-7 * p.abs().max() + 1e-9, name


def test_fused_row_kernels_equal_the_functions_they_fuse_bit_for_bit():
    """The last BatchNorm + ReLU fused with max pooling, and the grouped rows' gather-difference,
    against the unfused functions (float32: forward and gradients bit for bit)."""
    torch.manual_seed(3)
    s, c = 300, 24
    segment = torch.cat([torch.arange(s), torch.randint(0, s, (5000,))]).sort().values
    r = len(segment)
    bn = torch.nn.BatchNorm2d(c)
    bn.weight.data.uniform_(0.5, 1.5), bn.bias.data.normal_()
    w = torch.randint(1, 5, (r,)).float()
    x = torch.randn(r, c, requires_grad=True)
    g = torch.randn(s, c)
    want = pointnet2.segment_max(pointnet2.weighted_batch_norm_relu(x, w, bn), segment, s)
    grads_want = torch.autograd.grad(want, [x, bn.weight, bn.bias], g)
    got = pointnet2._mlp_rows(torch.nn.Sequential(torch.nn.Identity(), bn), x, w, segment, s)
    assert torch.equal(got, want)
    for p, q in zip(grads_want, torch.autograd.grad(got, [x, bn.weight, bn.bias], g)):
        assert torch.equal(p, q)
    a, b = torch.randn(700, 16, requires_grad=True), torch.randn(90, 16, requires_grad=True)
    ia, ib = torch.randint(0, 700, (4000,)), torch.randint(0, 90, (4000,)).sort().values
    d = torch.randn(4000, 16)
    want = a.index_select(0, ia) - b.index_select(0, ib)
    got = pointnet2.gather_diff(a, b, ia, ib)
    assert torch.equal(got, want)
    for p, q in zip(torch.autograd.grad(want, [a, b], d), torch.autograd.grad(got, [a, b], d)):
        assert torch.equal(p, q)


def test_first_layer_before_the_gather_equals_the_grouped_formula():
    torch.manual_seed(1)
    sa = SetAbstraction(64, 0.4, 16, 5, [8, 8]).double().eval()
    xyz = torch.from_numpy(filled_clouds(3, seed=2)).double()
    feats = torch.randn(3, 512, 5, dtype=torch.float64)
    g = reference_groups(xyz, levels=((64, 0.4, 16),))
    centres, out = sa(xyz, feats, (g["fps1"], g["ball1"]))
    c = gather_points(xyz, g["fps1"])
    grouped = torch.cat([gather_points(xyz, g["ball1"]) - c.unsqueeze(2), gather_points(feats, g["ball1"])], dim=-1)
    want = sa.mlp(grouped.permute(0, 3, 1, 2)).max(dim=-1).values.transpose(1, 2)
    assert torch.equal(centres, c)
    assert torch.allclose(out, want, rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("augmented", [False, True])
def test_training_windows_carry_the_grouping_of_their_own_points(tmp_path, augmented):
    body = load_body(write_stick_body(tmp_path / "stick.npz"))
    path = write_synthetic_lidarcap(tmp_path / "lidarcap_train.hdf5", body, frames_per_seq=(32,))
    ds = LiDARCapWindows(path, body, augment=augmented, groups=True)
    torch.manual_seed(0)
    first = ds[1]
    want = grouping.group_frames(first["points"].numpy())
    for key in grouping.GROUP_KEYS:
        assert np.array_equal(first[key].numpy(), want[key])
    again = ds[1]
    same_points = torch.equal(again["points"], first["points"])
    assert same_points is not augmented  # augmentation draws new points every time ...
    for key in grouping.GROUP_KEYS:  # ... and the grouping follows them
        assert np.array_equal(again[key].numpy(), grouping.group_frames(again["points"].numpy())[key])


def test_bench_times_the_three_ways_in_one_run(capsys):
    from lidarcap.cli import main

    assert main(["bench", "--width", "0.05", "--batch-size", "1", "--steps", "1", "--variant", "pgru"]) == 0
    out = capsys.readouterr().out
    rows = {line.split()[0]: line.split() for line in out.splitlines() if line.split() and line.split()[0] in
            ("reference", "compiled", "pipeline")}  # fmt: skip
    assert set(rows) == {"reference", "compiled", "pipeline"}
    assert rows["reference"][2] == "1.00" and all(float(r[1]) > 0 for r in rows.values())
