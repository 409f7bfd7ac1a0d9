"""Generation configs: one YAML file crossing sensors x scenes x motions x bodies x placements x
repeats into shards (one shard = one sequence file). ``docs/GENERATE.md`` documents every field;
the schema is ``simlidar.generate.schema.GenerationFile``.

Everything is validated and resolved here, once, before any work starts: field types and ranges
(the schema), sensor presets and files (each read once), scenes, motion files and actions, the
body model, distances against each sensor's range and paths through obstacles. Downstream code
receives typed values (``ShardSpec`` holds the resolved ``Sensor``, ``Scene`` and ``Simulation``).
"""

from __future__ import annotations

import hashlib
import itertools
import json
import os
import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from simlidar.body import load_body, read_body_arrays
from simlidar.body.clothing import draw_outfit
from simlidar.body.population import POPULATIONS, draw_betas
from simlidar.camera.schema import CameraSetup, resolve_camera
from simlidar.errors import SimlidarError, fail
from simlidar.generate.schema import GenerationFile, SceneEntry, Simulation
from simlidar.placement import placement_of
from simlidar.scene import Scene, load_scene
from simlidar.limits import check_memory
from simlidar.motion import list_actions
from simlidar.platform import PLATFORMS, PlatformSection
from simlidar.schema import read_yaml, validate
from simlidar.sensor import Sensor, load_sensor
from simlidar.simulate.people import placed_motion

__all__ = ["GenerationConfig", "ShardSpec", "load_generation_config"]


@dataclass(frozen=True)
class ShardSpec:
    """One sequence to simulate. Everything a worker needs, resolved; picklable."""

    index: int
    name: str
    sensor: Sensor
    scene: Scene
    people: tuple[dict, ...]  # {"motion": {...}, "body": int, "betas": [...], "placement": Placement (resolved),
                              #  "reflectivity": r, "motion_seed": s[, "clothing": simlidar.body.clothing.draw_outfit record]}
    duration_s: float
    seed: int
    simulation: Simulation
    body_model: str
    motion_key: str = ""    # the primary person's motion clip (for the train/test split)
    body_key: int = 0       # the primary person's body index (for the train/test split)
    platform: PlatformSection | None = None  # the sensor entry's validated platform section (None = static on the mount)
    deskew: bool = False          # also store motion-compensated points (moving platforms)
    cameras: tuple[CameraSetup, ...] = ()  # the sensor entry's cameras, resolved

    @property
    def wearer(self) -> int | None:
        """0-based index of the person carrying the sensor (``Platform.wearer``: not cast, not seen
        by the rig's cameras), None if none."""
        return None if self.platform is None else PLATFORMS[self.platform.type].wearer(self.platform)

    def people_records(self) -> list[dict]:
        """The people as a sequence file records them (each placement's ``record()``)."""
        return [{**p, "placement": p["placement"].record()} for p in self.people]

    @property
    def n_frames(self) -> int:
        """Sweeps in the sequence: the duration at the sensor's rate, at least one."""
        return frames_in(self.duration_s, self.sensor.rate_hz)


def frames_in(duration_s: float, rate_hz: float) -> int:
    """Sweeps of a sequence of ``duration_s`` at ``rate_hz``: round(duration x rate), at least one."""
    return max(1, int(round(duration_s * rate_hz)))


@dataclass
class GenerationConfig:
    """A validated config: ``model`` (typed), ``raw`` (its canonical dict: what the manifest and
    the sequence files record and the hash is taken of), ``source`` and the expanded ``shards``."""

    model: GenerationFile
    raw: dict
    source: str
    shards: list[ShardSpec] = field(default_factory=list)

    @property
    def config_hash(self) -> str:
        return hashlib.sha256(json.dumps(self.raw, sort_keys=True).encode()).hexdigest()[:16]


def parse_generation_config(path_or_dict: str | os.PathLike | dict, source: str | None = None) -> GenerationFile:
    """Schema-validate a config (a YAML path or an already-parsed dict); no world look-ups."""
    if isinstance(path_or_dict, dict):
        data, src, base_dir = path_or_dict, source or "<config>", Path.cwd()
    else:
        p = Path(path_or_dict)
        src, base_dir = str(p), p.parent
        if not p.is_file():
            raise fail(src, None, "config file not found")
        data = read_yaml(p, "config")
    return validate(GenerationFile, data, src, base_dir=str(base_dir))


def load_generation_config(path_or_dict: str | os.PathLike | dict, source: str | None = None) -> GenerationConfig:
    """Read, validate, resolve and expand a generation config (a YAML path or a parsed dict)."""
    model = parse_generation_config(path_or_dict, source)
    src = source or (str(path_or_dict) if not isinstance(path_or_dict, dict) else "<config>")
    cfg = GenerationConfig(model=model, raw=model.canonical(), source=src)
    cfg.shards = _expand(cfg, src)
    return cfg


def _betas_for(model: GenerationFile, src: str, num_betas: int) -> list[list[float]]:
    """The bodies' betas (``bodies.count`` rows, or ``bodies.betas`` padded with zeros to
    ``num_betas``): population ``mean``: N(0, sigma) with body 0 the mean shape; ``realistic`` and
    ``paper``: drawn from the population (``simlidar.body.population.draw_betas``). Seeded by the
    master seed; rounded to 1e-6."""
    b = model.bodies
    if b.betas is not None:
        if max(len(row) for row in b.betas) > num_betas:
            raise fail(src, "bodies.betas", f"at most {num_betas} betas per body (the body model's), found {max(map(len, b.betas))}")
        arr = np.array([row + [0.0] * (num_betas - len(row)) for row in b.betas], dtype=float)
        return arr.tolist()
    rng = np.random.default_rng([int(model.seed), 0xB0D1E5])
    if b.population != "mean":
        return np.round(_population_betas(model, rng, src), 6).tolist()
    out = rng.normal(0.0, b.sigma, size=(b.count, num_betas))
    out[0] = 0.0  # body 0 is the mean shape
    return np.round(out, 6).tolist()


def _population_betas(model: GenerationFile, rng: np.random.Generator, src: str) -> np.ndarray:
    """(count, K) betas of ``bodies.count`` bodies of ``bodies.population`` (heights need the body model)."""
    body = load_body(model.bodies.model)
    check_memory(src, "bodies.count", 3.0 * model.bodies.count * body.num_vertices * 8,
                 f"{model.bodies.count:,} bodies (each body's shaped template is computed to set its height)")
    return draw_betas(POPULATIONS[model.bodies.population], body, model.bodies.count, int(model.seed), rng)


_MOUNT_FIELDS = ("x", "y", "z", "roll_deg", "pitch_deg", "yaw_deg")  # Scene.sensor_mount's order (angles in radians there)


def _moved_scene(entry: SceneEntry) -> Scene:
    """The entry's scene with the mount fields it gives in place of the scene's own."""
    scene = load_scene(entry.scene)
    mount = list(scene.sensor_mount)  # the fields not given keep the scene's exact values
    for key, value in entry.mount_overrides().items():
        i = _MOUNT_FIELDS.index(key)
        mount[i] = math.radians(value) if key.endswith("_deg") else float(value)
    return replace(scene, sensor_mount=tuple(mount), name=entry.name or scene.name)


def _resolve_world(cfg: GenerationConfig, src: str):
    """Sensors (each entry read once), scenes and the body model; errors name the config field."""
    raw = cfg.raw
    sensors = []
    for i, s in enumerate(raw["sensors"]):
        over = {k: v for k, v in s.items() if k not in ("preset", "platform", "deskew", "cameras")}
        try:
            sensors.append(load_sensor(s["preset"], yaml_overrides=over))
        except SimlidarError as e:
            raise SimlidarError(f"{src}: sensors[{i}]: {e}") from None
        _check_platform(_platform_of(cfg.model.sensors[i]), sensors[-1], cfg.model, src, f"sensors[{i}].platform")
    cameras = [_resolve_cameras(entry, sensor, src, f"sensors[{i}]") for i, (entry, sensor) in enumerate(zip(cfg.model.sensors, sensors))]
    scenes = []
    for i, entry in enumerate(cfg.model.scenes):
        try:
            scenes.append(load_scene(entry) if isinstance(entry, str) else _moved_scene(entry))
        except SimlidarError as e:
            raise SimlidarError(f"{src}: scenes[{i}]: {e}") from None
    actions = set(list_actions())
    for i, m in enumerate(raw["motions"]):
        if "file" in m:
            if not Path(m["file"]).is_file():
                raise fail(src, f"motions[{i}].file", f"an existing motion file, found no file {m['file']}")
        elif m["name"] not in actions and not Path(m["name"]).is_file():
            raise fail(src, f"motions[{i}].name", f"a library action ({', '.join(sorted(actions))}) or a motion file, found {m['name']!r}")
    try:
        arrays = read_body_arrays(raw["bodies"]["model"])
    except SimlidarError as e:
        raise SimlidarError(f"{src}: bodies.model: {e}") from None
    return sensors, scenes, arrays, cameras


def _resolve_cameras(entry, sensor, src: str, where: str) -> tuple:
    """The ``CameraSetup``s of a sensor entry's ``cameras`` (fps defaulting to the sensor's rate)."""
    if isinstance(entry, str) or not entry.cameras:
        return ()
    return tuple(resolve_camera(c, sensor.rate_hz, src, f"{where}.cameras[{j}]") for j, c in enumerate(entry.cameras))


def _platform_of(entry) -> PlatformSection | None:
    """A sensor entry's validated ``platform`` section (None: static on the scene's mount)."""
    return None if isinstance(entry, str) else entry.platform


def _check_platform(section: PlatformSection | None, sensor, model: GenerationFile, src: str, where: str) -> None:
    """The platform kind's own check against the sequence (``Platform.check``: its sweeps' end,
    its people); errors name the section's key."""
    if section is None:
        return
    end = frames_in(model.duration_s, sensor.rate_hz) / sensor.rate_hz
    try:
        PLATFORMS[section.type].check(section, end, model.people_per_scene)
    except SimlidarError as e:
        raise SimlidarError(f"{src}: {where}.{e}") from None


def _expand(cfg: GenerationConfig, src: str) -> list[ShardSpec]:
    raw, model = cfg.raw, cfg.model
    sensors, scenes, arrays, cameras = _resolve_world(cfg, src)
    betas = _betas_for(model, src, arrays.num_betas)
    placements = [placement_of(section) for section in model.placements]  # each kind built from its section
    for i, placement in enumerate(placements):
        for key, values in placement.distances().items():
            for x in values:
                for s in sensors:
                    if x > s.return_model.max_range_m:
                        raise fail(src, f"placements[{i}].{key}", f"a distance within {s.name}'s max range {s.return_model.max_range_m} m, found {x}")
    sim = model.simulation
    seed, duration, k_people = model.seed, model.duration_s, model.people_per_scene
    shards: list[ShardSpec] = []
    sizes = (len(sensors), len(scenes), len(raw["motions"]), len(betas), len(placements), model.repeats)
    n_shards = int(np.prod(sizes, dtype=np.float64))
    check_memory(src, None, float(n_shards) * k_people * SHARD_PLAN_BYTES,
                 f"a plan of {n_shards:,} shards (sensors x scenes x motions x bodies x placements x repeats)")
    combos = itertools.product(*map(range, sizes))
    refl = sim.reflectivity
    clothing = model.bodies.clothing_entries  # () = unclothed
    carried = model.bodies.carried
    carry = None if carried is None else (tuple(carried.items), float(carried.probability))
    for index, (si, ci, mi, bi, pi, ri) in enumerate(combos):
        # people depend on everything but the sensor: a config with several sensors scans the
        # same people doing the same motions with each (matched sets), and checks them once
        rng = np.random.default_rng([seed, ci, mi, bi, pi, ri, 0x5EED])
        people = []
        for k in range(k_people):
            m_i, b_i, p_i = (mi, bi, pi) if k == 0 else (int(rng.integers(len(raw["motions"]))),
                                                        int(rng.integers(len(betas))), int(rng.integers(len(placements))))
            try:
                placement = placements[p_i].resolved(scenes[ci], rng)
            except SimlidarError as e:
                raise SimlidarError(f"{src}: placements[{p_i}].{e}") from None
            people.append({"motion": raw["motions"][m_i], "body": b_i, "betas": betas[b_i], "placement": placement,
                           "reflectivity": float(np.round(rng.uniform(refl[0], refl[1]), 4)),
                           "motion_seed": int(rng.integers(2**31))})
            if clothing or carry:  # its own generator, seeded by the person's seed: the shard's draws are untouched
                outfit = draw_outfit(clothing, people[-1]["motion_seed"], carry)
                if outfit["reflectivity"]:
                    people[-1]["clothing"] = outfit
        motion_key = json.dumps(raw["motions"][mi], sort_keys=True)
        sname = f"{index:05d}_{sensors[si].name}_{scenes[ci].name}_{_slug(raw['motions'][mi])}_b{bi}_p{pi}_r{ri}"
        shards.append(ShardSpec(index=index, name=sname, sensor=sensors[si], scene=scenes[ci], people=tuple(people),
                                duration_s=duration, seed=seed, simulation=sim, body_model=raw["bodies"]["model"],
                                motion_key=motion_key, body_key=bi, platform=_platform_of(model.sensors[si]),
                                deskew=bool(raw["sensors"][si].get("deskew", False)), cameras=cameras[si]))  # fmt: skip
    _check_placements(shards, src)
    return shards


SHARD_PLAN_BYTES = 4096  # one person of one planned shard (ShardSpec: the person's motion, betas, placement, ...)


def _slug(m: dict) -> str:
    s = Path(m.get("file", m.get("name", "motion"))).stem
    return "".join(c if c.isalnum() or c in "-" else "-" for c in s)[:24]


def _check_placements(shards: list[ShardSpec], src: str) -> None:
    """Place every person's motion (cheap) and refuse any path through an obstacle."""
    seen: set[str] = set()
    for spec in shards:
        scene = spec.scene
        for k, person in enumerate(spec.people):
            key = json.dumps([scene.source, scene.sensor_mount, person["placement"].record(), person["motion"], person["motion_seed"]],
                             sort_keys=True)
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
