"""Generation engine: determinism across workers and engines, resume after SIGINT/SIGKILL,
atomic files, and bad input refused before any work starts."""

from __future__ import annotations

import hashlib
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from simlidar.cli import main
from simlidar.generate.config import load_generation_config
from simlidar.generate.engine import run_generation

SMALL = {
    "seed": 7, "duration_s": 0.2, "sensors": [{"preset": "os1-64", "columns": 512}], "scenes": ["patio"],
    "motions": ["walking", "waving"], "bodies": {"count": 2},
    "placements": [{"type": "line", "from": 12.0, "to": 14.0}], "simulation": {"store": "people"},
}


def _shard_bytes(out: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted((out / "sequences").glob("*.h5"))}


def test_same_bytes_with_one_and_two_workers(tmp_path):
    cfg = load_generation_config(SMALL)
    assert len(cfg.shards) == 4
    run_generation(cfg, tmp_path / "w1", workers=1, quiet=True)
    run_generation(cfg, tmp_path / "w2", workers=2, quiet=True)
    a, b = _shard_bytes(tmp_path / "w1"), _shard_bytes(tmp_path / "w2")
    assert len(a) == 4 and a == b
    ma = json.loads((tmp_path / "w1" / "manifest.json").read_text())
    mb = json.loads((tmp_path / "w2" / "manifest.json").read_text())
    assert ma == mb and ma["complete"]


@pytest.mark.parametrize("scope", ["all", "people"])
def test_frames_do_not_depend_on_the_kernel_threads(scope):
    """Three batches of sweeps (FRAME_BATCH each, the next prepared on a thread while one is
    simulated, its people cast on several threads) equal the single-threaded run, field by field."""
    from simlidar.generate.shard import FRAME_BATCH, build_shard, iter_frames
    from simlidar.parallel import set_threads

    spec = load_generation_config({**SMALL, "duration_s": 2.5 * FRAME_BATCH / 10.0, "motions": ["walking"],
                                   "bodies": {"count": 1}, "simulation": {"scope": scope}}).shards[0]
    built = build_shard(spec)
    runs = []
    for n in (1, 2):
        set_threads(n)
        try:
            runs.append(list(iter_frames(spec, built)))
        finally:
            set_threads(None)
    one, two = runs
    assert len(one) == len(two) == 40 and sum(len(p) for _, _, p, _ in one) > 0
    for (f, t, p, gt), (f2, t2, p2, gt2) in zip(one, two):
        assert (f, t) == (f2, t2)
        assert all(np.array_equal(p[k], p2[k]) for k in p.fields) and all(np.array_equal(gt[k], gt2[k]) for k in gt)


@pytest.mark.slow
def test_ray_engine_gives_the_same_bytes(tmp_path):
    cfg = load_generation_config(SMALL)
    run_generation(cfg, tmp_path / "local", workers=1, quiet=True)
    run_generation(cfg, tmp_path / "ray", workers=2, engine="ray", quiet=True)
    assert _shard_bytes(tmp_path / "local") == _shard_bytes(tmp_path / "ray")


def _cli(args: list[str]) -> subprocess.Popen:
    """The CLI in a subprocess, Ctrl-C at its default even when pytest runs with SIGINT ignored
    (a shell's background job: the child would inherit SIG_IGN and never see the Ctrl-C)."""
    return subprocess.Popen([sys.executable, "-m", "simlidar", *args], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGKILL])
def test_interrupted_run_resumes_to_the_same_manifest(tmp_path, sig):
    cfg_path = tmp_path / "cfg.yaml"
    # 12 shards of 60 frames: still running well after the second (the signal must not come after the end)
    cfg = {**SMALL, "motions": ["walking", "waving", "jumping"], "duration_s": 6.0,
           "placements": [{"type": "line", "from": 12.0, "to": 14.0}, {"type": "standing", "distance": 13.0}]}
    cfg_path.write_text(yaml.safe_dump(cfg))
    ref = tmp_path / "ref"
    assert main(["generate", str(cfg_path), "--out", str(ref), "--no-export"]) == 0
    out = tmp_path / "cut"
    p = _cli(["generate", str(cfg_path), "--out", str(out), "--no-export"])
    seq = out / "sequences"
    deadline = time.time() + 120
    while time.time() < deadline and len(list(seq.glob("*.h5"))) < 2:  # stop mid-run, after some shards
        time.sleep(0.05)
    p.send_signal(sig)
    p.wait(timeout=60)
    assert p.returncode != 0
    manifest = json.loads((out / "manifest.json").read_text())
    assert not manifest["complete"]
    # no partial file under a final name: every final-named file is complete, byte for byte the
    # uninterrupted run's (a kill between a shard's rename and the manifest rewrite may leave a
    # complete file not yet listed; --resume redoes it), and every listed file matches its checksum
    ref_bytes = _shard_bytes(ref)
    for f in seq.glob("*.h5"):
        assert f.read_bytes() == ref_bytes[f.name], f"{f.name} is not complete"
    for e in manifest["shards"]:
        assert (out / e["file"]).is_file()
        assert hashlib.sha256((out / e["file"]).read_bytes()).hexdigest() == e["sha256"]
    assert main(["generate", str(cfg_path), "--out", str(out), "--resume", "--no-export"]) == 0
    assert (out / "manifest.json").read_text() == (ref / "manifest.json").read_text()
    assert _shard_bytes(out) == _shard_bytes(ref)
    assert not list(seq.glob(".*"))


@pytest.mark.parametrize("change, field", [
    ({"motions": ["moonwalk"]}, "motions[0]"),
    ({"sensors": ["vlp-17"]}, "sensors[0]"),
    ({"scenes": ["moon"]}, "scenes[0]"),
    ({"placements": [{"type": "line", "from": 12.0, "to": 300.0}]}, "placements[0].to"),
    ({"placements": [{"type": "teleport"}]}, "placements[0].type"),
    ({"colour": "red"}, "colour"),
])
def test_bad_config_is_refused_before_any_work(tmp_path, capsys, change, field):
    cfg_path = tmp_path / "bad.yaml"
    cfg_path.write_text(yaml.safe_dump({**SMALL, **change}))
    assert main(["generate", str(cfg_path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(cfg_path) in err and field in err, err
    assert not (tmp_path / "out").exists()


def test_person_placed_inside_a_wall_is_refused(tmp_path, capsys):
    scene = tmp_path / "walled.yaml"
    scene.write_text("name: walled\nobjects:\n  - {type: ground, size: [100, 100]}\n"
                     "  - {name: block, type: box, center: [15, 0, 1.5], size: [4, 4, 3]}\n")
    cfg_path = tmp_path / "cfg.yaml"
    cfg_path.write_text(yaml.safe_dump({**SMALL, "scenes": [str(scene)],
                                        "placements": [{"type": "standing", "distance": 15.0, "azimuth_deg": 0.0}]}))
    assert main(["generate", str(cfg_path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "obstacle" in err and str(cfg_path) in err
    assert not (tmp_path / "out").exists()


def test_existing_dataset_needs_resume(tmp_path, capsys):
    cfg = load_generation_config({**SMALL, "motions": ["walking"], "bodies": {"count": 1}})
    run_generation(cfg, tmp_path, quiet=True)
    cfg_path = tmp_path / "c.yaml"
    cfg_path.write_text(yaml.safe_dump({**SMALL, "motions": ["walking"], "bodies": {"count": 1}}))
    assert main(["generate", str(cfg_path), "--out", str(tmp_path)]) == 2
    assert "--resume" in capsys.readouterr().err


def test_validate_finds_a_corrupted_shard(tmp_path, capsys):
    cfg = load_generation_config({**SMALL, "motions": ["walking"], "bodies": {"count": 1}})
    m = run_generation(cfg, tmp_path, quiet=True)
    assert main(["validate", str(tmp_path)]) == 0
    f = tmp_path / m["shards"][0]["file"]
    data = bytearray(f.read_bytes())
    data[len(data) // 2] ^= 0xFF
    f.write_bytes(bytes(data))
    assert main(["validate", str(tmp_path)]) == 1
    assert "checksum" in capsys.readouterr().out


@pytest.mark.parametrize("name", ["example", pytest.param("pretrain", marks=pytest.mark.slow)])
def test_shipped_configs_are_valid(name):
    cfg = load_generation_config(Path(__file__).parents[1] / "configs" / f"{name}.yaml")
    assert len(cfg.shards) > 1
    assert len({s.name for s in cfg.shards}) == len(cfg.shards)
