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
    t0 = time.perf_counter()
    with pytest.raises(SimlidarError, match=expected) as e:
        read_yaml(path, "config")
    assert time.perf_counter() - t0 < 1.0
    assert str(e.value).startswith(str(path)) and "\n" not in str(e.value)


@pytest.mark.parametrize("command", ["generate", "config", "sensors", "study"])
def test_every_tool_refuses_the_alias_bomb_at_once(tmp_path, capsys, command):
    from lidarcap.cli import main as lidarcap_main
    from simlidar.cli import main

    path = tmp_path / "bomb.yaml"
    path.write_text(_bomb())
    t0 = time.perf_counter()
    if command == "generate":
        rc = main(["generate", str(path), "--out", str(tmp_path / "out")])
    elif command in ("config", "sensors"):
        rc = main([command, "show", str(path)] if command == "config" else [command, str(path)])
    else:
        rc = lidarcap_main(["study", str(path), "--out", str(tmp_path / "study")])
    assert rc == 2 and time.perf_counter() - t0 < 1.0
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
