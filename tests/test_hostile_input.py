"""Files a stranger might hand a user: a checkpoint is read as data (its code never runs), and a
config built to exhaust the parser (alias bomb, deep nesting, a huge file) or the machine
(absurd sizes) is refused at once, in one line."""

from __future__ import annotations

import os
import pickle
import time

import numpy as np
import pytest
import torch
import yaml

from simlidar.errors import SimlidarError
from simlidar.limits import MAX_DEPTH, MAX_INPUT_BYTES, parse_json, parse_yaml, read_json, read_yaml


class _Payload:
    """Unpickling this runs ``touch MARKER``: what a hostile checkpoint does."""

    def __init__(self, marker):
        self.marker = str(marker)

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


def _hostile(path, layout: str, marker) -> str:
    state = {"format": "lidarcap-checkpoint/1", "config": {}, "model": {}, "epoch": 0, "x": _Payload(marker)}
    if layout == "zip":
        torch.save(state, path)
    elif layout == "legacy":
        torch.save(state, path, _use_new_zipfile_serialization=False)
    else:
        path.write_bytes(pickle.dumps(state))
    return str(path)


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """A stick body and a LiDARCap folder (one 16-frame sequence per split)."""
    from simlidar.body import load_body
    from lidarcap.synthetic import write_stick_body, write_synthetic_lidarcap

    root = tmp_path_factory.mktemp("tiny")
    body_path = write_stick_body(root / "stick.npz")
    body = load_body(body_path)
    for split, seed in (("train", 1), ("test", 2)):
        write_synthetic_lidarcap(root / "data" / f"lidarcap_{split}.hdf5", body, frames_per_seq=(16,), seed=seed)
    return root, body_path


def _commands(ckpt: str, root, body_path) -> dict[str, list[str]]:
    data = str(root / "data")
    return {
        "eval": ["eval", "--ckpt", ckpt, "--data", data],
        "predict": ["predict", "--ckpt", ckpt, "--input", f"{data}/lidarcap_test.hdf5", "--out", str(root / "p.npz")],
        "train --init": ["train", "--data", data, "--out", str(root / "run_init"), "--init", ckpt, "--body", str(body_path),
                         "--width", "0.05", "--epochs", "1", "--batch-size", "1"],
        "stress": ["stress", "--ckpt", ckpt, "--sensors", "vlp-16", "--out", str(root / "stress")],
        "sweep": ["sweep", "distance", "--ckpt", ckpt, "--sensor", "vlp-16", "--out", str(root / "sweep")],
    }  # fmt: skip


@pytest.mark.parametrize("layout", ["zip", "legacy", "raw"])
def test_a_checkpoint_that_runs_code_is_refused_by_every_command(tmp_path, tiny, capsys, layout):
    from lidarcap.cli import main

    root, body_path = tiny
    marker = tmp_path / "MARKER"
    ckpt = _hostile(tmp_path / f"evil_{layout}.pt", layout, marker)
    for name, argv in _commands(ckpt, root, body_path).items():
        assert main(argv) == 2, name
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and ckpt in err, (name, err)
        assert "posix.system" in err and "refused" in err, (name, err)
        assert not marker.exists(), name
    assert not (root / "run_init" / "last.pt").exists()


def test_the_project_s_checkpoints_need_no_allow_list_and_older_ones_still_load(tmp_path):
    from lidarcap.checkpoint import load_checkpoint, save_checkpoint

    rot = np.repeat(np.eye(3)[None], 24, axis=0)
    state = {"config": {"width": 0.05}, "model": {"w": torch.ones(2)}, "epoch": 3, "mean_rotmats": rot,
             "log": [{"loss": np.float64(0.5)}], "train_data": tmp_path}  # fmt: skip
    save_checkpoint(tmp_path / "new.pt", state)
    raw = torch.load(tmp_path / "new.pt", weights_only=True)  # no allow-list at all
    assert isinstance(raw["mean_rotmats"], torch.Tensor) and raw["log"][0]["loss"] == 0.5 and raw["train_data"] == str(tmp_path)
    back = load_checkpoint(tmp_path / "new.pt")
    assert isinstance(back["mean_rotmats"], np.ndarray) and np.array_equal(back["mean_rotmats"], rot)
    assert back["epoch"] == 3 and torch.equal(back["model"]["w"], torch.ones(2))

    torch.save({"format": "lidarcap-checkpoint/1", **state, "train_data": str(tmp_path)}, tmp_path / "old.pt")  # as before
    old = load_checkpoint(tmp_path / "old.pt")  # numpy arrays and scalars: the narrow legacy allow-list
    assert np.array_equal(old["mean_rotmats"], rot) and old["log"][0]["loss"] == 0.5


def test_an_official_release_layout_loads_as_data(tmp_path):
    """The official ``{"state_dict": OrderedDict of tensors}`` passes ``weights_only`` (the full
    renaming is tested in test_lidarcap_official.py)."""
    from collections import OrderedDict

    from lidarcap.checkpoint import _load_data

    sd = OrderedDict([("module.pose_s1.linear1.weight", torch.zeros(2, 2))])
    torch.save({"state_dict": sd}, tmp_path / "official.pth")
    assert torch.equal(_load_data(tmp_path / "official.pth", "cpu")["state_dict"]["module.pose_s1.linear1.weight"], sd[
        "module.pose_s1.linear1.weight"])


# --- configs -------------------------------------------------------------------------------------------
def _bomb() -> str:
    lines = ["a0: &a0 [x, x, x, x, x, x, x, x, x, x]"]
    lines += [f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 10) + "]" for i in range(1, 10)]
    return "\n".join(lines) + "\n"


HOSTILE = {
    "alias bomb": (_bomb(), "aliases are expanded"),
    "10,000-level nesting": ("a: " + "[" * 10_000 + "]" * 10_000 + "\n", f"deeper than {MAX_DEPTH} levels"),
    "recursive alias": ("a: &a [1, *a]\n", "recursive alias"),
    "over the size limit": ("a: [" + "1, " * (MAX_INPUT_BYTES // 3) + "1]\n", "at most 16 MiB"),
}


@pytest.mark.parametrize("case", sorted(HOSTILE))
def test_a_hostile_yaml_is_refused_in_under_a_second(tmp_path, case):
    text, expected = HOSTILE[case]
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    t0 = time.process_time()  # the work this process did, not the wall clock of a shared machine
    with pytest.raises(SimlidarError, match=expected) as e:
        read_yaml(path, "config")
    assert time.process_time() - t0 < 1.0
    assert str(e.value).startswith(str(path)) and "\n" not in str(e.value)


@pytest.mark.parametrize("command", ["generate", "config", "sensors", "study"])
def test_every_tool_refuses_the_alias_bomb_at_once(tmp_path, capsys, command):
    from lidarcap.cli import main as lidarcap_main
    from simlidar.cli import main

    path = tmp_path / "bomb.yaml"
    path.write_text(_bomb())
    t0 = time.process_time()
    if command == "generate":
        rc = main(["generate", str(path), "--out", str(tmp_path / "out")])
    elif command in ("config", "sensors"):
        rc = main([command, "show", str(path)] if command == "config" else [command, str(path)])
    else:
        rc = lidarcap_main(["study", str(path), "--out", str(tmp_path / "study")])
    assert rc == 2 and time.process_time() - t0 < 1.0
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(path) in err and "aliases are expanded" in err


def test_calibration_files_and_json_have_the_same_limits(tmp_path):
    from simlidar.camera.presets import load_camera

    deep = tmp_path / "cam.json"
    deep.write_text("[" * 10_000 + "]" * 10_000)
    bomb = tmp_path / "cam.yaml"
    bomb.write_text("%YAML:1.0\n" + _bomb())  # the header dropped, line numbers still the file's (a5 on line 7)
    for path, expected in ((deep, "deeper than"), (bomb, "line 7: more than")):
        t0 = time.perf_counter()
        with pytest.raises(SimlidarError, match=expected):
            load_camera(str(path))
        assert time.perf_counter() - t0 < 1.0
    with pytest.raises(SimlidarError, match="deeper than"):
        read_json(deep)
    with pytest.raises(SimlidarError, match="malformed JSON"):
        parse_json("{", "x.json")
    with pytest.raises(SimlidarError, match="aliases"):
        parse_yaml(_bomb(), "sensor attribute")
    assert parse_yaml(yaml.safe_dump({"a": [1, 2, {"b": "c"}]}), "ok") == {"a": [1, 2, {"b": "c"}]}


# --- absurd sizes --------------------------------------------------------------------------------------
SMALL = {"seed": 7, "duration_s": 0.2, "sensors": [{"preset": "os1-64", "columns": 512}], "scenes": ["patio"],
         "motions": ["walking"], "bodies": {"count": 1}, "placements": [{"type": "line", "from": 12.0, "to": 14.0}]}


@pytest.mark.parametrize("change, expected", [
    ({"sensors": [{"preset": "os1-64", "columns": 100_000_000}]}, "columns: expected less than or equal to 16384"),
    ({"duration_s": 1.0e9}, "duration_s: expected less than or equal to 3600"),
    ({"bodies": {"count": 1_000_000}}, "bodies.count: 1,000,000 bodies .* that fits in memory"),
    ({"bodies": {"count": 1_000_000, "population": "mean"}, "repeats": 1_000_000}, "a plan of 1,000,000,000,000 shards .* fits in memory"),
])  # fmt: skip
def test_absurd_sizes_are_refused_before_any_work(change, expected):
    from simlidar.generate.config import load_generation_config
    from simlidar.limits import memory_bytes

    if "bodies.count" in expected and memory_bytes() > 300e9:  # a million bodies' templates: ~330 GB
        pytest.skip("this machine could hold a million bodies' templates")

    with pytest.raises(SimlidarError, match=expected):
        load_generation_config({**SMALL, **change})


def test_an_hdf5_input_declaring_a_huge_shape_is_refused(tmp_path):
    """A few kB of file declaring 10^12 frames: refused before any allocation."""
    import h5py

    from lidarcap.data import read_labels

    path = tmp_path / "lidarcap_test.hdf5"
    n = 10**12
    with h5py.File(path, "w") as f:
        for key, tail in {"pose": (72,), "shape": (10,), "trans": (3,), "point_clouds": (512, 3), "points_num": ()}.items():
            f.create_dataset(key, shape=(n, *tail), dtype="f4", chunks=(1, *tail) if tail else (1024,))
    assert path.stat().st_size < 100_000
    with pytest.raises(SimlidarError, match="that fits in memory"):
        read_labels(path)


# --- declared counts in input files --------------------------------------------------------------------
BVH_HEAD = """HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Spine
  {
    OFFSET 0 10 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 10 0
    }
  }
}
MOTION
"""


def _refused_fast(call, expected: str, source) -> str:
    """``call()`` raises a one-line SimlidarError naming ``source`` and matching ``expected`` within
    a second; returns the message."""
    t0 = time.perf_counter()
    with pytest.raises(SimlidarError, match=expected) as e:
        call()
    assert time.perf_counter() - t0 < 1.0
    msg = str(e.value)
    assert msg.startswith(str(source)) and "\n" not in msg, msg
    return msg


def test_a_bvh_declaring_a_billion_frames_is_refused_at_once(tmp_path, capsys):
    from simlidar.cli import main
    from simlidar.motion import load_motion
    from simlidar.motion.bvh import parse_bvh

    path = tmp_path / "huge.bvh"
    path.write_text(BVH_HEAD + "Frames: 1000000000\nFrame Time: 0.033333\n" + "0 90 0 0 0 0 0 0 0\n" * 40)
    assert path.stat().st_size < 1500
    msg = _refused_fast(lambda: load_motion(path), "line 17: Frames: a count the file can hold: it declares 1,000,000,000", path)
    assert "hold at most" in msg
    assert main(["motion", "show", str(path), "--out", str(tmp_path / "m.png")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(path) in err[0] and "1,000,000,000" in err[0]
    assert not (tmp_path / "m.png").exists()

    path.write_text(BVH_HEAD + "Frames: 40\nFrame Time: 0.033333\n" + "0 90 0 0 0 0 0 0 0\n" * 40)  # the count it holds
    assert parse_bvh(path).num_frames == 40


def _ply(path, fmt: str, vertices: int, body: bytes) -> None:
    path.write_bytes(f"ply\nformat {fmt} 1.0\nelement vertex {vertices}\nproperty float x\nproperty float y\n"
                     "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n".encode() + body)  # fmt: skip


def _scene_with(tmp_path, mesh: str):
    scene = tmp_path / "scene.yaml"
    scene.write_text(yaml.safe_dump({"objects": [{"type": "ground", "size": [40, 40]}, {"type": "mesh", "file": mesh}]}))
    return scene


@pytest.mark.parametrize("fmt", ["binary_little_endian", "ascii"])
def test_a_scene_mesh_declaring_a_trillion_vertices_is_refused_before_allocation(tmp_path, fmt):
    import struct

    from simlidar.scene import load_scene

    mesh = tmp_path / "huge.ply"
    tri = struct.pack("<9f", 0, 0, 0, 1, 0, 0, 0, 1, 0) + struct.pack("<B3i", 3, 0, 1, 2) if fmt != "ascii" else \
        b"0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"  # fmt: skip
    _ply(mesh, fmt, 10**12, tri)
    scene = _scene_with(tmp_path, "huge.ply")
    msg = _refused_fast(lambda: load_scene(scene), "element vertex: a count the file can hold: it declares 1,000,000,000,000", mesh)
    assert "hold at most" in msg
    _ply(mesh, fmt, 3, tri)  # the same file with its true count loads
    assert len(load_scene(scene).meshes[-1].faces) == 1


def test_a_binary_stl_declaring_more_triangles_than_it_holds_is_refused(tmp_path):
    from simlidar.scene import load_scene

    mesh = tmp_path / "huge.stl"
    mesh.write_bytes(b"\0" * 80 + (4_000_000_000).to_bytes(4, "little") + b"\0" * 100)
    _refused_fast(lambda: load_scene(_scene_with(tmp_path, "huge.stl")), "triangle count: .* it declares 4,000,000,000", mesh)


def _smpl_arrays(nv: int = 30, nf: int = 20) -> dict[str, np.ndarray]:
    from simlidar.body import SMPL_PARENTS

    rng = np.random.default_rng(0)
    return {"v_template": rng.normal(size=(nv, 3)), "shapedirs": np.zeros((nv, 3, 10)), "posedirs": np.zeros((nv, 3, 207)),
            "J_regressor": np.full((24, nv), 1.0 / nv), "weights": np.full((nv, 24), 1.0 / 24),
            "kintree_table": np.array([[-1, *SMPL_PARENTS[1:]], list(range(24))]), "f": rng.integers(0, nv, (nf, 3))}  # fmt: skip


@pytest.mark.parametrize("change, expected", [
    ({"shapedirs": np.zeros((31, 3, 10))}, r"shapedirs: shape \(30, 3, K\), got \(31, 3, 10\)"),
    ({"J_regressor": np.zeros((24, 29))}, r"weights/J_regressor/kintree_table: shapes .* got \(30, 24\)/\(24, 29\)/\(2, 24\)"),
    ({"posedirs": np.zeros((30, 2, 207))}, r"posedirs: shape \(30, 3, P\), got \(30, 2, 207\)"),
    ({"f": np.zeros((0, 3), np.int64)}, r"f: shape \(F, 3\) with F >= 1"),
])  # fmt: skip
def test_an_smpl_npz_whose_shapes_disagree_is_refused_in_one_line(tmp_path, change, expected):
    from simlidar.body import load_body

    path = tmp_path / "model.npz"
    np.savez(path, **{**_smpl_arrays(), **change})
    _refused_fast(lambda: load_body(path), expected, path)
    np.savez(path, **_smpl_arrays())
    assert load_body(path).num_vertices == 30  # the consistent file loads


def test_absurd_vertex_counts_are_refused_before_any_array_is_read(tmp_path):
    """An .npz whose header declares 10^12 vertices over a few bytes, a pickle's sparse regressor
    of 10^12 columns, a consistent body whose float64 arrays could not fit in memory: each one
    line, nothing allocated."""
    import io
    import zipfile

    import scipy.sparse

    from simlidar.body import load_body
    from simlidar.body.arrays import from_smpl_dict
    from simlidar.limits import memory_bytes

    path = tmp_path / "bomb.npz"
    np.savez(path, **_smpl_arrays())
    with zipfile.ZipFile(path) as zf:
        members = {n: zf.read(n) for n in zf.namelist()}
    header = np.lib.format.header_data_from_array_1_0(np.zeros((30, 3)))
    with zipfile.ZipFile(path, "w") as zf:  # v_template's header says 10^12 rows over 720 bytes of data
        for name, data in members.items():
            if name == "v_template.npy":
                buf = io.BytesIO()
                np.lib.format.write_array_header_1_0(buf, {**header, "shape": (10**12, 3)})
                data = buf.getvalue() + data[-720:]
            zf.writestr(name, data)
    _refused_fast(lambda: load_body(path), r"v_template of shape \(1000000000000, 3\): a count the file can hold", path)

    d = _smpl_arrays()
    d["J_regressor"] = scipy.sparse.csr_matrix((np.ones(1), np.zeros(1, np.int64), np.r_[0, np.ones(24, np.int64)]), shape=(24, 10**12))
    _refused_fast(lambda: from_smpl_dict(d, "model.pkl"), r"J_regressor/kintree_table: .*\(24, 1000000000000\)", "model.pkl")
    nv = memory_bytes() // 24 + 1  # its template alone (float64) is more than the machine's memory
    d = _smpl_arrays(nv=1)
    big = {k: np.broadcast_to(v, (nv, *v.shape[1:])) if k in ("v_template", "shapedirs", "posedirs", "weights") else v
           for k, v in d.items()}  # fmt: skip
    big["J_regressor"] = scipy.sparse.csr_matrix((24, nv))
    _refused_fast(lambda: from_smpl_dict(big, "model.pkl"), f"a body model of {nv:,} vertices that fits in memory", "model.pkl")


def test_an_open_body_file_whose_shapes_disagree_is_refused(tmp_path):
    from simlidar.body import load_body
    from simlidar.body.loader import builtin_path

    with np.load(builtin_path("open"), allow_pickle=False) as z:
        d = {k: z[k] for k in z.files}
    path = tmp_path / "open.npz"
    np.savez(path, **{**d, "weight_values": d["weight_values"][:-1]})
    _refused_fast(lambda: load_body(path), "weight_joints/weight_values: two arrays of shape", path)
    np.savez(path, **{**d, "jreg_cols": d["jreg_cols"] + 10**6})
    _refused_fast(lambda: load_body(path), "jreg_cols: indices in", path)


def test_an_amass_npz_declaring_a_huge_shape_is_refused(tmp_path):
    import zipfile

    from simlidar.motion import load_motion

    path = tmp_path / "walk.npz"
    with zipfile.ZipFile(path, "w") as zf:
        for name, shape in {"poses": (10**12, 156), "trans": (10**12, 3)}.items():
            with zf.open(f"{name}.npy", "w") as f:
                np.lib.format.write_array_header_1_0(f, {"descr": "<f8", "fortran_order": False, "shape": shape})
                f.write(b"\0" * 64)
    _refused_fast(lambda: load_motion(path), r"poses of shape \(1000000000000, 156\): a count the file can hold", path)


def test_a_bvh_joint_mapping_goes_through_the_bounded_loader(tmp_path):
    from simlidar.motion.retarget import read_mapping

    path = tmp_path / "map.yaml"
    path.write_text(_bomb())
    _refused_fast(lambda: read_mapping(str(path), "x.bvh"), "aliases are expanded", path)
    path.write_text("Bein_L: L_hip\n")
    assert read_mapping(str(path), "x.bvh") == {"Bein_L": "L_hip"}
    path.write_text("- Bein_L\n")
    _refused_fast(lambda: read_mapping(str(path), "x.bvh"), "mapping: a YAML mapping", path)
