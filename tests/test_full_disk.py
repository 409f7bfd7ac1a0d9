"""Writing onto a full or read-only filesystem: one line naming the file, exit 2, no traceback, no
crash, no temporary file left, and ``--resume`` completes once there is room. As root the test
mounts a small tmpfs (and a read-only bind mount); where mounting is not allowed it is skipped.
The space checks before writing (generate, export, train) are tested without mounts."""

from __future__ import annotations

import contextlib
import json
import os
import subprocess
import sys
import uuid
from pathlib import Path

import pytest
import yaml

from simlidar.atomic import leftover_temporaries

CONFIG = {
    "seed": 7, "duration_s": 1.0, "sensors": [{"preset": "os1-64", "columns": 1024}], "scenes": ["patio"],
    "motions": ["walking"], "bodies": {"count": 1}, "placements": [{"type": "line", "from": 12.0, "to": 14.0}],
    "simulation": {"store": "all"},
}  # fmt: skip  (one shard of ~3.7 MB)


def _mount(target: Path, *args: str) -> bool:
    target.mkdir(parents=True, exist_ok=True)
    if os.geteuid() != 0:
        return False
    return subprocess.run(["mount", *args, str(target)], capture_output=True).returncode == 0


def _umount(target: Path) -> None:
    subprocess.run(["umount", "-l", str(target)], capture_output=True)


@contextlib.contextmanager
def tmpfs(target: Path, size: str):
    if not _mount(target, "-t", "tmpfs", "-o", f"size={size}", f"simlidar-test-{uuid.uuid4().hex[:6]}"):
        pytest.skip("cannot mount a tmpfs here (needs root and mount permission)")
    try:
        yield target
    finally:
        _umount(target)


def _generate(cfg: Path, out: Path, *extra: str) -> subprocess.CompletedProcess:
    """``simlidar generate`` in a process of its own: a crash (a segmentation fault) shows as its exit code."""
    return subprocess.run([sys.executable, "-m", "simlidar", "generate", str(cfg), "--out", str(out), "--no-export", *extra],
                          capture_output=True, text=True, timeout=600)  # fmt: skip


def _error_line(stderr: str) -> str:
    """The error line; nothing else on stderr but tqdm's bar (carriage returns)."""
    lines = [line for line in stderr.replace("\r", "\n").splitlines() if line.strip() and not line.startswith("generate ")]
    assert len(lines) == 1, stderr
    assert "Traceback" not in stderr
    return lines[0]


@pytest.mark.slow
def test_generation_onto_a_full_disk_stops_in_one_line_and_resumes(tmp_path):
    cfg = tmp_path / "cfg.yaml"
    cfg.write_text(yaml.safe_dump(CONFIG))
    with tmpfs(tmp_path / "disk", "400k") as disk:
        out = disk / "out"
        r = _generate(cfg, out, "--no-space-check")  # past the estimate: the write itself fails
        assert r.returncode == 2, r.stderr
        line = _error_line(r.stderr)
        assert line.startswith("simlidar: error: ") and "sequences/00000_" in line and "No space left on device" in line
        assert "--resume" in line
        assert leftover_temporaries(out) == [] and list((out / "sequences").glob("*.h5")) == []
        assert json.loads((out / "manifest.json").read_text())["shards"] == []

        r = _generate(cfg, out, "--resume")  # the estimate refuses before writing
        assert r.returncode == 2
        line = _error_line(r.stderr)
        assert "estimated" in line and "free" in line and "--no-space-check" in line

        subprocess.run(["mount", "-o", "remount,size=64m", str(disk)], check=True)  # room made
        r = _generate(cfg, out, "--resume")
        assert r.returncode == 0, r.stderr
        assert subprocess.run([sys.executable, "-m", "simlidar", "validate", str(out)], capture_output=True).returncode == 0
        assert leftover_temporaries(out) == []


@pytest.mark.slow
def test_generation_into_a_read_only_folder_stops_in_one_line(tmp_path):
    cfg = tmp_path / "cfg.yaml"
    cfg.write_text(yaml.safe_dump(CONFIG))
    src, ro = tmp_path / "src", tmp_path / "ro"
    src.mkdir()
    if not _mount(ro, "--bind", str(src)):
        pytest.skip("cannot bind-mount here (needs root and mount permission)")
    try:
        if subprocess.run(["mount", "-o", "remount,bind,ro", str(ro)], capture_output=True).returncode:
            pytest.skip("cannot remount read-only here")
        r = _generate(cfg, ro / "out")
        assert r.returncode == 2, r.stderr
        line = _error_line(r.stderr)
        assert str(ro / "out") in line and "Read-only file system" in line
        assert list(src.iterdir()) == []
    finally:
        _umount(ro)


def test_the_space_check_refuses_before_writing_and_the_flag_overrides_it(tmp_path, capsys, monkeypatch):
    """The estimate against the free space (a disk reporting 1 kB free: ``shutil.disk_usage`` is the
    machine's, not the project's), and ``--no-space-check``."""
    import shutil

    from simlidar.cli import main
    from simlidar.generate.config import load_generation_config
    from simlidar.generate.estimate import generation_bytes

    small = {**CONFIG, "duration_s": 0.1, "sensors": [{"preset": "os1-64", "columns": 512}], "simulation": {"store": "people"}}
    cfg = tmp_path / "cfg.yaml"
    cfg.write_text(yaml.safe_dump(small))
    real = load_generation_config(cfg)
    assert 10_000 < generation_bytes(real, real.shards, export=False) < 50_000_000
    usage = shutil.disk_usage(tmp_path)
    monkeypatch.setattr(shutil, "disk_usage", lambda p: usage._replace(free=1000))
    out = tmp_path / "out"
    assert main(["generate", str(cfg), "--out", str(out), "--no-export"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(out) in err[0] and "estimated, 1.0 kB free" in err[0] and "--no-space-check" in err[0]
    assert not (out / "sequences").exists() or list((out / "sequences").iterdir()) == []
    assert main(["generate", str(cfg), "--out", str(out), "--no-export", "--no-space-check"]) == 0


@pytest.mark.slow
def test_training_onto_a_full_disk_stops_in_one_line_and_runs_once_there_is_room(tmp_path):
    from simlidar.body import load_body
    from lidarcap.synthetic import write_stick_body, write_synthetic_lidarcap

    body_path = write_stick_body(tmp_path / "stick.npz")
    body = load_body(body_path)
    for split, seed in (("train", 1), ("test", 2)):
        write_synthetic_lidarcap(tmp_path / "data" / f"lidarcap_{split}.hdf5", body, frames_per_seq=(16,), seed=seed)
    with tmpfs(tmp_path / "disk", "200k") as disk:  # a checkpoint of this model is ~1.4 MB
        run = disk / "run"
        argv = [sys.executable, "-c", "import sys; from lidarcap.cli import main; sys.exit(main())", "train", "--data", str(tmp_path / "data"), "--out", str(run),
                "--body", str(body_path), "--width", "0.05", "--epochs", "1", "--batch-size", "1"]  # fmt: skip
        r = subprocess.run(argv, capture_output=True, text=True, timeout=600)  # the estimate refuses before writing
        assert r.returncode == 2 and "estimated" in r.stderr and "--no-space-check" in r.stderr and not run.exists(), r.stderr
        r = subprocess.run([*argv, "--no-space-check"], capture_output=True, text=True, timeout=600)  # the write itself fails
        assert r.returncode == 2, r.stderr
        lines = [x for x in r.stderr.replace("\r", "\n").splitlines() if x.startswith("lidarcap:")]
        assert len(lines) == 1 and "Traceback" not in r.stderr
        assert f"{run}/best.pt: No space left on device" in lines[0]
        assert leftover_temporaries(run) == [] and not (run / "best.pt").exists()
        subprocess.run(["mount", "-o", "remount,size=64m", str(disk)], check=True)
        assert subprocess.run(argv, capture_output=True, timeout=600).returncode == 0
        assert (run / "last.pt").is_file() and leftover_temporaries(run) == []


@pytest.mark.slow
@pytest.mark.parametrize("fmt", ["mcap", "rosbag2"])
def test_export_onto_a_full_disk_stops_in_one_line(tmp_path, fmt):
    from simlidar.cli import main

    cfg = tmp_path / "cfg.yaml"
    cfg.write_text(yaml.safe_dump({**CONFIG, "duration_s": 0.3}))
    assert main(["generate", str(cfg), "--out", str(tmp_path / "data"), "--no-export"]) == 0
    seq = next((tmp_path / "data" / "sequences").glob("*.h5"))
    with tmpfs(tmp_path / "disk", "100k") as disk:
        target = disk / ("x.mcap" if fmt == "mcap" else "bag")
        argv = [sys.executable, "-m", "simlidar", "export", str(seq), "--format", fmt, "--out", str(target)]
        r = subprocess.run(argv, capture_output=True, text=True, timeout=600)  # the estimate refuses before writing
        assert r.returncode == 2 and "estimated" in r.stderr and "--no-space-check" in r.stderr, r.stderr
        r = subprocess.run([*argv, "--no-space-check"], capture_output=True, text=True, timeout=600)  # the write itself fails
        assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
        assert r.stderr.strip().splitlines() == [f"simlidar: error: {target}: No space left on device "
                                                 "(finished files are kept; nothing half-written is left)"]  # fmt: skip
        assert list(disk.iterdir()) == []  # no partial file or folder
        subprocess.run(["mount", "-o", "remount,size=64m", str(disk)], check=True)
        assert subprocess.run(argv, capture_output=True, timeout=600).returncode == 0 and target.exists()


def _one_kb_free(monkeypatch) -> None:
    """Every folder reports 1 kB free (``shutil.disk_usage`` is the machine's, not the project's)."""
    import shutil

    usage = shutil.disk_usage("/")
    monkeypatch.setattr(shutil, "disk_usage", lambda p: usage._replace(free=1000))


def _refusal(capsys, target) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(target) in err[0], err
    assert "estimated, 1.0 kB free" in err[0] and "--no-space-check" in err[0], err
    return err[0]


@pytest.mark.parametrize("fmt", ["mcap", "rosbag2"])
def test_export_refuses_past_the_free_space_and_the_flag_overrides_it(tmp_path, capsys, monkeypatch, fmt):
    from simlidar.cli import main
    from simlidar.formats.ros import export_bytes

    small = {**CONFIG, "duration_s": 0.1, "sensors": [{"preset": "os1-64", "columns": 512}], "simulation": {"store": "people"}}
    cfg = tmp_path / "cfg.yaml"
    cfg.write_text(yaml.safe_dump(small))
    assert main(["generate", str(cfg), "--out", str(tmp_path / "data"), "--no-export"]) == 0
    seq = next((tmp_path / "data" / "sequences").glob("*.h5"))
    capsys.readouterr()
    with monkeypatch.context() as m:
        _one_kb_free(m)
        target = tmp_path / "rec" / ("x.mcap" if fmt == "mcap" else "bag")
        argv = ["export", str(seq), "--format", fmt, "--out", str(target)]
        assert main(argv) == 2
        assert "1 " + fmt + " recording(s): about " in _refusal(capsys, target)
        assert not target.exists()
        assert main([*argv, "--no-space-check"]) == 0
    written = sum(p.stat().st_size for p in ([target] if target.is_file() else target.rglob("*")) if p.is_file())
    assert written <= export_bytes(seq) < 50 * written + (1 << 20)  # an upper bound, not a wild one


def test_training_refuses_past_the_free_space_and_the_flag_overrides_it(tmp_path, capsys, monkeypatch):
    from lidarcap.cli import main
    from lidarcap.model import LiDARCap, ModelConfig
    from lidarcap.synthetic import write_stick_body, write_synthetic_lidarcap
    from lidarcap.train import CHECKPOINT_FILES, run_bytes
    from simlidar.body import load_body

    body_path = write_stick_body(tmp_path / "stick.npz")
    body = load_body(body_path)
    for split, seed in (("train", 1), ("test", 2)):
        write_synthetic_lidarcap(tmp_path / "data" / f"lidarcap_{split}.hdf5", body, frames_per_seq=(16,), seed=seed)
    run = tmp_path / "run"
    argv = ["train", "--data", str(tmp_path / "data"), "--out", str(run), "--body", str(body_path), "--width", "0.05",
            "--epochs", "1", "--batch-size", "1"]  # fmt: skip
    with monkeypatch.context() as m:
        _one_kb_free(m)
        assert main(argv) == 2
        assert "a run of 1 epoch(s) (checkpoints and logs): about " in _refusal(capsys, run)
        assert not run.exists()
        assert main([*argv, "--no-space-check"]) == 0
    last = (run / "last.pt").stat().st_size
    written = sum(p.stat().st_size for p in run.rglob("*") if p.is_file())
    estimate = run_bytes(LiDARCap(ModelConfig(body=str(body_path), width=0.05)), 1, tmp_path / "data")
    assert written <= estimate and CHECKPOINT_FILES * last <= estimate < 50 * written  # an upper bound, not a wild one


def test_the_estimate_of_a_people_scope_run_bounds_what_it_writes(tmp_path):
    """``store: all`` with ``scope: people`` casts only the people's columns: the estimate counts
    those (several times below whole sweeps) and still bounds the bytes written."""
    from simlidar.generate.config import load_generation_config
    from simlidar.generate.estimate import generation_bytes

    people = {**CONFIG, "duration_s": 0.3, "simulation": {"store": "all", "scope": "people"}}
    cfg = tmp_path / "cfg.yaml"
    cfg.write_text(yaml.safe_dump(people))
    estimate = generation_bytes(load_generation_config(cfg), load_generation_config(cfg).shards, export=False)
    whole = load_generation_config({**people, "simulation": {"store": "all"}})
    assert estimate * 4 < generation_bytes(whole, whole.shards, export=False)
    r = _generate(cfg, tmp_path / "out", "--no-export")
    assert r.returncode == 0, r.stderr
    written = sum(p.stat().st_size for p in (tmp_path / "out").rglob("*") if p.is_file())
    assert 0 < written <= estimate
