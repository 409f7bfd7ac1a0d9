"""Golden bytes: five tiny generations (a static sensor, a moving one, a beam footprint with dual
returns, a LiDARCap export, the default beam-edge model; configs in ``tests/data/golden/``) must
reproduce the shipped outputs dataset by dataset: every HDF5 dataset's dtype, shape and values,
every file's attributes and the manifest (but for the software version and the files' sha256,
which hold HDF5's own bytes).

The comparison is the cross-machine contract of docs/FORMAT.md ("Determinism"): on one machine a
run is byte-identical to another, but these references were written on some x86-64 CPU and are
checked on others, so
- every integer, boolean and text dataset, every attribute and the manifest: identical;
- float32 datasets (the points): within ``FLOAT32_ULP`` units in the last place;
- float64 datasets (the motion: pose, trans, joints, the sensor's pose; times): within
  ``FLOAT64_TOL`` relative to max(1, |value|). numpy sends float64 sin/cos/arctan2/... to SVML
  on AVX-512 CPUs, which rounds differently in the last bits; the motion differs there by up to
  ~50 ulp (5e-16 rad, 5e-16 m), nowhere near the tolerance, which is still a picometre.
``.ci/run`` runs this file a second time with numpy, numba and torch held to an older CPU's
instructions (``NPY_DISABLE_CPU_FEATURES``, ``NUMBA_CPU_NAME=generic``, ``ATEN_CPU_CAPABILITY=default``).

A change that is meant to change output bytes regenerates the references and says so in its
commit message:

    python tests/test_golden_bytes.py --regenerate [static moving footprint lidarcap]
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

GOLDEN = Path(__file__).parent / "data" / "golden"
CONFIGS = ("static", "moving", "footprint", "lidarcap", "edge")
VOLATILE_ATTRS = ("software",)  # the package version: not an output of the simulation
VOLATILE_MANIFEST = ("simlidar", "sha256")
FLOAT32_ULP = 1  # a float64 difference in the last bits flips a float32 rounding about once in 1e8 values
FLOAT64_TOL = 1e-12


def _clean_manifest(value):
    if isinstance(value, dict):
        return {k: _clean_manifest(v) for k, v in value.items() if k not in VOLATILE_MANIFEST}
    if isinstance(value, list):
        return [_clean_manifest(v) for v in value]
    return value


def _attr(value) -> object:
    if isinstance(value, bytes):
        return value.decode()
    if isinstance(value, np.ndarray):
        return {"dtype": str(value.dtype), "shape": list(value.shape), "values": value.tolist()}
    if isinstance(value, np.generic):
        return value.item()
    return value


def outputs(folder: Path) -> dict[str, np.ndarray]:
    """Every dataset of every HDF5 file under ``folder`` ("<file>:<dataset>"), each file's
    attributes and the manifest (as JSON text arrays)."""
    out: dict[str, np.ndarray] = {}
    manifest = json.loads((folder / "manifest.json").read_text())
    out["manifest.json"] = np.array(json.dumps(_clean_manifest(manifest), sort_keys=True))
    for path in sorted([*folder.glob("*.hdf5"), *folder.glob("sequences/*.h5")]):
        rel = path.relative_to(folder).as_posix()
        with h5py.File(path, "r") as f:
            groups = {"": f}
            f.visititems(lambda name, obj: groups.__setitem__(name, obj) if isinstance(obj, h5py.Group) else None)
            for name, group in groups.items():
                attrs = {k: _attr(v) for k, v in group.attrs.items() if k not in VOLATILE_ATTRS}
                out[f"{rel}:{name}/@attrs"] = np.array(json.dumps(attrs, sort_keys=True))

            def dataset(name, obj):
                if isinstance(obj, h5py.Dataset):
                    out[f"{rel}:{name}"] = obj[()]

            f.visititems(dataset)
    return out


def generate(name: str, folder: Path) -> Path:
    from simlidar.cli import main

    assert main(["generate", str(GOLDEN / f"{name}.yaml"), "--out", str(folder)]) == 0
    return folder


def reference(name: str) -> dict[str, np.ndarray]:
    with np.load(GOLDEN / f"{name}.npz", allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


def _beyond_contract(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Flat mask of the elements of ``a`` that differ from ``b`` by more than the contract allows
    (NaN only where the reference has NaN)."""
    a, b = a.reshape(-1), b.reshape(-1)
    if a.dtype.kind != "f":
        return a != b
    nan = np.isnan(a) != np.isnan(b)
    both = ~(np.isnan(a) | np.isnan(b))
    if a.dtype == np.float32:
        ulp = np.spacing(np.maximum(np.abs(a), np.abs(b)).astype(np.float32))
        far = np.abs(a.astype(np.float64) - b.astype(np.float64)) > FLOAT32_ULP * ulp.astype(np.float64)
    else:
        far = np.abs(a - b) > FLOAT64_TOL * np.maximum(1.0, np.abs(b))
    return nan | (both & far)


def differences(got: dict[str, np.ndarray], want: dict[str, np.ndarray]) -> list[str]:
    """One line per dataset that breaks the contract: missing, extra, dtype, shape, or the first
    element beyond the tolerance of its dtype (module docstring)."""
    lines = [f"{k}: missing" for k in sorted(set(want) - set(got))]
    lines += [f"{k}: not in the reference" for k in sorted(set(got) - set(want))]
    for k in sorted(set(got) & set(want)):
        a, b = got[k], want[k]
        if a.dtype != b.dtype or a.shape != b.shape:
            lines.append(f"{k}: {a.dtype}{list(a.shape)} vs reference {b.dtype}{list(b.shape)}")
        elif a.tobytes() != b.tobytes():
            if a.ndim == 0:
                lines.append(f"{k}: {str(a)[:200]!r} vs reference {str(b)[:200]!r}")
                continue
            far = np.flatnonzero(_beyond_contract(a, b))
            if len(far):
                i = int(far[0])
                lines.append(f"{k}: element {i} is {a.reshape(-1)[i]!r}, reference {b.reshape(-1)[i]!r} "
                             f"({len(far)} element(s) beyond the contract)")
    return lines


@pytest.mark.parametrize("name", CONFIGS)
def test_outputs_match_the_golden_bytes(name, tmp_path):
    got = outputs(generate(name, tmp_path / name))
    diff = differences(got, reference(name))
    assert not diff, f"{name}: {len(diff)} dataset(s) differ from tests/data/golden/{name}.npz:\n" + "\n".join(diff[:20])


def test_the_clustered_caster_gives_the_static_golden_bytes(tmp_path):
    """The any-ray caster chosen by config (``people_caster: clustered``) on the static sensor: the
    angular caster's hits bit for bit, so every point and label dataset of the reference."""
    import yaml

    from simlidar.cli import main

    cfg = yaml.safe_load((GOLDEN / "static.yaml").read_text())
    cfg["simulation"]["people_caster"] = "clustered"
    path = tmp_path / "static.yaml"
    path.write_text(yaml.safe_dump(cfg))
    assert main(["generate", str(path), "--out", str(tmp_path / "out")]) == 0
    got = outputs(tmp_path / "out")
    want = reference("static")
    data = [k for k in want if ":points/" in k or ":people/" in k or ":frames/" in k]
    assert len(data) > 20
    assert not differences({k: got[k] for k in data}, {k: want[k] for k in data})


def test_a_changed_value_is_named():
    """The comparison is not blind: a float32 range off by 8 ulp, a label off by one and a pose off
    by 1e-9 rad are each reported as their dataset, with the first such element."""
    want = reference("static")
    for suffix, index, change in (
        ("points/range", 3, lambda x: x.view(np.uint32).__setitem__(3, x.view(np.uint32)[3] ^ 8)),
        ("points/ring", 5, lambda x: x.__setitem__(5, x[5] + 1)),
        ("people/pose", 7, lambda x: x.reshape(-1).__setitem__(7, x.reshape(-1)[7] + 1e-9)),
    ):
        key = next(k for k in sorted(want) if k.endswith(suffix))
        changed = want[key].copy()
        change(changed)
        got = {**want, key: changed}
        flat, ref = changed.reshape(-1), want[key].reshape(-1)
        assert differences(got, want) == [
            f"{key}: element {index} is {flat[index]!r}, reference {ref[index]!r} (1 element(s) beyond the contract)"
        ]


def test_last_bit_differences_are_within_the_contract():
    """What another CPU may change: one ulp in a float32 point, a few dozen ulp in a float64 pose."""
    want = reference("static")
    rng_key = next(k for k in sorted(want) if k.endswith("points/range"))
    pose_key = next(k for k in sorted(want) if k.endswith("people/pose"))
    ranges = want[rng_key].copy()
    ranges.view(np.uint32)[3] ^= 1
    pose = want[pose_key].copy()
    pose.reshape(-1)[7] = pose.reshape(-1)[7] + 64 * np.spacing(pose.reshape(-1)[7])
    assert differences({**want, rng_key: ranges, pose_key: pose}, want) == []


def regenerate(names: list[str]) -> None:
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        for name in names:
            arrays = outputs(generate(name, Path(tmp) / name))
            np.savez_compressed(GOLDEN / f"{name}.npz", **arrays)
            print(f"wrote {GOLDEN / name}.npz ({len(arrays)} datasets)")


if __name__ == "__main__":
    if sys.argv[1:2] != ["--regenerate"] or not set(sys.argv[2:]) <= set(CONFIGS):
        sys.exit(f"usage: python tests/test_golden_bytes.py --regenerate [{' '.join(CONFIGS)}] (default: all)")
    regenerate(sys.argv[2:] or list(CONFIGS))
