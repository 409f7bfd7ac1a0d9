"""Generation configs: one YAML file crossing sensors x scenes x motions x bodies x placements x
repeats into shards (one shard = one sequence file). ``docs/GENERATE.md`` documents every field.

Everything is resolved and checked before any work starts: unknown sensors, scenes and motions,
people placed inside obstacles or beyond the sensor's range raise ``SimlidarError``.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from simlidar.errors import SimlidarError, fail

DEFAULTS: dict[str, Any] = {
    "name": "dataset",
    "seed": 0,
    "duration_s": 10.0,
    "sensors": ["lidarhuman26m"],
    "scenes": ["patio"],
    "motions": ["walking"],
    "bodies": {"model": "open", "count": 1, "betas": None, "sigma": 1.0},
    "people_per_scene": 1,
    "placements": [{"type": "line", "from": 12.0, "to": 28.0}],
    "repeats": 1,
    "simulation": {"block_columns": 1, "backend": "default", "noise": True, "store": "all", "scope": "all",
                   "store_vertices": False, "reflectivity": [0.3, 0.7]},
    "export": {"lidarcap": True, "test_fraction": 0.25, "full_joints": "official", "min_points": 1},
}
PLACEMENT_TYPES = ("standing", "line", "circle", "random_walk")


@dataclass(frozen=True)
class ShardSpec:
    """One sequence to simulate. Everything a worker needs; picklable; hashed into its name."""

    index: int
    name: str
    sensor: dict            # {"preset": name_or_path, **overrides}
    scene: str
    people: tuple           # of {"motion": {...}, "body": int, "betas": [...], "placement": {...}, "reflectivity": r}
    duration_s: float
    seed: int
    simulation: dict
    body_model: str
    motion_key: str = ""    # the primary person's motion clip (for the train/test split)
    body_key: int = 0       # the primary person's body index (for the train/test split)


@dataclass
class GenerationConfig:
    raw: dict
    source: str
    shards: list[ShardSpec] = field(default_factory=list)

    @property
    def config_hash(self) -> str:
        return hashlib.sha256(json.dumps(self.raw, sort_keys=True).encode()).hexdigest()[:16]


def _merge(base: dict, over: dict) -> dict:
    out = copy.deepcopy(base)
    for k, v in over.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def _as_list(v: Any, src: str, key: str) -> list:
    if isinstance(v, (str, dict)):
        v = [v]
    if not isinstance(v, list) or not v:
        raise fail(src, key, "expected a non-empty list")
    return v


def _motion_entry(m: Any, src: str, i: int) -> dict:
    if isinstance(m, str):
        return {"name": m}
    if isinstance(m, dict) and isinstance(m.get("name", m.get("file")), str):
        return dict(m)
    raise fail(src, f"motions[{i}]", "expected a library action name, a motion file path, or {name: ..., speed: ...}")


def _sensor_entry(s: Any, src: str, i: int) -> dict:
    if isinstance(s, str):
        return {"preset": s}
    if isinstance(s, dict) and isinstance(s.get("preset"), str):
        return dict(s)
    raise fail(src, f"sensors[{i}]", "expected a preset name, a sensor YAML path, or {preset: ..., <overrides>}")


def load_generation_config(path_or_dict: str | os.PathLike | dict, source: str | None = None) -> GenerationConfig:
    """Read, validate and expand a generation config (a YAML path or an already-parsed dict)."""
    if isinstance(path_or_dict, dict):
        user, src = path_or_dict, source or "<config>"
        base_dir = Path.cwd()
    else:
        p = Path(path_or_dict)
        src = str(p)
        if not p.is_file():
            raise fail(src, None, "config file not found")
        try:
            user = yaml.safe_load(p.read_text())
        except yaml.YAMLError as e:
            mark = getattr(e, "problem_mark", None)
            raise fail(src, f"line {mark.line + 1}" if mark else None, f"malformed YAML ({getattr(e, 'problem', e)})") from None
        base_dir = p.parent
    if not isinstance(user, dict):
        raise fail(src, None, "expected a mapping of config fields")
    unknown = sorted(set(user) - set(DEFAULTS))
    if unknown:
        raise fail(src, unknown[0], f"unknown field; expected one of {', '.join(DEFAULTS)}")
    raw = _merge(DEFAULTS, user)
    raw["motions"] = [_motion_entry(m, src, i) for i, m in enumerate(_as_list(raw["motions"], src, "motions"))]
    for m in raw["motions"]:  # motion files are relative to the config file
        f = m.get("file")
        if f and not Path(f).is_absolute():
            m["file"] = str((base_dir / f).resolve())
    raw["sensors"] = [_sensor_entry(s, src, i) for i, s in enumerate(_as_list(raw["sensors"], src, "sensors"))]
    raw["scenes"] = [str(s) for s in _as_list(raw["scenes"], src, "scenes")]
    raw["placements"] = _as_list(raw["placements"], src, "placements")
    cfg = GenerationConfig(raw=raw, source=src)
    cfg.shards = _expand(raw, src)
    return cfg


def _num(v: Any, src: str, key: str, lo: float = -math.inf, hi: float = math.inf) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or not lo <= v <= hi:
        raise fail(src, key, f"expected a number in [{lo}, {hi}], got {v!r}")
    return float(v)


def _betas_for(raw: dict, src: str, num_betas: int) -> list[list[float]]:
    b = raw["bodies"]
    if b.get("betas") is not None:
        arr = np.asarray(b["betas"], dtype=float)
        if arr.ndim != 2 or arr.shape[1] > num_betas or not np.all(np.isfinite(arr)):
            raise fail(src, "bodies.betas", f"expected a list of lists of <= {num_betas} finite numbers")
        arr = np.pad(arr, ((0, 0), (0, num_betas - arr.shape[1])))
        return arr.tolist()
    count = int(_num(b.get("count", 1), src, "bodies.count", 1, 1e6))
    sigma = _num(b.get("sigma", 1.0), src, "bodies.sigma", 0, 5)
    rng = np.random.default_rng([int(raw["seed"]), 0xB0D1E5])
    out = rng.normal(0.0, sigma, size=(count, num_betas))
    out[0] = 0.0  # body 0 is the mean shape
    return np.round(out, 6).tolist()


def _expand(raw: dict, src: str) -> list[ShardSpec]:
    from simlidar.body import read_body_arrays
    from simlidar.motion import list_actions
    from simlidar.scene import load_scene
    from simlidar.sensor import load_sensor

    seed = int(_num(raw["seed"], src, "seed", 0, 2**32 - 1))
    duration = _num(raw["duration_s"], src, "duration_s", 0.05, 3600)
    repeats = int(_num(raw["repeats"], src, "repeats", 1, 1e6))
    k_people = int(_num(raw["people_per_scene"], src, "people_per_scene", 1, 16))
    sim = raw["simulation"]
    _num(sim["block_columns"], src, "simulation.block_columns", 1, 65536)
    if sim["store"] not in ("all", "people"):
        raise fail(src, "simulation.store", f"expected 'all' or 'people', got {sim['store']!r}")
    if sim["scope"] not in ("all", "people"):
        raise fail(src, "simulation.scope", f"expected 'all' (whole sweeps) or 'people' (the people's columns only), got {sim['scope']!r}")
    if raw["export"]["full_joints"] not in ("official", "fk", "posed"):
        raise fail(src, "export.full_joints", "expected 'official' (J_regressor on the posed vertices, beta = 0, no translation), "
                   "'fk' (the FK skeleton, beta = 0) or 'posed' (FK with the person's betas and translation)")
    _num(raw["export"]["test_fraction"], src, "export.test_fraction", 0, 1)

    sensors = []
    for i, s in enumerate(raw["sensors"]):
        over = {k: v for k, v in s.items() if k != "preset"}
        try:
            sensors.append(load_sensor(s["preset"], **over))
        except SimlidarError as e:
            raise SimlidarError(f"{src}: sensors[{i}]: {e}") from None
        except TypeError as e:
            raise fail(src, f"sensors[{i}]", f"unknown sensor override ({e})") from None
    scenes = []
    for i, name in enumerate(raw["scenes"]):
        try:
            scenes.append(load_scene(name))
        except SimlidarError as e:
            raise SimlidarError(f"{src}: scenes[{i}]: {e}") from None
    actions = set(list_actions())
    for i, m in enumerate(raw["motions"]):
        if "file" in m:
            if not Path(m["file"]).is_file():
                raise fail(src, f"motions[{i}].file", f"motion file not found: {m['file']}")
        elif m["name"] not in actions and not Path(m["name"]).is_file():
            raise fail(src, f"motions[{i}]", f"unknown motion {m['name']!r}; expected a library action ({', '.join(sorted(actions))}) or a file")
    try:
        arrays = read_body_arrays(raw["bodies"].get("model", "open"))
    except SimlidarError as e:
        raise SimlidarError(f"{src}: bodies.model: {e}") from None
    betas = _betas_for(raw, src, arrays.num_betas)
    for i, pl in enumerate(raw["placements"]):
        if not isinstance(pl, dict) or pl.get("type") not in PLACEMENT_TYPES:
            raise fail(src, f"placements[{i}].type", f"expected one of {', '.join(PLACEMENT_TYPES)}")
        for key in ("distance", "from", "to", "radius", "min", "max"):
            v = pl.get(key)
            vals = v if isinstance(v, list) else [v] if v is not None else []
            for x in vals:
                x = _num(x, src, f"placements[{i}].{key}", 0.0)
                for s in sensors:
                    if key != "radius" and x > s.max_range_m:
                        raise fail(src, f"placements[{i}].{key}", f"{x} m is beyond {s.name}'s max range {s.max_range_m} m")

    shards: list[ShardSpec] = []
    combos = itertools.product(range(len(sensors)), range(len(scenes)), range(len(raw["motions"])),
                               range(len(betas)), range(len(raw["placements"])), range(repeats))
    refl = sim.get("reflectivity", [0.3, 0.7])
    for index, (si, ci, mi, bi, pi, ri) in enumerate(combos):
        # people depend on everything but the sensor: a config with several sensors scans the
        # same people doing the same motions with each (matched sets), and checks them once
        rng = np.random.default_rng([seed, ci, mi, bi, pi, ri, 0x5EED])
        people = []
        for k in range(k_people):
            m_i, b_i, p_i = (mi, bi, pi) if k == 0 else (int(rng.integers(len(raw["motions"]))),
                                                        int(rng.integers(len(betas))), int(rng.integers(len(raw["placements"]))))
            pl = _resolve_placement(raw["placements"][p_i], scenes[ci], rng)
            people.append({"motion": raw["motions"][m_i], "body": b_i, "betas": betas[b_i], "placement": pl,
                           "reflectivity": float(np.round(rng.uniform(refl[0], refl[1]), 4)),
                           "motion_seed": int(rng.integers(2**31))})
        motion_key = json.dumps(raw["motions"][mi], sort_keys=True)
        sname = f"{index:05d}_{sensors[si].name}_{scenes[ci].name}_{_slug(raw['motions'][mi])}_b{bi}_p{pi}_r{ri}"
        spec = ShardSpec(index=index, name=sname, sensor=raw["sensors"][si], scene=raw["scenes"][ci], people=tuple(people),
                         duration_s=duration, seed=seed, simulation=sim, body_model=raw["bodies"].get("model", "open"),
                         motion_key=motion_key, body_key=bi)
        shards.append(spec)
    _check_placements(shards, scenes, raw, src)
    return shards


def _slug(m: dict) -> str:
    s = Path(m.get("file", m.get("name", "motion"))).stem
    return "".join(c if c.isalnum() or c in "-" else "-" for c in s)[:24]


def _resolve_placement(pl: dict, scene, rng: np.random.Generator) -> dict:
    """Fill a placement's open choices (bands, azimuth, facing) with the shard's generator."""
    out = dict(pl)
    lo, hi = scene.people_azimuth_rad
    if "azimuth_deg" not in out:
        out["azimuth_deg"] = float(np.round(math.degrees(rng.uniform(lo, hi)), 4))
    for key in ("distance", "radius"):
        if isinstance(out.get(key), list):
            a, b = out[key]
            out[key] = float(np.round(rng.uniform(a, b), 4))
    if out["type"] == "standing" and "facing_deg" not in out:
        out["facing_deg"] = float(np.round(rng.uniform(0, 360), 3))
    if out["type"] == "random_walk":
        out.setdefault("min", scene.people_distance_m[0])
        out.setdefault("max", scene.people_distance_m[1])
        out.setdefault("seed", int(rng.integers(2**31)))
    return out


def _check_placements(shards: list[ShardSpec], scenes, raw: dict, src: str) -> None:
    """Place every person's motion (cheap) and refuse any path through an obstacle."""
    from simlidar.simulate.people import placed_motion

    by_name = {s_name: sc for s_name, sc in zip(raw["scenes"], scenes)}
    seen: set[str] = set()
    for spec in shards:
        scene = by_name[spec.scene]
        for k, person in enumerate(spec.people):
            key = json.dumps([spec.scene, person["placement"], person["motion"], person["motion_seed"]], sort_keys=True)
            if key in seen:
                continue
            seen.add(key)
            motion = placed_motion(person, scene, spec.duration_s)
            xy = motion.trans[:, :2]
            bad = scene.point_inside_obstacle(xy)
            if bad.any():
                i = int(np.argmax(bad))
                raise fail(src, f"placements ({spec.name}, person {k + 1})",
                           f"the path passes inside an obstacle of scene {scene.name!r} at x={xy[i, 0]:.2f}, y={xy[i, 1]:.2f} m")
