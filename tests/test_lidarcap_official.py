"""The official LiDARCap release (jingyi-zhang/LiDARCap) as a client of our files and weights.

Each behaviour of the official code that our export and model must meet is encoded here in our
own words, from reading the release: its dataset class (windows cut blindly from the file,
``boundary_label`` read unconditionally, shape assertions), its evaluation (floor(N/16)*16
predictions against N labels), its preprocessing (the 512-point fill, sequences padded with their
last frame, ``full_joints`` = ``J_regressor`` x posed SMPL vertices with beta = 0), its ST-GCN
graph (hop distances capped at max_hop = 1) and its checkpoint layout (``Regressor`` state dict).
"""

from __future__ import annotations

import json

import h5py
import numpy as np
import pytest
import torch
import torch.nn as nn

from simlidar.body import SMPL_PARENTS, load_body
from simlidar.formats.lidarcap import fix_points_num
from simlidar.generate.config import load_generation_config
from simlidar.generate.engine import run_generation
from simlidar.cli.generate import export
from lidarcap.checkpoint import load_checkpoint, model_from_checkpoint
from lidarcap.stgcn import spatial_partition_adjacency

SEQLEN = 16


# --- the official dataset class and evaluation, as behaviour --------------------------------------

def official_windows(path):
    """What the official TemporalDataset yields for a file: window i = frames 16i .. 16i+15 (no notion
    of sequences), after the shape checks it asserts; ``boundary_label``'s shape is taken
    unconditionally (a file without the key raises here, as it crashes there)."""
    with h5py.File(path, "r") as f:
        assert f["pose"][0].shape == (72,)
        count = len(f["pose"]) // SEQLEN
        for i in range(count):
            lo, hi = i * SEQLEN, i * SEQLEN + SEQLEN
            assert hi <= len(f["pose"])
            pose, full_joints, points = f["pose"][lo:hi], f["full_joints"][lo:hi], f["point_clouds"][lo:hi]
            points_num, betas, trans = f["points_num"][lo:hi], f["shape"][lo:hi], f["trans"][lo:hi]
            body_label = f["body_label"][lo:hi] if "body_label" in f else np.ones(f["point_clouds"].shape[:2])[lo:hi]
            boundary_label = f["boundary_label"][lo:hi] if "boundary_label" in f else None
            assert pose.shape == (SEQLEN, 72) and full_joints.shape == (SEQLEN, 24, 3) and points.shape == (SEQLEN, 512, 3)
            _ = len(boundary_label.shape)  # AttributeError on None, as in the official __getitem__
            yield {"frames": np.arange(lo, hi), "pose": pose, "points": points - trans[:, None], "points_num": points_num,
                   "betas": betas, "body_label": body_label, "boundary_label": boundary_label}


def official_eval_lengths_agree(path) -> bool:
    """The official eval compares floor(N/16)*16 predictions with the file's N labels."""
    with h5py.File(path, "r") as f:
        n = len(f["pose"])
    return n > 0 and (n // SEQLEN) * SEQLEN == n


@pytest.fixture(scope="module")
def two_by_two(tmp_path_factory):
    """A dataset with two motions x three bodies x two placements (train and test both hold
    several sequences), exported with the default settings."""
    out = tmp_path_factory.mktemp("official")
    cfg = load_generation_config({
        "name": "official", "seed": 5, "duration_s": 1.8, "sensors": [{"preset": "lidarhuman26m", "columns": 1024}],
        "scenes": ["open-field"], "motions": ["walking", "waving"], "bodies": {"count": 3},
        "placements": [{"type": "standing", "distance": 13.0, "azimuth_deg": 0.0},
                       {"type": "standing", "distance": 16.0, "azimuth_deg": 20.0}],
        "simulation": {"store": "people", "scope": "people"},
    })  # fmt: skip
    manifest = run_generation(cfg, out, quiet=True)
    export(cfg, out, manifest)
    return out, json.loads((out / "lidarcap_split.json").read_text())


@pytest.mark.parametrize("split", ["train", "test"])
def test_the_official_loader_reads_both_files_and_no_window_crosses_a_sequence(two_by_two, split):
    out, log = two_by_two
    path = out / f"lidarcap_{split}.hdf5"
    windows = list(official_windows(path))
    assert official_eval_lengths_agree(path)
    seqs = [s for s in log["sequences"] if s["split"] == split]
    assert len(seqs) >= 2  # the test means something only with several sequences per file
    with h5py.File(path, "r") as f:
        assert len(windows) * SEQLEN == len(f["pose"])
        assert f.attrs["sequence_starts"].tolist() == [s["start"] for s in seqs]
        padding = f["is_padding"][()]
        pose = f["pose"][()]
    owner = np.full(len(pose), -1)
    for i, s in enumerate(seqs):
        owner[s["start"] : s["start"] + s["length"]] = i
        real = s["frames"][1] - s["frames"][0]
        assert s["length"] % SEQLEN == 0 and s["length"] - real == s["padding"] < SEQLEN
        # padding repeats the sequence's last real frame and is marked
        last = s["start"] + real - 1
        assert np.array_equal(pose[last + 1 : s["start"] + s["length"]], np.repeat(pose[last : last + 1], s["padding"], 0))
        assert padding[s["start"] : last + 1].sum() == 0 and padding[last + 1 : s["start"] + s["length"]].all()
    assert (owner >= 0).all()
    for w in windows:
        assert len(set(owner[w["frames"]])) == 1  # one person-sequence per window
        assert np.array_equal(w["boundary_label"], np.ones((SEQLEN, 512)))


def test_no_motion_and_no_body_in_both_files(two_by_two):
    out, log = two_by_two
    key = {}
    for s in log["sequences"]:
        if s["split"] in ("train", "test"):
            with h5py.File(out / s["file"], "r") as f:
                p = json.loads(f.attrs["people"])[s["person"] - 1]
            key.setdefault(s["split"], set()).update({("m", json.dumps(p["motion"], sort_keys=True)), ("b", p["body"])})
    assert key["train"] and key["test"] and not key["train"] & key["test"]


def test_full_joints_are_the_regressor_on_posed_vertices(two_by_two):
    out, _ = two_by_two
    body = load_body("open", dtype=torch.float64)
    with h5py.File(out / "lidarcap_train.hdf5", "r") as f:
        pose, stored = f["pose"][()], f["full_joints"][()]
    with torch.no_grad():
        verts = body(pose).vertices  # the whole mesh, beta = 0, no translation
        fk = body(pose).joints.numpy()
    regressed = np.einsum("jv,bvd->bjd", body.j_regressor.numpy(), verts.numpy())
    assert np.abs(stored - regressed).max() < 1e-3  # within 1 mm
    assert np.linalg.norm(stored - fk, axis=-1).max() > 0.01  # and not the FK skeleton


def test_empty_split_writes_no_file(tmp_path):
    cfg = load_generation_config({"name": "one", "duration_s": 0.3, "sensors": [{"preset": "lidarhuman26m", "columns": 1024}],
                                  "scenes": ["open-field"], "placements": [{"type": "standing", "distance": 14.0}],
                                  "simulation": {"store": "people", "scope": "people"}})  # fmt: skip
    manifest = run_generation(cfg, tmp_path, quiet=True)
    (tmp_path / "lidarcap_test.hdf5").write_bytes(b"stale")  # an earlier export's file must not survive
    msg = export(cfg, tmp_path, manifest)
    assert "no test file written" in msg
    assert not (tmp_path / "lidarcap_test.hdf5").exists()
    assert official_eval_lengths_agree(tmp_path / "lidarcap_train.hdf5")


# --- the official 512-point fill --------------------------------------------------------------------

def official_fill_rows(n: int, num: int = 512) -> list[int]:
    """Rows of the official fix_points_num for n < num: each row repeated num // n times in place
    (np.repeat), then the first num % n rows of that repeated array appended."""
    rep = [i for i in range(n) for _ in range(num // n)]
    return rep + rep[: num % n]


@pytest.mark.parametrize("n", [1, 5, 37, 511])
def test_fill_repeats_in_place_as_the_official_preprocessing(n):
    points = np.stack([np.arange(n, dtype=float), np.zeros(n), np.zeros(n)], axis=1)
    got = fix_points_num(points, np.random.default_rng(0))[:, 0].astype(int).tolist()
    assert got == official_fill_rows(n)
    if n == 5:  # 0 x 102, 1 x 102, ..., 4 x 102, then 0, 0
        assert got[:103] == [0] * 102 + [1] and got[-2:] == [0, 0]


def test_fill_of_many_points_draws_512_with_replacement_and_drops_nans():
    pts = np.random.default_rng(1).normal(size=(900, 3))
    pts[::7] = np.nan
    out = fix_points_num(pts, np.random.default_rng(2))
    assert out.shape == (512, 3) and np.isfinite(out).all()
    rows = {tuple(r) for r in pts[~np.isnan(pts).any(1)]}
    assert all(tuple(r) in rows for r in out)


# --- the official ST-GCN graph ----------------------------------------------------------------------

def official_graph() -> np.ndarray:
    """The official Graph(max_hop=1): hop distances from powers 0 and 1 of the adjacency (farther
    pairs stay inf), adjacency of the pairs within one hop normalised by column sums, and for each
    valid hop the pairs split by comparing both nodes' distance to the centre (joint 0)."""
    v, centre = 24, 0
    edges = [(i, i) for i in range(v)] + [(c, p) for c, p in enumerate(SMPL_PARENTS) if p >= 0]
    a = np.zeros((v, v))
    for i, j in edges:
        a[j, i] = a[i, j] = 1
    hop = np.full((v, v), np.inf)
    hop[np.linalg.matrix_power(a, 1) > 0] = 1
    hop[np.linalg.matrix_power(a, 0) > 0] = 0
    adjacency = np.zeros((v, v))
    for h in (0, 1):
        adjacency[hop == h] = 1
    norm = adjacency @ np.diag(1.0 / adjacency.sum(0))
    out = []
    for h in (0, 1):
        root, close, further = np.zeros((v, v)), np.zeros((v, v)), np.zeros((v, v))
        for i in range(v):
            for j in range(v):
                if hop[j, i] != h:
                    continue
                if hop[j, centre] == hop[i, centre]:
                    root[j, i] = norm[j, i]
                elif hop[j, centre] > hop[i, centre]:
                    close[j, i] = norm[j, i]
                else:
                    further[j, i] = norm[j, i]
        out += [root] if h == 0 else [root + close, further]
    return np.stack(out)


def test_stgcn_graph_is_the_official_tensor_entry_by_entry():
    ours = spatial_partition_adjacency()
    official = official_graph()
    assert ours.shape == official.shape == (3, 24, 24)
    np.testing.assert_array_equal(ours, official.astype(np.float32))
    # the capped hop distance matters: with true tree distances 17 entries change partition
    tree_hop = np.zeros(24, dtype=int)
    for j in range(1, 24):
        tree_hop[j] = tree_hop[SMPL_PARENTS[j]] + 1
    nbr = official[1] + official[2]
    farther = tree_hop[:, None] > tree_hop[None, :]
    tree = np.stack([official[0], np.where(farther, nbr, 0), np.where(~farther, nbr, 0)])
    assert np.count_nonzero(~np.isclose(tree[1:], official[1:])) // 2 == 17


# --- the official checkpoint layout -----------------------------------------------------------------

def _shared_mlp(spec):  # pointnet2_ops build_shared_mlp: Conv2d(1x1, no bias), BatchNorm2d, ReLU per layer
    layers = []
    for c_in, c_out in zip(spec[:-1], spec[1:]):
        layers += [nn.Conv2d(c_in, c_out, 1, bias=False), nn.BatchNorm2d(c_out), nn.ReLU(True)]
    return nn.Sequential(*layers)


class _SA(nn.Module):  # PointnetSAModule: groupers hold no weights; mlps = [shared MLP]
    def __init__(self, spec):
        super().__init__()
        self.mlps = nn.ModuleList([_shared_mlp(spec)])


class _GCN(nn.Module):
    def __init__(self, c_in, c_out, k):
        super().__init__()
        self.conv = nn.Conv2d(c_in, c_out * k, (1, 1))


class _Block(nn.Module):  # st_gcn block: gcn.conv, tcn = BN, ReLU, Conv(5x1), BN, Dropout; residual conv + BN
    def __init__(self, c_in, c_out, residual=True):
        super().__init__()
        self.gcn = _GCN(c_in, c_out, 3)
        self.tcn = nn.Sequential(nn.BatchNorm2d(c_out), nn.ReLU(), nn.Conv2d(c_out, c_out, (5, 1), padding=(2, 0)),
                                 nn.BatchNorm2d(c_out), nn.Dropout(0.5))  # fmt: skip
        if residual:
            self.residual = nn.Sequential(nn.Conv2d(c_in, c_out, 1), nn.BatchNorm2d(c_out))


class _OfficialRegressor(nn.Module):
    """The official modules/regressor.py Regressor's module tree (names and shapes, no forward)."""

    def __init__(self):
        super().__init__()
        self.encoder = nn.Module()
        self.encoder.SA_modules = nn.ModuleList([_SA([3, 64, 64, 128]), _SA([131, 128, 128, 256]), _SA([259, 256, 512, 1024])])
        self.pose_s1 = nn.Module()
        self.pose_s1.rnn = nn.GRU(1024, 1024, 2, batch_first=True, bidirectional=True)
        self.pose_s1.linear1 = nn.Linear(1024, 1024)
        self.pose_s1.linear2 = nn.Linear(2048, 72)
        self.pose_s2 = nn.Module()
        self.pose_s2.register_buffer("A", torch.tensor(official_graph(), dtype=torch.float32))
        self.pose_s2.data_bn = nn.BatchNorm1d(1027 * 24)
        self.pose_s2.st_gcn_networks = nn.ModuleList([_Block(1027, 256, residual=False), _Block(256, 128), _Block(128, 64)])
        self.pose_s2.edge_importance = nn.ParameterList([nn.Parameter(torch.ones(3, 24, 24)) for _ in range(3)])
        self.pose_s2.fcn = nn.Conv2d(64, 6, kernel_size=1)


@pytest.mark.parametrize("prefix", ["", "module."])
def test_official_checkpoint_maps_every_tensor(tmp_path, prefix):
    official = _OfficialRegressor()
    g = torch.Generator().manual_seed(0)
    sd = {}
    for k, v in official.state_dict().items():
        if k.endswith("pose_s2.A"):
            sd[prefix + k] = v
        elif v.is_floating_point():
            sd[prefix + k] = torch.randn(v.shape, generator=g)
        else:
            sd[prefix + k] = torch.full_like(v, 7)
    path = tmp_path / "best-valid-loss.pth"
    torch.save({"state_dict": sd}, path)
    model = model_from_checkpoint(load_checkpoint(path))
    ours = model.state_dict()
    assert len(ours) == len(sd)  # every tensor of each side has a partner
    mapped = {
        "encoder.SA_modules.1.mlps.0.3.weight": "encoder.levels.1.mlp.3.weight",
        "pose_s1.rnn.weight_hh_l1_reverse": "temporal.gru.weight_hh_l1_reverse",
        "pose_s1.linear1.bias": "temporal.linear.bias",
        "pose_s1.linear2.weight": "joints_head.weight",
        "pose_s2.st_gcn_networks.2.residual.1.running_var": "ik.blocks.2.residual.1.running_var",
        "pose_s2.st_gcn_networks.0.tcn.2.weight": "ik.blocks.0.tcn.2.weight",
        "pose_s2.edge_importance.1": "ik.edge_importance.1",
        "pose_s2.fcn.bias": "ik.head.bias",
        "pose_s2.data_bn.num_batches_tracked": "ik.data_bn.num_batches_tracked",
    }
    for theirs, mine in mapped.items():
        assert torch.equal(ours[mine], sd[prefix + theirs])
    values = sorted(float(v.double().sum()) for v in sd.values())
    assert values == sorted(float(v.double().sum()) for v in ours.values())  # nothing lost, nothing invented
    with torch.no_grad():
        out = model(0.2 * torch.randn(1, 16, 512, 3, generator=g))
    assert out["rotmats"].shape == (1, 16, 24, 3, 3)


def test_official_checkpoint_with_another_graph_is_refused(tmp_path):
    from simlidar.errors import SimlidarError

    sd = _OfficialRegressor().state_dict()
    tree = spatial_partition_adjacency()
    sd["pose_s2.A"] = torch.from_numpy(tree[[0, 2, 1]].copy())
    torch.save({"state_dict": sd}, tmp_path / "x.pth")
    with pytest.raises(SimlidarError, match="max_hop"):
        model_from_checkpoint(load_checkpoint(tmp_path / "x.pth"))


# --- the newcomer path ------------------------------------------------------------------------------

@pytest.mark.slow
def test_demo_then_train_then_eval_prints_the_six_metrics(tmp_path, capsys):
    from lidarcap.cli import main as lidarcap_main
    from simlidar.cli import main as simlidar_main

    demo, run = tmp_path / "demo", tmp_path / "run"
    assert simlidar_main(["demo", "--out", str(demo)]) == 0
    for split in ("train", "test"):
        assert official_eval_lengths_agree(demo / f"lidarcap_{split}.hdf5")
        assert len(list(official_windows(demo / f"lidarcap_{split}.hdf5"))) > 0
    assert lidarcap_main(["train", "--data", str(demo), "--out", str(run), "--epochs", "1"]) == 0
    capsys.readouterr()
    assert lidarcap_main(["eval", "--ckpt", str(run / "last.pt"), "--data", str(demo)]) == 0
    text = capsys.readouterr().out
    for label in ("MPJPE (mm)", "PA-MPJPE (mm)", "PVE (mm)", "PCK@0.3", "PCK@0.5", "Accel (m/s^2)"):
        line = next(l for l in text.splitlines() if l.startswith(label + " "))
        assert all(np.isfinite(float(x)) for x in line[len(label):].split())


def test_eval_on_a_missing_or_empty_file_is_one_line_and_exit_2(tmp_path, capsys):
    from lidarcap.cli import main as lidarcap_main

    ckpt = tmp_path / "x.pth"
    torch.save({"state_dict": _OfficialRegressor().state_dict()}, ckpt)
    assert lidarcap_main(["eval", "--ckpt", str(ckpt), "--data", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "lidarcap_test.hdf5" in err[0] and "Traceback" not in err[0]
    with h5py.File(tmp_path / "lidarcap_test.hdf5", "w") as f:
        f.create_dataset("pose", shape=(0, 72), dtype="f8")
    assert lidarcap_main(["eval", "--ckpt", str(ckpt), "--data", str(tmp_path / "lidarcap_test.hdf5")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "empty" in err[0]


def test_validate_refuses_files_the_official_loader_would_cut_wrong(two_by_two, tmp_path):
    import shutil

    from simlidar.generate.validate import validate_dataset

    out, _ = two_by_two
    assert not [p for p in validate_dataset(out) if "lidarcap" in p]
    bad = tmp_path / "bad"
    shutil.copytree(out, bad)
    with h5py.File(bad / "lidarcap_test.hdf5", "a") as f:  # drop the last frame: N is no longer 16 k
        for k in list(f.keys()):
            data = f[k][:-1]
            del f[k]
            f[k] = data
    problems = validate_dataset(bad)
    assert any("lidarcap_test.hdf5" in p and "multiple of 16" in p for p in problems)
