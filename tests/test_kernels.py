"""The kernel lists (``simlidar/kernels.json``, ``lidarcap/kernels.json``) and compiling them ahead of the first call.

- every listed kernel is one of the package's numba dispatchers, cached (``cache=True``), and its
  argument types survive the JSON both ways;
- the file is data: a kernel outside the package, an unknown type or malformed JSON is a one-line
  error naming the file and the entry;
- with an empty numba cache, ``simlidar compile`` makes every listed kernel ready (``--check``
  exits 1 before, 0 after), and then generating the demo's config and the golden configs, in this
  process and on a pool's workers, compiles nothing more: the list holds what those runs call.
  Recording the list again (``python -m simlidar compile --record tests/data/golden/*.yaml``) is
  how a kernel's new arguments get in.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from numba.core import types
from numba.core.registry import CPUDispatcher

from simlidar.kernels import Kernel, decode_type, dispatcher, encode_type, load_kernels, merged, split

ROOT = Path(__file__).resolve().parents[1]
GOLDEN = ROOT / "tests" / "data" / "golden"


@pytest.mark.parametrize("which", ["simlidar", "lidarcap"])
def test_every_listed_kernel_is_a_cached_dispatcher_of_the_package(which):
    from lidarcap.kernels import kernels as lidarcap_kernels

    kernels = load_kernels() if which == "simlidar" else lidarcap_kernels()
    assert len(kernels) >= 15 and len({k.qualname for k in kernels}) == len(kernels)
    names = {k.qualname for k in kernels}
    assert all(c in names for k in kernels for c in k.calls)
    for k in kernels:
        d = dispatcher(k)
        assert isinstance(d, CPUDispatcher) and d._cache is not None and d.py_func.__module__ == k.module, k.qualname
        assert d.py_func.__code__.co_argcount == len(k.signatures[0]) and len(set(map(len, k.signatures))) == 1, k.qualname


@pytest.mark.parametrize("t", [types.float64, types.int32, types.uint8, types.boolean, types.float32[:, ::1],
                               types.Array(types.float64, 1, "C", readonly=True), types.int64[::1, :],
                               types.float64[:, :, :], types.UniTuple(types.float64, 4),
                               types.Tuple((types.int64, types.float32[::1])), types.Omitted(None)])
def test_argument_types_survive_the_json(t):
    back = decode_type(json.loads(json.dumps(encode_type(t))), "here")
    assert back == t and type(back) is type(t)


@pytest.mark.parametrize("entry, says", [
    ({"module": "os", "name": "system", "seconds": 1, "signatures": [["int64"]]}, "expected a kernel of simlidar"),
    ({"module": "simlidar.kernels", "name": "__import__('os')", "seconds": 1, "signatures": []}, "expected a kernel"),
    ({"module": "simlidar.raycast.edge", "name": "_sum_beams", "seconds": 1, "signatures": [["pyobject"]]},
     "expected a number or boolean type name"),
    ({"module": "simlidar.raycast.edge", "name": "_sum_beams", "seconds": 1, "signatures": [["float64[9d,C]"]]},
     "an array such as"),
    ({"module": "simlidar.raycast.edge", "name": "_sum_beams", "signatures": [["int64"]]}, "expected module, name"),
])
def test_a_bad_list_is_a_one_line_error_naming_the_entry(tmp_path, entry, says):
    f = tmp_path / "kernels.json"
    f.write_text(json.dumps({"numba": "0", "kernels": [entry]}))
    with pytest.raises(ValueError) as e:
        load_kernels(f)
    assert str(f) in str(e.value) and "kernels[0]" in str(e.value) and says in str(e.value)
    assert "\n" not in str(e.value)
    f.write_text("{not json")
    with pytest.raises(ValueError, match="expected the kernel list's JSON"):
        load_kernels(f)


def test_groups_balance_the_recorded_seconds_and_merging_keeps_every_signature():
    ks = [Kernel("simlidar.m", f"k{i}", ((types.int64,),), s) for i, s in enumerate([3.0, 2.0, 2.0, 1.0, 1.0, 1.0])]
    groups = split(ks, 2)
    assert sorted(k.name for g in groups for k in g) == sorted(k.name for k in ks)
    assert [sum(k.seconds for k in g) for g in groups] == [5.0, 5.0]
    assert len(split(ks[:1], 4)) == 1
    # a caller and its callee stay in one group, the callee first (numba compiles it inside the caller)
    chain = [Kernel("simlidar.m", "outer", ((types.int64,),), 1.0, ("simlidar.m.inner",)),
             Kernel("simlidar.m", "inner", ((types.int64,),), 4.0), Kernel("simlidar.m", "alone", ((types.int64,),), 4.0)]
    groups = split(chain, 2)
    assert sorted([k.name for k in g] for g in groups) == [["alone"], ["inner", "outer"]]
    a = Kernel("simlidar.m", "k", ((types.int64,),), 1.0)
    b = Kernel("simlidar.m", "k", ((types.int64,), (types.float64,)), 2.0)
    (m,) = merged([[a], [b]])
    assert m.signatures == ((types.int64,), (types.float64,)) and m.seconds == 2.0


def _cache_files(cache: Path) -> set[str]:
    return {str(p.relative_to(cache)) for p in cache.rglob("*.nbc")}


@pytest.mark.slow
def test_compiled_ahead_the_demo_and_the_golden_configs_compile_nothing_more(tmp_path):
    cache = tmp_path / "numba-cache"
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}

    def cli(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, "-m", "simlidar", *args], env=env, cwd=ROOT, capture_output=True,
                              text=True, timeout=600)

    before = cli("compile", "--check")
    assert before.returncode == 1 and before.stdout.count("missing: ") == len(load_kernels())
    done = cli("compile")
    assert done.returncode == 0, done.stderr
    assert cli("compile", "--check").returncode == 0
    ready = _cache_files(cache)
    assert len(ready) == sum(len(k.signatures) for k in load_kernels())
    # the demo's config (three frames a shard) and the golden configs, in one process and on two
    # workers, generated in one child process (each run checked by the cache files it adds)
    script = f"""
import json, sys
from pathlib import Path
from simlidar.cli.demo import DEMO_CONFIG
from simlidar.generate.config import load_generation_config
from simlidar.generate.engine import run_generation
cache, out = Path({str(cache)!r}), Path({str(tmp_path)!r})
ready = set(str(p.relative_to(cache)) for p in cache.rglob("*.nbc"))
configs = [("demo", {{**DEMO_CONFIG, "duration_s": 0.3}})] + [(p, p) for p in sorted(Path({str(GOLDEN)!r}).glob("*.yaml"))]
for i, (name, config) in enumerate(configs):
    for workers in (1, 2):
        run_generation(load_generation_config(config, source=str(name)), out / f"out{{i}}-{{workers}}", workers=workers)
        new = set(str(p.relative_to(cache)) for p in cache.rglob("*.nbc")) - ready
        if new:
            sys.exit(f"{{Path(str(name)).name}} --workers {{workers}} compiled kernels the list lacks: {{sorted(new)}}")
"""
    r = subprocess.run([sys.executable, "-c", script], env=env, cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, f"{r.stderr[-2000:]}; record the list again (python -m simlidar compile --record ...)"
    assert "compile kernels" not in r.stderr  # nothing was missing: no run compiled ahead again


@pytest.mark.slow
def test_compiled_ahead_lidarcap_trains_and_evaluates_without_compiling(tmp_path):
    """lidarcap's list: after ``lidarcap compile`` into an empty cache, an epoch of each recipe and
    an evaluation compile nothing more (and ``lidarcap compile --check`` says so first)."""
    cache = tmp_path / "numba-cache"
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
    lidarcap = [sys.executable, "-c", "import sys; from lidarcap.cli import main; sys.exit(main(sys.argv[1:]))"]

    def run(*argv: str) -> subprocess.CompletedProcess:
        return subprocess.run(list(argv), env=env, cwd=ROOT, capture_output=True, text=True, timeout=600)

    data = tmp_path / "data"
    r = run(sys.executable, "-m", "simlidar", "generate", str(GOLDEN / "lidarcap.yaml"), "--out", str(data))
    assert r.returncode == 0, r.stderr[-2000:]
    assert run(*lidarcap, "compile", "--check").returncode == 1
    r = run(*lidarcap, "compile")
    assert r.returncode == 0, r.stderr[-2000:]
    assert run(*lidarcap, "compile", "--check").returncode == 0
    ready = _cache_files(cache)
    for recipe in ("official", "cpu"):
        r = run(*lidarcap, "train", "--data", str(data), "--out", str(tmp_path / recipe), "--epochs", "1", "--recipe", recipe)
        assert r.returncode == 0, r.stderr[-2000:]
        r = run(*lidarcap, "eval", "--ckpt", str(tmp_path / recipe / "last.pt"), "--data", str(data / "lidarcap_train.hdf5"))
        assert r.returncode == 0, r.stderr[-2000:]
        assert "compile kernels" not in r.stderr
        assert _cache_files(cache) == ready, (f"the {recipe} recipe compiled kernels lidarcap's list lacks: "
                                              f"{sorted(_cache_files(cache) - ready)}; lidarcap compile --record")
