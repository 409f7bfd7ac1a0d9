"""Simulate one shard (one sequence) and write its HDF5 sequence file atomically; with cameras
(``ShardSpec.cameras``, docs/GENERATE.md "Cameras") render their images first, beside it."""

from __future__ import annotations

import hashlib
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
from simlidar.camera.io import write_frame
from simlidar.camera.model import world_from_camera
from simlidar.camera.render import CameraRenderer, PosedPerson
from simlidar.camera.sequence import FILES, image_folder
from simlidar.formats.sequence import SequenceWriter
from simlidar.formats.world import DESKEWED_FIELDS, deskew as deskew_points
from simlidar.generate.config import ShardSpec
from simlidar.parallel import limited, set_threads, threads
from simlidar.platform import PLATFORMS, make_platform
from simlidar.point_fields import RETURN_FIELDS
from simlidar.raycast import PEOPLE_CASTERS, PosedMeshCaster, posed_caster_for
from simlidar.sensor import sensor_to_yaml, world_from_sensor
from simlidar.sensor.waveform import reports_return_fields
from simlidar.simulate.people import Person, placed_motion, smpl_to_frame
from simlidar.simulate.plan import cast_plans, plan_people
from simlidar.simulate.simulator import Simulator


def shard_path(out_dir: str | Path, spec: ShardSpec) -> Path:
    return Path(out_dir) / "sequences" / f"{spec.name}.h5"


def sha256_file(path: str | Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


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


def _wearer(spec: ShardSpec) -> int | None:
    """0-based index of the person carrying the sensor (``Platform.wearer``), None if none."""
    return None if spec.platform is None else PLATFORMS[spec.platform.type].wearer(spec.platform)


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
        self.S = np.linalg.inv(self.sim.world_from_sensor)
        self.rng = np.random.default_rng([spec.seed, spec.index])
        self.instances = [p.instance() for p in self.people]
        wearer = _wearer(spec)
        if wearer is not None:  # the person carrying the sensor is not cast (docs/GENERATE.md)
            self.instances[wearer].cast = False
        self.caster, self.aside_ok = people_caster(spec, self.sim)
        self.batch = MOVING_BATCH if self.moving is not None else FRAME_BATCH
        self.firsts = range(0, spec.n_frames, self.batch)

    def plan(self, first: int) -> Planned:
        rate, sim = self.sensor.rate_hz, self.spec.simulation
        frames = range(first, min(first + self.batch, self.spec.n_frames))
        t0s = np.array([f / rate for f in frames])
        if self.moving is not None:  # each sweep its own scan (cast here, aside when prefetched)
            scans = [self.sim.scan(float(t)) for t in t0s]
            plans = plan_people(scans, self.instances, t0s, block_columns=sim.block_columns)
        else:
            scans = [self.sim.scan(float(t0s[0]))] * len(t0s)
            plans = plan_people(scans[0], self.instances, t0s, block_columns=sim.block_columns)
        # the labels' time of each person in each sweep: when its window's middle column fired
        times = np.array([[t0 + 0.5 / rate if p is None else p.time_s for p in plan] for t0, plan in zip(t0s, plans)])
        labels = [_labels(person, times[:, k], sim.store_vertices, self.S if self.moving is None else None, self.moving)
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

    def planned_and_cast(self, first: int) -> Planned:
        planned = self.plan(first)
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
            yield f, float(planned.t0s[i]), pts, _ordered(gt, sim.store_vertices)


def iter_frames(spec: ShardSpec, built=None):
    """Yield (frame index, sweep start time, SweepPoints, ground truth dict) for every frame."""
    src = ShardFrames(spec, built)
    if not (src.aside_ok and threads() > 1):
        for first in src.firsts:
            yield from src.simulate(src.planned_and_cast(first))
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
    firsts = src.firsts
    if src.spec.simulation.scope == "all":
        ahead = MOVING_AHEAD if src.moving is not None else 1
        pending = deque(_aside(src.planned_and_cast, first) for first in firsts[:ahead])
        for b in range(len(firsts)):
            planned = pending.popleft().result()
            if b + ahead < len(firsts):
                pending.append(_aside(src.planned_and_cast, firsts[b + ahead]))
            yield from src.simulate(planned)
        return
    planned = src.plan(firsts[0])
    pending = _aside(src.cast, planned)
    for b in range(len(firsts)):
        following = src.plan(firsts[b + 1]) if b + 1 < len(firsts) else None
        pending.result()
        if following is not None:
            pending = _aside(src.cast, following)
        yield from src.simulate(planned)
        planned = following


_ASIDE = ThreadPoolExecutor(2, thread_name_prefix="simlidar-aside")  # iter_frames' next batch, made ready aside
FRAME_BATCH = 16  # sweeps planned together (a batch's results do not depend on its size)
MOVING_BATCH = 4  # the same when each sweep has its own scan (its rays and hits: ~10-30 MB each)
MOVING_AHEAD = 2  # moving batches made ready aside at once (this thread's part of a moving sweep is light)
_GT_KEYS = ("pose", "trans", "pose_sensor", "trans_sensor", "joints_world", "joints_sensor", "num_points", "time_s")


def _labels(person, times: np.ndarray, store_vertices: bool, S: np.ndarray | None, moving) -> dict[str, np.ndarray]:
    """Ground truth of one person at ``times`` (N,) s: SMPL pose and translation in the world and in
    the sensor frame ``S`` (4,4, sensor from world; None: the moving platform's frame at each
    time), FK joints in both frames, and the posed vertices when stored."""
    pose, trans = person.state_at(times)
    out = {"pose": pose, "trans": trans, "time_s": times}
    if store_vertices:
        out["vertices"], joints = person.posed(times)
    else:
        joints = person.joints(times)
    if S is not None:
        out["pose_sensor"], out["trans_sensor"] = smpl_to_frame(pose, trans, person.pelvis_rest, S)
        out["joints_sensor"] = joints @ S[:3, :3].T + S[:3, 3]
    else:
        per = [np.linalg.inv(moving.platform.pose(float(t))) for t in times]
        ps = [smpl_to_frame(pose[i : i + 1], trans[i : i + 1], person.pelvis_rest, Si) for i, Si in enumerate(per)]
        out["pose_sensor"] = np.concatenate([p for p, _ in ps])
        out["trans_sensor"] = np.concatenate([t for _, t in ps])
        out["joints_sensor"] = np.stack([joints[i] @ Si[:3, :3].T + Si[:3, 3] for i, Si in enumerate(per)])
    out["joints_world"] = joints
    return out


def _ordered(gt: dict, store_vertices: bool) -> dict[str, np.ndarray]:
    """The ground-truth dict in the writer's key order (empty arrays for a scene without people)."""
    keys = _GT_KEYS + (("vertices",) if store_vertices else ())
    return {k: gt.get(k, np.zeros(0)) for k in keys}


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
            cameras = [_render_camera(spec, ci, built, Path(out_dir), final.stem, w, progress) for ci in range(len(spec.cameras))]
        sha = sha256_file(tmp)
    entry = {"name": spec.name, "file": f"sequences/{final.name}", "sha256": sha, "frames": frames, "points": points,
             "sensor": sensor.name, "scene": scene.name, "motion": spec.motion_key, "body": spec.body_key}
    if cameras:  # only then: manifests of configs without cameras are those of before
        entry["cameras"] = cameras
    return entry


def camera_times(fps: float, exposure_s: float, span_s: float) -> np.ndarray:
    """Mid-exposure times (s) of a camera's frames over a sequence of ``span_s`` (its sweeps' span):
    frame k's exposure starts at k / fps, for every k with k / fps < span_s."""
    n = max(1, int(np.ceil(span_s * fps - 1e-9)))
    return np.arange(n) / fps + 0.5 * exposure_s


def image_seed(seed: int, shard_index: int, camera_index: int, frame: int) -> int:
    """The render seed of one image: from (config seed, shard, camera, frame) alone, never the worker."""
    return int(np.random.SeedSequence([int(seed), int(shard_index), 0xCA3E4A, int(camera_index), int(frame)]).generate_state(1)[0])


def camera_digest(folder: str | Path, frames: int) -> str:
    """SHA-256 over every file of a camera's ``frames`` frames under ``folder`` (one line "relative
    path, its sha256" per file, in frame and kind order): what the manifest records per camera."""
    h = hashlib.sha256()
    for k in range(frames):
        for pattern in FILES.values():
            rel = pattern.format(k)
            h.update(f"{rel} {sha256_file(Path(folder) / rel)}\n".encode())
    return h.hexdigest()


CAMERA_POSE_BATCH = 16  # camera frames whose people are posed in one call


def _render_camera(spec: ShardSpec, ci: int, built, out_dir: Path, stem: str, writer: SequenceWriter, progress=None) -> dict:
    """Render camera ``ci`` of the shard over the sequence (docs/GENERATE.md, Cameras): frame k's
    exposure starts at k / fps; people (the surfaces the LiDAR casts) and the camera (from the
    LiDAR's pose) are posed at mid-exposure; the images go to ``cameras/<stem>/<name>/``
    (``write_frame``, atomic files) and the frames' times and poses to the sequence's
    ``cameras/<name>`` group. Returns the camera's manifest entry."""
    sensor, scene, people, sim = built
    setup = spec.cameras[ci]
    cam = setup.camera
    n_frames = spec.n_frames
    times = camera_times(cam.fps, cam.exposure_s, n_frames / sensor.rate_hz)
    sweeps = np.arange(n_frames) / sensor.rate_hz  # frames/time_s
    lidar_frame = np.clip(np.searchsorted(sweeps, times, side="right") - 1, 0, n_frames - 1)
    platform = sim.platform
    poses = (np.broadcast_to(sim.world_from_sensor, (len(times), 4, 4)) if platform is None
             else platform.world_from_sensor(times))
    cams = np.stack([world_from_camera(cam, W) for W in poses])
    wearer = _wearer(spec)  # the person carrying the sensor is not seen by its rig (as by the LiDAR)
    seen = [(k, people[k].instance()) for k in range(len(people)) if k != wearer]

    renderer = CameraRenderer(cam, scene.meshes)
    rel = image_folder(stem, cam.name)
    folder = out_dir / rel
    for first in range(0, len(times), CAMERA_POSE_BATCH):
        ts = times[first:first + CAMERA_POSE_BATCH]
        posed = [(inst.pose_fn(ts), inst.joints_fn(ts)) for _, inst in seen]
        for j, t in enumerate(ts):
            k = first + j
            persons = [PosedPerson(v[j], inst.faces, jo[j], instance_id=pk, vertex_parts=inst.vertex_parts,
                                   albedo=float(inst.reflectivity), face_albedo=inst.face_reflectivity)
                       for (pk, inst), (v, jo) in zip(seen, posed)]
            frame = renderer.render(cams[k], persons, spp=setup.spp, seed=image_seed(spec.seed, spec.index, ci, k))
            write_frame(folder, k, frame, time_s=float(t))
            if progress:
                progress(1)
    writer.write_camera(cam.name, times, lidar_frame, cams, {
        "camera": cam.record(), "folder": f"../{rel}", "files": FILES, "spp": setup.spp,
        "exposure_start": "time_s is the middle of frame k's exposure, which starts at k / fps (s since the sequence start)"})
    return {"name": cam.name, "folder": rel, "frames": len(times), "files": len(times) * len(FILES),
            "sha256": camera_digest(folder, len(times))}
