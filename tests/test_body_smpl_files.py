"""Real-format SMPL files: a chumpy-style .pkl loads without chumpy and matches the .npz bit for bit;
pickles that try to run code are refused; SMPL-H files collapse to the 24-joint SMPL skeleton."""

from __future__ import annotations

import os
import pickle
import sys
import types

import numpy as np
import pytest
import scipy.sparse
import torch

from simlidar.body import SMPL_PARENTS, load_body
from simlidar.body.arrays import from_smpl_dict
from simlidar.errors import SimlidarError


def tiny_smpl(seed: int = 0, nv: int = 60) -> dict:
    """A small random SMPL-like body with the official keys (and pose blend shapes)."""
    rng = np.random.default_rng(seed)
    w = rng.random((nv, 24)) ** 4
    jreg = rng.random((24, nv)) * (rng.random((24, nv)) < 0.2)
    jreg[:, 0] += 1e-3
    kintree = np.stack([np.array(SMPL_PARENTS, dtype=np.int64), np.arange(24)])
    kintree[0, 0] = 4294967295
    return dict(
        v_template=rng.normal(size=(nv, 3)) * 0.3,
        shapedirs=rng.normal(size=(nv, 3, 10)) * 0.01,
        posedirs=rng.normal(size=(nv, 3, 207)) * 0.001,
        J_regressor=jreg / jreg.sum(1, keepdims=True),
        weights=w / w.sum(1, keepdims=True),
        kintree_table=kintree,
        f=rng.integers(0, nv, size=(2 * nv, 3)).astype(np.uint32),
        bs_style="lbs",
        bs_type="lrotmin",
    )


class _FakeChumpy:
    """Inserts tiny ``chumpy`` modules into sys.modules only while dumping."""

    def __enter__(self):
        ch = types.ModuleType("chumpy.ch")
        reordering = types.ModuleType("chumpy.reordering")

        class Ch:  # noqa: D401 - stands in for chumpy.ch.Ch: the value lives in ``x``
            def __init__(self, x):
                self.x = x
                self._dirty_vars = set()

        class transpose:  # a chumpy reordering node wrapping its operand in ``a``
            def __init__(self, a):
                self.a = a
                self.axes = None

        Ch.__module__, Ch.__qualname__ = "chumpy.ch", "Ch"
        transpose.__module__, transpose.__qualname__ = "chumpy.reordering", "transpose"
        ch.Ch, reordering.transpose = Ch, transpose
        root = types.ModuleType("chumpy")
        root.ch, root.reordering = ch, reordering
        self.saved = {k: sys.modules.get(k) for k in ("chumpy", "chumpy.ch", "chumpy.reordering")}
        sys.modules.update({"chumpy": root, "chumpy.ch": ch, "chumpy.reordering": reordering})
        return Ch, transpose

    def __exit__(self, *exc):
        for k, v in self.saved.items():
            if v is None:
                sys.modules.pop(k, None)
            else:
                sys.modules[k] = v


def write_pkl(path, d: dict, protocol: int) -> None:
    with _FakeChumpy() as (Ch, transpose):
        obj = dict(d)
        obj["v_template"] = Ch(d["v_template"])
        obj["shapedirs"] = Ch(d["shapedirs"])
        obj["posedirs"] = transpose(Ch(d["posedirs"]))
        obj["weights"] = Ch(d["weights"])
        obj["J_regressor"] = scipy.sparse.csc_matrix(d["J_regressor"])
        obj["J"] = Ch(d["J_regressor"] @ d["v_template"])
        with open(path, "wb") as f:
            pickle.dump(obj, f, protocol=protocol)
    assert "chumpy" not in sys.modules


@pytest.mark.parametrize("protocol", [0, 2])
def test_pkl_matches_npz_bit_for_bit(tmp_path, protocol):
    d = tiny_smpl()
    write_pkl(tmp_path / "SMPL_TINY.pkl", d, protocol)
    np.savez(tmp_path / "SMPL_TINY.npz", **d)
    a = load_body(tmp_path / "SMPL_TINY.pkl", dtype=torch.float64)
    b = load_body(tmp_path / "SMPL_TINY.npz", dtype=torch.float64)
    for name, buf in a.named_buffers():
        assert torch.equal(buf, dict(b.named_buffers())[name]), name
    g = torch.Generator().manual_seed(0)
    pose, betas, trans = (torch.randn(4, n, generator=g, dtype=torch.float64) for n in (72, 10, 3))
    with torch.no_grad():
        oa, ob = a(pose, betas, trans), b(pose, betas, trans)
    assert torch.equal(oa.vertices, ob.vertices) and torch.equal(oa.joints, ob.joints)
    # pose blend shapes were applied: the posed mesh differs from pure skinning
    assert a.posedirs is not None and float(a.posedirs.abs().max()) > 0


def test_pose_blend_shapes_follow_smpl_formula(tmp_path):
    d = tiny_smpl(1)
    np.savez(tmp_path / "m.npz", **d)
    with_pd = load_body(tmp_path / "m.npz", dtype=torch.float64)
    d.pop("posedirs")
    np.savez(tmp_path / "n.npz", **d)
    without = load_body(tmp_path / "n.npz", dtype=torch.float64)
    pose = torch.zeros(1, 72, dtype=torch.float64)
    pose[0, 3 * 4] = 0.7  # a knee
    with torch.no_grad():
        diff = with_pd(pose).vertices - without(pose).vertices
    # zero pose: no correctives at all
    with torch.no_grad():
        assert torch.equal(with_pd(torch.zeros(1, 72)).vertices, without(torch.zeros(1, 72)).vertices)
    assert float(diff.abs().max()) > 1e-6


def test_pickle_running_code_is_refused(tmp_path):
    marker = tmp_path / "pwned"

    class Evil:
        def __reduce__(self):
            return (os.system, (f"touch {marker}",))

    path = tmp_path / "evil.pkl"
    with open(path, "wb") as f:
        pickle.dump({"v_template": Evil()}, f, protocol=2)
    with pytest.raises(SimlidarError, match=r"evil\.pkl.*refused global (posix|os|nt)\.system"):
        load_body(path)
    assert not marker.exists()


def test_pickle_with_eval_builtin_is_refused(tmp_path):
    class Sneaky:
        def __reduce__(self):
            return (eval, ("1+1",))

    path = tmp_path / "sneaky.pkl"
    with open(path, "wb") as f:
        pickle.dump({"f": Sneaky()}, f)
    with pytest.raises(SimlidarError, match="refused global builtins.eval"):
        load_body(path)


def test_missing_key_and_bad_name_are_clear(tmp_path):
    d = tiny_smpl()
    d.pop("weights")
    np.savez(tmp_path / "bad.npz", **d)
    with pytest.raises(SimlidarError, match=r"bad\.npz: weights"):
        load_body(tmp_path / "bad.npz")
    with pytest.raises(SimlidarError, match="body name"):
        load_body("no-such-body")
    (tmp_path / "trunc.pkl").write_bytes(pickle.dumps(tiny_smpl())[:100])
    with pytest.raises(SimlidarError, match=r"trunc\.pkl"):
        load_body(tmp_path / "trunc.pkl")


def test_smplh_hands_collapse_to_smpl_hand_joints():
    d = tiny_smpl(2)
    nv = d["v_template"].shape[0]
    w24 = d["weights"]
    # split each SMPL hand weight over 15 finger joints, as SMPL-H has them
    rng = np.random.default_rng(5)
    split = rng.random((nv, 15))
    split /= split.sum(1, keepdims=True)
    w52 = np.concatenate([w24[:, :22], w24[:, 22:23] * split, w24[:, 23:24] * split], 1)
    jreg52 = np.concatenate([d["J_regressor"][:22], np.repeat(d["J_regressor"][22:23], 15, 0),
                             np.repeat(d["J_regressor"][23:24], 15, 0)])  # fmt: skip
    parents52 = list(SMPL_PARENTS[:22]) + [20, 22, 23] * 5 + [21, 37, 38] * 5
    h = dict(d, weights=w52, J_regressor=jreg52, kintree_table=np.stack([parents52, np.arange(52)]),
             posedirs=np.zeros((nv, 3, 51 * 9)))  # fmt: skip
    a = from_smpl_dict(h, "SMPLH_TINY.pkl")
    assert a.weights.shape == (nv, 24) and a.j_regressor.shape == (24, nv)
    np.testing.assert_allclose(a.weights, w24, atol=1e-12)
    np.testing.assert_allclose(a.j_regressor, d["J_regressor"], atol=1e-12)
    assert a.posedirs.shape == (nv, 3, 207)
