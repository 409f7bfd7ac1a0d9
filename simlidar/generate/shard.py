"""Simulate one shard (one sequence) and write its HDF5 sequence file atomically; with cameras
(``ShardSpec.cameras``, docs/GENERATE.md "Cameras") render their images first, beside it."""

from __future__ import annotations

from collections import deque
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
import torch

from simlidar import __version__
from simlidar.atomic import atomic_path
from simlidar.body import load_body
from simlidar.body.clothing import dress
from simlidar.formats.sequence import SequenceWriter
from simlidar.formats.world import DESKEWED_FIELDS, deskew as deskew_points
from simlidar.generate.cameras import render_camera
from simlidar.generate.config import ShardSpec
from simlidar.generate.digest import sha256_file
from simlidar.generate.labels import in_writer_order, person_labels
from simlidar.parallel import limited, set_threads, threads
from simlidar.platform import PLATFORMS, make_platform
from simlidar.point_fields import RETURN_FIELDS
from simlidar.raycast import PEOPLE_CASTERS, PosedMeshCaster, posed_caster_for
from simlidar.sensor import sensor_to_yaml, world_from_sensor
from simlidar.sensor.waveform import reports_return_fields
from simlidar.simulate.people import Person, placed_motion
from simlidar.simulate.plan import cast_plans, plan_people
from simlidar.simulate.simulator import Simulator


def shard_path(out_dir: str | Path, spec: ShardSpec) -> Path:
    return Path(out_dir) / "sequences" / f"{spec.name}.h5"


def build_shard(spec: ShardSpec):
    """The spec's resolved (sensor, scene, people, ``Simulator``), ready to simulate: the
    simulator holds the static scene cast once for the whole sequence (the fast path), or, with
    a moving platform or a pattern that does not repeat, the scene's caster for each sweep."""
    sensor, scene = spec.sensor, spec.scene
    if not spec.simulation.noise:
        sensor = sensor.noiseless()
    body = load_body(spec.body_model)
    people = [Person(body, placed_motion(p, scene, spec.duration_s), np.asarray(p["betas"]), p["reflectivity"],
                     clothing=dress(body, np.asarray(p["betas"]), p["clothing"]) if "clothing" in p else None)
              for p in spec.people]
    return sensor, scene, people, Simulator(sensor, scene, shard_platform(spec, people), backend=spec.simulation.backend)


def shard_platform(spec: ShardSpec, people: list):
    """The shard's moving ``simlidar.platform.Platform``, or None for a sensor on the scene's mount;
    ``people`` (``Person``) carry an attached sensor, whose path is sampled over every sweep."""
    if spec.platform is None or not PLATFORMS[spec.platform.type].moves:
        return None
    return make_platform(spec.platform, world_from_sensor(spec.scene.sensor_mount), people,
                         span_s=(0.0, spec.n_frames / spec.sensor.rate_hz))


def people_caster(spec: ShardSpec, sim) -> tuple[PosedMeshCaster | type[PosedMeshCaster], bool]:
    """The shard's people caster, chosen once from ``simulation.people_caster`` by the registry
    (``PEOPLE_CASTERS.choose``): for a static scan of one grid, its caster; otherwise a caster that
    serves every scan, or the kind itself, built for each sweep's scan and sub-ray grid
    (``posed_caster_for``). Returns (caster, whether the next batch may be made ready aside: the
    batch is cast in the planning step by compiled kernels on CPU threads)."""
    kind = PEOPLE_CASTERS.choose(spec.simulation.people_caster, sim.scene_scan)
    if sim.moving is None and not sim.static.subrays:
        caster = posed_caster_for(sim.static, kind)
        return caster, caster.threaded and caster.batched
    caster = kind if kind.per_scan else posed_caster_for(sim.scene_scan, kind)
    return caster, sim.moving is not None and kind.threaded


@dataclass
class Planned:
    """One batch of sweeps, planned: frame indices, start times (s), each sweep's scene scan (one
    shared by all for a static scan), the people's plans per sweep and their labels per person."""

    frames: range
    t0s: np.ndarray
    scans: list
    plans: list
    labels: list


class ShardFrames:
    """The frames of one shard in three steps per batch — ``plan`` (the scene scan of a moving
    sweep, the people's windows and key poses, the labels), ``cast`` (the batch's people in one
    call, when the caster batches) and ``simulate`` (each sweep's returns, in frame order: the
    random draws follow the frames) — batched by ``batch`` sweeps (``FRAME_BATCH`` for a static
    scan; ``MOVING_BATCH`` when every sweep has its scan of its own)."""

    def __init__(self, spec: ShardSpec, built=None):
        self.spec = spec
        self.sensor, _, self.people, self.sim = built or build_shard(spec)
        self.moving = self.sim.moving
        self.sensor_from_world = np.linalg.inv(self.sim.world_from_sensor)
        self.rng = np.random.default_rng([spec.seed, spec.index])
        self.instances = [p.instance() for p in self.people]
        wearer = spec.wearer
        if wearer is not None:  # the person carrying the sensor is not cast (docs/GENERATE.md)
            self.instances[wearer].cast = False
        self.caster, self.aside_ok = people_caster(spec, self.sim)
        self.batch = MOVING_BATCH if self.moving is not None else FRAME_BATCH
        self.batches = frame_batches(spec.n_frames, self.batch)

    def plan(self, frames: range) -> Planned:
        rate, sim = self.sensor.rate_hz, self.spec.simulation
        t0s = np.array([f / rate for f in frames])
        if self.moving is not None:  # each sweep its own scan (cast here, aside when prefetched)
            scans = [self.sim.scan(float(t)) for t in t0s]
            plans = plan_people(scans, self.instances, t0s, block_columns=sim.block_columns)
        else:
            scans = [self.sim.scan(float(t0s[0]))] * len(t0s)
            plans = plan_people(scans[0], self.instances, t0s, block_columns=sim.block_columns)
        # the labels' time of each person in each sweep: when its window's middle column fired
        times = np.array([[t0 + 0.5 / rate if p is None else p.time_s for p in plan] for t0, plan in zip(t0s, plans)])
        labels = [person_labels(person, times[:, k], sim.store_vertices, self.sensor_from_world if self.moving is None else None, self.moving)
                  for k, person in enumerate(self.people)]  # fmt: skip
        return Planned(frames, t0s, scans, plans, labels)

    def cast(self, planned: Planned) -> None:
        if self.moving is None:  # one static scan
            if self.caster.batched:
                cast_plans(planned.scans[0], self.instances, planned.plans, self.caster)
            return
        if self.aside_ok or self.caster.batched:  # each sweep through its scan's caster
            for scan, plans in zip(planned.scans, planned.plans):
                cast_plans(scan, self.instances, [plans], posed_caster_for(scan, self.caster))

    def planned_and_cast(self, frames: range) -> Planned:
        planned = self.plan(frames)
        self.cast(planned)
        return planned

    def simulate(self, planned: Planned):
        sim = self.spec.simulation
        for i, f in enumerate(planned.frames):
            pts = self.sim.sweep(self.instances, float(planned.t0s[i]), self.rng, scan=planned.scans[i], block_columns=sim.block_columns,
                                 scope=sim.scope, plans=planned.plans[i], body_caster=self.caster)  # fmt: skip
            labels = planned.labels
            gt = {key: np.asarray([lab[key][i] for lab in labels]) for key in labels[0]} if labels else {}
            gt["num_points"] = np.asarray([int(np.count_nonzero(pts["instance"] == k + 1)) for k in range(len(self.people))])
            yield f, float(planned.t0s[i]), pts, in_writer_order(gt, sim.store_vertices)


def iter_frames(spec: ShardSpec, built=None):
    """Yield (frame index, sweep start time, SweepPoints, ground truth dict) for every frame."""
    src = ShardFrames(spec, built)
    if not (src.aside_ok and threads() > 1):
        for frames in src.batches:
            yield from src.simulate(src.planned_and_cast(frames))
        return
    yield from _with_prefetch(src)


def _aside(job, arg):
    """``job(arg)`` on the aside thread, its kernels on that thread alone: with this thread, two
    busy threads."""
    def one_thread():
        with limited(1):
            return job(arg)

    return _ASIDE.submit(one_thread)


def _with_prefetch(src: ShardFrames):
    """The compiled angular caster and several threads: the next batch is made ready on a thread
    of its own while this one's sweeps are simulated (the draws stay in this thread, in frame
    order). Whole sweeps (heavy here): the next batch is planned and cast aside; people only
    (light here): it is planned here and cast aside, the compiled kernels needing no GIL.
    Measured on 2 cores (docs/GENERATE.md)."""
    batches = frame_batches(src.spec.n_frames, src.batch, FIRST_BATCH)  # small first: the aside thread starts soon
    if src.spec.simulation.scope == "all":
        ahead = MOVING_AHEAD if src.moving is not None else 1
        pending = deque(_aside(src.planned_and_cast, frames) for frames in batches[:ahead])
        for b in range(len(batches)):
            planned = pending.popleft().result()
            if b + ahead < len(batches):
                pending.append(_aside(src.planned_and_cast, batches[b + ahead]))
            yield from src.simulate(planned)
        return
    planned = src.plan(batches[0])
    pending = _aside(src.cast, planned)
    for b in range(len(batches)):
        following = src.plan(batches[b + 1]) if b + 1 < len(batches) else None
        pending.result()
        if following is not None:
            pending = _aside(src.cast, following)
        yield from src.simulate(planned)
        planned = following


_ASIDE = ThreadPoolExecutor(2, thread_name_prefix="simlidar-aside")  # iter_frames' next batch, made ready aside
FRAME_BATCH = 16  # sweeps planned together (a batch's results do not depend on its size)
MOVING_BATCH = 4  # the same when each sweep has its own scan (its rays and hits: ~10-30 MB each)
MOVING_AHEAD = 2  # moving batches made ready aside at once (this thread's part of a moving sweep is light)
FIRST_BATCH = 4  # the first batch's sweeps with an aside thread: the batches double from it (its pipeline fills soon)


def frame_batches(n_frames: int, size: int, first_size: int | None = None) -> list[range]:
    """The shard's frames in consecutive batches of ``size`` sweeps, or from ``first_size``
    doubling up to ``size`` (a batch's results never depend on its size: a small first batch only
    gives an aside thread work sooner, and costs a batch's calls more on one thread)."""
    out, first, k = [], 0, min(size if first_size is None else first_size, size)
    while first < n_frames:
        out.append(range(first, min(first + k, n_frames)))
        first, k = first + k, min(2 * k, size)
    return out



def run_shard(spec: ShardSpec, out_dir: str | Path, config_json: str = "{}",
              progress: Callable[[int], None] | None = None, threads: int | None = None) -> dict:
    """Simulate ``spec`` into ``out_dir/sequences/<name>.h5`` (atomic); return its manifest entry.
    ``threads``: the compiled kernels' threads (``simlidar.parallel.set_threads``; None: every
    core; the engine's parallel workers use 1). The bytes never depend on it."""
    # one intra-op thread: float reductions then never depend on the machine or the worker count
    torch_threads = torch.get_num_threads()
    torch.set_num_threads(1)
    set_threads(threads)
    try:
        return _run_shard(spec, out_dir, config_json, progress)
    finally:
        torch.set_num_threads(torch_threads)
        set_threads(None)


def _run_shard(spec: ShardSpec, out_dir: str | Path, config_json: str, progress) -> dict:
    built = build_shard(spec)
    sensor, scene, people, sim = built
    final = shard_path(out_dir, spec)
    attrs = {
        "config": config_json, "shard": spec.name, "shard_index": spec.index, "seed": spec.seed,
        "sensor": sensor_to_yaml(sensor), "sensor_name": sensor.name, "scene": scene.name,
        "scene_source": Path(scene.source).name, "body_model": spec.body_model,
        "motions": [p.motion.source or p.motion.name for p in people],
        "people": spec.people_records(), "software": f"simlidar {__version__}",
        "frame_convention": "points in the sensor frame (x forward, y left, z up), metres",
        "block_columns": spec.simulation.block_columns,
    }
    platform = sim.platform
    samples = None
    if platform is not None:  # what a reader needs to pose every point at its own firing time
        attrs["platform"] = platform.record()
        samples = attrs["platform"].pop("samples", None)  # a path's samples: dataset platform/samples
    store = spec.simulation.store
    n_vert = people[0].body.num_vertices if spec.simulation.store_vertices else 0
    frames = points = 0
    period = sensor.sweep_period_s
    with atomic_path(final) as tmp:
        betas = np.stack([p.betas for p in people])
        deskew = spec.deskew and platform is not None
        extra = dict(RETURN_FIELDS) if reports_return_fields(sensor) else {}  # a footprint or two returns per pulse
        if deskew:
            extra.update(DESKEWED_FIELDS)
        with SequenceWriter(tmp, len(people), betas, attrs, store_vertices=n_vert, moving=platform is not None,
                            platform_samples=samples, extra_point_fields=extra or None) as w:
            for f, t0, pts, gt in iter_frames(spec, built):
                fields = pts.fields
                if store == "people":
                    keep = fields["instance"] > 0
                    fields = {k: v[keep] for k, v in fields.items()}
                if platform is None:
                    w.append(fields, t0, sim.world_from_sensor, gt)
                else:  # the sensor's pose at the sweep's start and end
                    if deskew:  # every point in the sensor frame at the sweep's start
                        xyz = np.stack([fields["x"], fields["y"], fields["z"]], axis=1).astype(np.float64)
                        d = deskew_points(xyz, t0 + fields["time"].astype(np.float64), platform, t0).astype(np.float32)
                        fields = {**fields, "x_deskewed": d[:, 0], "y_deskewed": d[:, 1], "z_deskewed": d[:, 2]}
                    ends = platform.world_from_sensor(np.array([t0, t0 + period]))
                    w.append(fields, t0, ends[0], gt, world_from_sensor_end=ends[1])
                frames += 1
                points += len(fields["x"])
                if progress:
                    progress(1)
            # the images before the sequence gets its final name: a complete sequence implies its images
            cameras = [render_camera(spec, ci, built, Path(out_dir), final.stem, w, progress) for ci in range(len(spec.cameras))]
        sha = sha256_file(tmp)
    entry = {"name": spec.name, "file": f"sequences/{final.name}", "sha256": sha, "frames": frames, "points": points,
             "sensor": sensor.name, "scene": scene.name, "motion": spec.motion_key, "body": spec.body_key}
    if cameras:  # only then: a config without cameras has no "cameras" in its manifest
        entry["cameras"] = cameras
    return entry


