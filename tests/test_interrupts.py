"""Interruptions at the edges, with real processes, each started in its own process
group the way a terminal runs a command (its Ctrl-C reaches every process of the group):

- a SIGKILL inside the LiDARCap export or a checkpoint write leaves temporary files, which
  ``simlidar validate`` names and ``--resume`` removes, and resuming ends with the bytes of an
  uninterrupted run (generate) or a complete run (train);
- Ctrl-C while worker processes start (the pool of ``generate``, its ``maxtasksperchild``
  replacements, the data-loader workers of ``lidarcap train``) or during a checkpoint write gives
  exit 130 and one line on stderr, never a worker's traceback.
"""

from __future__ import annotations

import contextlib
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from simlidar.atomic import leftover_temporaries
from simlidar.cli import main

pytestmark = [pytest.mark.slow, pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="reads /proc")]

SMALL = {  # tests/test_generate_engine.py's, 4 shards of 20 frames: long enough that an interrupt
    # sent while the workers start cannot come after the run ended (a shard takes ~0.3 s)
    "seed": 7, "duration_s": 2.0, "sensors": [{"preset": "os1-64", "columns": 512}], "scenes": ["patio"],
    "motions": ["walking", "waving"], "bodies": {"count": 2},
    "placements": [{"type": "line", "from": 12.0, "to": 14.0}], "simulation": {"store": "people"},
}
SIGINT_BIT = 1 << (signal.SIGINT - 1)
# the last resort of a hung child; a test normally ends in seconds
TIMEOUT_S = 120
# run ``lidarcap`` with the spawn start method (the default on macOS, and forkserver's import window
# on Python >= 3.14 is the same): its data-loader workers import torch before running any code of
# ours, a window in which a Ctrl-C must still end quietly, without a traceback
LIDARCAP = "import sys; from lidarcap.cli import main; sys.exit(main(sys.argv[1:]))"
LIDARCAP_SPAWN = "import multiprocessing as mp; mp.set_start_method('spawn'); " + LIDARCAP


_STARTED: list[subprocess.Popen] = []


@pytest.fixture(autouse=True)
def _no_stray_processes():
    """A failed test must not leave its command's process group running."""
    yield
    while _STARTED:
        p = _STARTED.pop()
        _signal_group(p, signal.SIGKILL)
        p.wait()


def _default_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _start(args: list[str]) -> subprocess.Popen:
    """Start a command in its own process group (session), as a terminal does, with Ctrl-C at its
    default even when this test runs with SIGINT ignored (a shell's background job)."""
    p = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True,
                         preexec_fn=_default_sigint)
    _STARTED.append(p)
    return p


def _signal_group(p: subprocess.Popen, sig: int) -> None:
    with contextlib.suppress(ProcessLookupError):  # the whole group has exited already
        os.killpg(p.pid, sig)


def _simlidar(*args: str) -> list[str]:
    return [sys.executable, "-m", "simlidar", *args]


def _workers(pgid: int) -> dict[int, bool]:
    """The spawned worker processes of a process group: pid -> whether SIGINT is blocked or ignored."""
    out = {}
    for d in os.listdir("/proc"):
        if not d.isdigit() or int(d) == pgid:
            continue
        try:
            stat = Path(f"/proc/{d}/stat").read_text().rsplit(")", 1)[1].split()
            if int(stat[2]) != pgid or b"spawn_main" not in Path(f"/proc/{d}/cmdline").read_bytes():
                continue
            status = dict(line.split(":\t", 1) for line in Path(f"/proc/{d}/status").read_text().splitlines() if ":\t" in line)
            out[int(d)] = bool((int(status["SigBlk"], 16) | int(status["SigIgn"], 16)) & SIGINT_BIT)
        except (OSError, IndexError, KeyError, ValueError):  # gone meanwhile
            continue
    return out


def _at_least(n: int, workers: dict[int, bool]) -> dict[int, bool] | None:
    return workers if len(workers) >= n else None


def _wait(p: subprocess.Popen, ready, poll_s: float = 0.001):
    """Poll ``ready()`` until it returns something true (returned) or ``p`` exits (None)."""
    deadline = time.monotonic() + TIMEOUT_S
    while p.poll() is None and time.monotonic() < deadline:
        if got := ready():
            return got
        time.sleep(poll_s)
    return None


def _interrupt(p: subprocess.Popen, delay_s: float = 0.0) -> str:
    """Ctrl-C as a terminal sends it (SIGINT to the whole group); returns stderr once it exited."""
    time.sleep(delay_s)
    _signal_group(p, signal.SIGINT)
    _, err = p.communicate(timeout=TIMEOUT_S)
    return err.decode()


_BAR = re.compile(r"[^\r\n]*?\d+%\|[^|\r\n]*\|[^\]\r\n]*\]")  # one tqdm progress-bar frame


def _messages(err: str) -> list[str]:
    """stderr's lines once tqdm's progress bars (and lidarcap's start-up note) are taken out."""
    lines = [line.strip() for line in _BAR.sub("\n", err).splitlines()]
    return [line for line in lines if line and not line.startswith("lidarcap: tensorboard is not installed")]


def _assert_one_line(err: str, prog: str) -> None:
    assert "Traceback" not in err and "Error" not in err, err
    msgs = _messages(err)
    assert len(msgs) == 1 and msgs[0].startswith(f"{prog}: interrupted ("), err


def _tree(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def small(tmp_path_factory) -> tuple[Path, dict[str, bytes]]:
    """The config file and every file of its uninterrupted run (sequences, manifest, LiDARCap export)."""
    root = tmp_path_factory.mktemp("small")
    cfg = root / "small.yaml"
    cfg.write_text(yaml.safe_dump(SMALL))
    assert main(["generate", str(cfg), "--out", str(root / "ref")]) == 0
    ref = _tree(root / "ref")
    assert {"manifest.json", "lidarcap_train.hdf5", "lidarcap_split.json"} <= set(ref)
    return cfg, ref


def test_a_kill_inside_the_lidarcap_export_is_named_by_validate_and_cleaned_by_resume(small, tmp_path, capsys):
    cfg, ref = small
    for attempt in range(3):  # the export lasts ~50 ms: catch its temporary file, or try again
        out = tmp_path / f"cut{attempt}"
        p = _start(_simlidar("generate", str(cfg), "--out", str(out)))
        tmp = _wait(p, lambda: [n for n in os.listdir(out) if n.startswith(".lidarcap")] if out.is_dir() else None)
        if tmp:
            print(f"caught {tmp} on attempt {attempt + 1}")
            _signal_group(p, signal.SIGKILL)
            p.wait(timeout=TIMEOUT_S)
            break
        p.communicate(timeout=TIMEOUT_S)
    else:
        pytest.fail("never caught the LiDARCap export writing its temporary file")
    left = leftover_temporaries(out)
    assert left and all(f.name.startswith(".lidarcap") for f in left), left
    capsys.readouterr()
    assert main(["validate", str(out)]) == 1
    report = capsys.readouterr().out
    assert all(str(f) in report and "temporary file" in report for f in left), report
    assert main(["generate", str(cfg), "--out", str(out), "--resume"]) == 0
    assert not [p for p in out.rglob(".*")]  # no temporary (nor any hidden) file anywhere
    assert _tree(out) == ref
    assert main(["validate", str(out)]) == 0


def test_ctrl_c_while_the_generation_workers_start(small, tmp_path):
    """A worker that is still importing torch when Ctrl-C arrives must not print a KeyboardInterrupt
    traceback: every delay below falls in the second or two the spawned workers spend importing
    torch."""
    cfg, ref = small
    for i, delay in enumerate([0.0, 0.1, 0.6]):
        out = tmp_path / f"cut{i}"
        p = _start(_simlidar("generate", str(cfg), "--out", str(out), "--workers", "2"))
        workers = _wait(p, lambda: _at_least(2, _workers(p.pid)))
        err = _interrupt(p, delay)
        assert p.returncode == 130, err
        _assert_one_line(err, "simlidar")
        assert workers and all(workers.values()), f"workers {workers} must start with SIGINT blocked or ignored"
    assert main(["generate", str(cfg), "--out", str(out), "--resume"]) == 0
    assert _tree(out) == ref


def test_replacement_workers_never_see_ctrl_c_either(tmp_path):
    """maxtasksperchild = 8: with 18 shards on 2 workers the pool starts replacements; every worker,
    watched from its first instant, has SIGINT blocked or ignored, and Ctrl-C right after a
    replacement appears gives the one line."""
    cfg = tmp_path / "many.yaml"
    cfg.write_text(yaml.safe_dump({**SMALL, "duration_s": 1.0, "motions": ["walking", "waving", "jumping"], "bodies": {"count": 3},
                                   "placements": [SMALL["placements"][0], {"type": "standing", "distance": 13.0}],
                                   "simulation": {"store": "people", "scope": "people"}}))  # fmt: skip
    p = _start(_simlidar("generate", str(cfg), "--out", str(tmp_path / "out"), "--workers", "2", "--no-export"))
    seen: dict[int, list[bool]] = {}

    def replacement_started():
        for pid, deaf in _workers(p.pid).items():
            seen.setdefault(pid, []).append(deaf)
        return len(seen) > 2

    assert _wait(p, replacement_started), f"no replacement worker started (workers seen: {sorted(seen)})"
    err = _interrupt(p, 0.05)
    assert p.returncode == 130, err
    _assert_one_line(err, "simlidar")
    assert all(all(v) for v in seen.values()), {pid: f"SIGINT caught in {v.count(False)}/{len(v)} looks" for pid, v in seen.items()}


@pytest.fixture(scope="module")
def tiny_data(tmp_path_factory) -> tuple[Path, Path]:
    """A stick-figure body and a tiny LiDARCap train/test set (one window of 16 frames each)."""
    from simlidar.body import load_body
    from lidarcap.synthetic import write_stick_body, write_synthetic_lidarcap

    root = tmp_path_factory.mktemp("tiny")
    body_path = write_stick_body(root / "stick.npz")
    body = load_body(body_path)
    write_synthetic_lidarcap(root / "data" / "lidarcap_train.hdf5", body, frames_per_seq=(16,), seed=1)
    write_synthetic_lidarcap(root / "data" / "lidarcap_test.hdf5", body, frames_per_seq=(16,), seed=2)
    return root / "data", body_path


def _train_args(data: Path, body: Path, run: Path, *extra: str) -> list[str]:
    return ["train", "--data", str(data), "--out", str(run), "--epochs", "2", "--width", "0.125", "--body", str(body), *extra]


def _writing_last(run: Path):
    """The temporary file of a ``last.pt`` rewrite (epoch 2 on: a complete last.pt exists)."""
    if (run / "last.pt").is_file():
        return [n for n in os.listdir(run) if n.startswith(".last.pt.")]
    return None


def _assert_complete_run(run: Path, epochs: int) -> None:
    from lidarcap.checkpoint import load_checkpoint

    assert not leftover_temporaries(run) and not [p for p in run.rglob(".*")]
    for name in ("last.pt", "best.pt"):
        assert load_checkpoint(run / name)["epoch"] <= epochs - 1
    assert load_checkpoint(run / "last.pt")["epoch"] == epochs - 1
    assert len((run / "log.csv").read_text().splitlines()) == epochs + 1


def test_a_kill_during_a_checkpoint_write_leaves_the_last_one_and_resume_cleans_up(tiny_data, tmp_path):
    from lidarcap.checkpoint import load_checkpoint
    from lidarcap.cli import main as lidarcap_main

    data, body = tiny_data
    for attempt in range(3):
        run = tmp_path / f"run{attempt}"
        p = _start([sys.executable, "-c", LIDARCAP, *_train_args(data, body, run)])
        if tmp := _wait(p, lambda: _writing_last(run)):
            print(f"caught {tmp} on attempt {attempt + 1}")
            _signal_group(p, signal.SIGKILL)
            p.wait(timeout=TIMEOUT_S)
            break
        p.communicate(timeout=TIMEOUT_S)
    else:
        pytest.fail("never caught a checkpoint write")
    left = leftover_temporaries(run)
    assert [f.name for f in left if f.name.startswith(".last.pt.")], left
    assert load_checkpoint(run / "last.pt")["epoch"] == 0  # the previous one, complete
    assert lidarcap_main(_train_args(data, body, run, "--resume")) == 0
    _assert_complete_run(run, epochs=2)


def test_ctrl_c_while_the_data_loader_workers_start_and_during_a_checkpoint_write(tiny_data, tmp_path):
    """Spawned data-loader workers: without the fix a worker's traceback (or the loader's, when
    the interrupt landed inside its start-up) came with each of 4 tries at 0-1 s."""
    from lidarcap.checkpoint import load_checkpoint
    from lidarcap.cli import main as lidarcap_main

    data, body = tiny_data
    for i, delay in enumerate([0.0, 0.5]):
        run = tmp_path / f"start{i}"
        # 40 epochs: still running when the interrupt comes (2 epochs of one window can end first)
        p = _start([sys.executable, "-c", LIDARCAP_SPAWN, *_train_args(data, body, run, "--workers", "2", "--epochs", "40")])
        workers = _wait(p, lambda: _at_least(2, _workers(p.pid)))
        err = _interrupt(p, delay)
        assert p.returncode == 130, err
        _assert_one_line(err, "lidarcap")
        assert workers and all(workers.values()), f"workers {workers} must start with SIGINT blocked or ignored"
        assert not leftover_temporaries(run)
    run = tmp_path / "write"
    p = _start([sys.executable, "-c", LIDARCAP, *_train_args(data, body, run)])
    if _wait(p, lambda: _writing_last(run)):
        err = _interrupt(p)
        assert p.returncode in (0, 130), err  # 0: the write (the run's last) had just finished
        if p.returncode == 130:
            _assert_one_line(err, "lidarcap")
    else:
        p.communicate(timeout=TIMEOUT_S)
    assert not leftover_temporaries(run)
    assert load_checkpoint(run / "last.pt")["epoch"] in (0, 1)  # complete: the old one or the new one
    assert lidarcap_main(_train_args(data, body, run, "--resume")) == 0
    _assert_complete_run(run, epochs=2)


_IN_KERNEL = r"""
import argparse, signal, sys
import numba, numpy as np
from simlidar.cli import run_command

@numba.njit(nogil=True)
def spin(n):
    s = 0.0
    for i in range(n):
        s += np.sqrt(i + 1.0)
    return s

def command(args):
    spin(10)  # compiled before the clock starts
    signal.setitimer(signal.ITIMER_REAL, 0.3)
    for _ in range(400):
        spin(20_000_000)  # ~10 ms each: the Ctrl-C lands inside one
    return 0

# a shell starts a background job ("cmd &" without job control) with SIGINT ignored, and the child
# inherits that: a Ctrl-C from a terminal always meets Python's own handler, so this one does too
signal.signal(signal.SIGINT, signal.default_int_handler)
signal.signal(signal.SIGALRM, lambda *a: signal.raise_signal(signal.SIGINT))
sys.exit(run_command("simlidar", argparse.Namespace(func=command), "finished files are kept"))
"""


@pytest.mark.parametrize("attempt", range(3))
def test_ctrl_c_inside_a_compiled_kernel_gives_130_and_one_line(attempt):
    """A Ctrl-C that lands while a numba kernel runs (numba may report it as a SystemError caused
    by the KeyboardInterrupt) is an interruption like any other: exit 130, one line, no traceback."""
    out = subprocess.run([sys.executable, "-c", _IN_KERNEL], capture_output=True, text=True, timeout=120)
    assert out.returncode == 130, out.stderr[-2000:]
    assert out.stderr.strip().splitlines() == ["simlidar: interrupted (finished files are kept)"]
