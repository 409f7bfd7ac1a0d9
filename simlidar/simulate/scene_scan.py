"""The scene scan: the static scene's hits for every ray of a sweep, sensor pattern to world.

For a sensor on a static mount whose pattern repeats, the static scene is cast once per
(sensor, mount) and reused for every frame (``cast_static``: the fast path). For a moving
platform (``simlidar.platform``), or a pattern that continues from frame to frame (the Risley
rosette), every ray is posed at its own firing time and the scene is cast once per sweep
(``prepare_moving`` builds the caster once, ``cast_moving(t0)`` casts one sweep). Either way the
result is a ``SceneScan``: per-ray tables in the world frame (hits, labels, return intensity),
plus the beam footprint's other sub-ray grids (``SceneScan.subrays``).
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
from collections import OrderedDict
from dataclasses import dataclass, field

import numpy as np

from simlidar.raycast import Hits, make_raycaster
from simlidar.scene import Scene
from simlidar.sensor import Sensor, world_from_sensor
from simlidar.sensor.beams import BeamShape
from simlidar.sensor.model import Firing
from simlidar.sensor.patterns import make_pattern
from simlidar.sensor.rays import RotatingGrid, rotating_grid
from simlidar.sensor.returns import return_intensity, weak_drop_probability


@dataclass
class SceneScan:
    """Static-scene hits for every ray of a sweep (cached across frames), world frame."""

    sensor: Sensor
    world_from_sensor: np.ndarray
    origins_w: np.ndarray
    dirs_w: np.ndarray
    rays: object
    hits: Hits
    reflectivity: np.ndarray          # (num_geoms,)
    semantic: np.ndarray              # (num_geoms,) uint8
    num_static: int = 0
    ray_label: np.ndarray | None = None  # (N,) uint8 semantic class of each ray's static hit
    ray_intensity: np.ndarray | None = None  # (N,) float64 return intensity of each ray's static hit (0 on a miss)
    ray_pweak: np.ndarray | None = None      # (N,) float64 its weak-drop probability (sensor.returns)
    column_time: np.ndarray | None = None  # (C,) firing time of laser 0 of each column, s
    time_s32: np.ndarray | None = None     # (N,) float32 firing time of each ray within the sweep, s
    origins_s32: np.ndarray | None = None  # (N,3) float32 beam origins, sensor frame
    dirs_s32: np.ndarray | None = None     # (N,3) float32 beam directions, sensor frame
    platform: object | None = None  # a moving simlidar.platform.Platform (None: the sensor stands on world_from_sensor)
    t0: float = 0.0                 # moving: the sweep's start time these world rays were posed for, s
    angular_grid: bool = True       # the rays are the rotating (column, laser) grid (False: any other pattern)
    subrays: list[SceneScan] = field(default_factory=list)  # the beam footprint's other sub-ray grids (sub-ray 1..N-1)

    @property
    def moving(self) -> bool:
        """True when every ray was posed by a moving platform at its own firing time (``cast_moving``)."""
        return self.platform is not None

    @functools.cached_property
    def grid(self) -> RotatingGrid:
        """The rotating ray grid the angular people casters invert (``rotating_grid`` of the sensor)."""
        return rotating_grid(self.sensor)

    @functools.cached_property
    def beam(self) -> BeamShape | None:
        """The Gaussian beam the people casters measure (the beam model's ``people_beam``), else None."""
        return self.sensor.beam.people_beam()


def cast_static(sensor: Sensor, scene: Scene, mount=None, backend: str = "default", frame_index: int = 0) -> SceneScan:
    """Cast every ray of one sweep of the sensor's scan pattern (``simlidar.sensor.patterns``) at
    frame ``frame_index`` (a non-repeating pattern's frames differ) against the static scene,
    once. ``mount`` overrides the scene's (x, y, z, roll, pitch, yaw in metres/radians).

    The scan is kept for the next shards of the same sensor, scene, mount and backend in this
    process (``_STATIC_SCANS``: a dataset's shards share them; a scan is never written)."""
    key = _scan_key(sensor, scene, mount, backend, frame_index)
    if key in _STATIC_SCANS:
        _STATIC_SCANS.move_to_end(key)
        return _STATIC_SCANS[key]
    scan = _cast_static(sensor, scene, mount, backend, frame_index)
    _STATIC_SCANS[key] = scan
    while len(_STATIC_SCANS) > STATIC_SCANS_KEPT:
        _STATIC_SCANS.popitem(last=False)
    return scan


_FIRING = {f.name for f in dataclasses.fields(Firing)}
STATIC_SCANS_KEPT = 4  # a scan of a 128 x 2048 sensor holds ~30 MB
_STATIC_SCANS: OrderedDict[str, SceneScan] = OrderedDict()


def _scan_key(sensor: Sensor, scene: Scene, mount, backend: str, frame_index: int) -> str:
    """What a static scan depends on: every field of the sensor, the scene's meshes (geometry,
    reflectivity, class), the mount, the backend and the frame, as one digest."""
    h = hashlib.sha256()
    for f in (*dataclasses.fields(sensor), *dataclasses.fields(sensor.pattern)):  # the pattern's arrays as bytes too
        v = getattr(sensor.pattern if f.name in _FIRING else sensor, f.name)
        h.update(v.tobytes() if isinstance(v, np.ndarray) else repr(v).encode())
    h.update(repr((scene.name, tuple(scene.sensor_mount), None if mount is None else tuple(map(float, mount)), backend,
                   int(frame_index))).encode())  # fmt: skip
    _hash_meshes(h, scene)
    return h.hexdigest()


def _hash_meshes(h, scene: Scene) -> None:
    for m in scene.meshes:
        h.update(repr((m.name, m.semantic, m.semantic_id, float(m.reflectivity))).encode())
        h.update(np.ascontiguousarray(m.vertices).tobytes())
        h.update(np.ascontiguousarray(m.faces).tobytes())


def scene_caster(scene: Scene, backend: str):
    """The static scene's caster (its meshes in ``backend``), kept for the next shards of the same
    scene and backend in this process (``_SCENE_CASTERS``, keyed like the static scans by the
    meshes' digest): a worker's moving shards share one build. A caster is only cast through
    (its meshes are never changed), from any thread."""
    h = hashlib.sha256(repr((scene.name, backend)).encode())
    _hash_meshes(h, scene)
    key = h.hexdigest()
    if key in _SCENE_CASTERS:
        _SCENE_CASTERS.move_to_end(key)
        return _SCENE_CASTERS[key]
    caster = _scene_caster(scene, backend)
    _SCENE_CASTERS[key] = caster
    while len(_SCENE_CASTERS) > SCENE_CASTERS_KEPT:
        _SCENE_CASTERS.popitem(last=False)
    return caster


SCENE_CASTERS_KEPT = 4  # a scene's caster holds its BVH (a few MB for the shipped scenes)
_SCENE_CASTERS: OrderedDict[str, object] = OrderedDict()


def _cast_static(sensor: Sensor, scene: Scene, mount, backend: str, frame_index: int) -> SceneScan:
    T = world_from_sensor(mount if mount is not None else scene.sensor_mount)
    pattern = make_pattern(sensor, frame_index)
    rays = pattern.frame_rays()
    R, p = T[:3, :3], T[:3, 3]
    origins_w = rays.origins @ R.T + p
    dirs_w = rays.directions @ R.T
    caster = _scene_caster(scene, backend)
    hits = caster.cast(origins_w, dirs_w, t_max=sensor.return_model.max_range_m * 1.5)
    subrays = [cast_static(s, scene, mount, backend) for s in sensor.beam.scene_grids(sensor)]  # the beam model's other grids (sub-rays)
    if pattern.angular_grid:
        return _static_scan(sensor, scene, T, origins_w, dirs_w, rays, hits, subrays=subrays)
    return _static_scan(sensor, scene, T, origins_w, dirs_w, rays, hits, angular_grid=False)


def _scene_caster(scene: Scene, backend: str):
    caster = make_raycaster(backend)
    for m in scene.meshes:
        caster.add_mesh(m.name, m.vertices, m.faces)
    return caster


def _sensor_frame_tables(sensor: Sensor, rays) -> tuple[np.ndarray, ...]:
    """(column_time, time_s32, origins_s32, dirs_s32) of a frame's rays: a scan's sensor-frame tables."""
    return (rays.time_s.reshape(-1, sensor.num_beams)[:, 0].copy(), rays.time_s.astype(np.float32),
            rays.origins.astype(np.float32), rays.directions.astype(np.float32))


def _static_scan(sensor: Sensor, scene: Scene, T: np.ndarray, origins_w: np.ndarray, dirs_w: np.ndarray, rays,
                 hits: Hits, frame_tables: tuple | None = None, **extra) -> SceneScan:
    """The per-ray tables of a static-scene cast (world rays ``origins_w``/``dirs_w``);
    ``frame_tables``: the rays' ``_sensor_frame_tables`` made beforehand (a moving scene's
    repeating pattern: the same every sweep, shared read-only by its scans)."""
    refl = np.array([m.reflectivity for m in scene.meshes], dtype=np.float32)
    sem = np.array([m.semantic_id for m in scene.meshes], dtype=np.uint8)
    hit = hits.geom_id >= 0
    g = np.clip(hits.geom_id, 0, len(scene.meshes) - 1)
    # a static hit's return intensity (|cos incidence|, reflectivity as float32), the same every sweep
    ray_cos = np.abs(np.einsum("ij,ij->i", hits.normal, dirs_w.astype(np.float32))).astype(np.float32)
    intensity = return_intensity(sensor, hits.t, ray_cos, np.where(hit, refl[g], 0).astype(np.float32))
    column_time, time_s32, origins_s32, dirs_s32 = frame_tables or _sensor_frame_tables(sensor, rays)
    return SceneScan(sensor, T, origins_w, dirs_w, rays, hits, refl, sem, len(scene.meshes),
                     ray_label=np.where(hit, sem[g], 0).astype(np.uint8),
                     ray_intensity=intensity, ray_pweak=weak_drop_probability(sensor, intensity),
                     column_time=column_time, time_s32=time_s32, origins_s32=origins_s32, dirs_s32=dirs_s32, **extra)


@dataclass
class MovingScene:
    """The static scene seen from a moving sensor (or through a non-repeating pattern): the caster
    is built once, each sweep's rays are posed through the platform and cast (``cast_moving``)."""

    sensor: Sensor
    scene: Scene
    platform: object  # simlidar.platform.Platform
    pattern: object   # the sensor's scan pattern at frame 0 (simlidar.sensor.patterns)
    rays: object      # its frame rays (simlidar.sensor.SweepRays), sensor frame
    caster: object
    angular_grid: bool = True
    subrays: list[MovingScene] = field(default_factory=list)  # the beam footprint's other sub-ray grids
    instants_s: np.ndarray | None = None  # (F,) the frame's distinct firing instants, s (a repeating pattern; else None)
    firing: np.ndarray | None = None      # (N,) the instant each ray fires at (its firing block): rays.time_s = instants_s[firing]
    frame_tables: tuple | None = None     # a repeating pattern's sensor-frame tables (``_sensor_frame_tables``), made once

    @property
    def world_from_sensor(self) -> np.ndarray:
        """(4,4) the sensor's pose at t = 0."""
        return self.platform.pose(0.0)


def prepare_moving(sensor: Sensor, scene: Scene, platform, backend: str = "default", caster=None) -> MovingScene:
    """Build the static scene's caster once for a sensor carried by ``platform`` (a moving one, or
    the static mount of a sensor whose pattern does not repeat); a beam footprint's sub-ray grids
    share it (``caster``: one already built for this scene)."""
    pattern = make_pattern(sensor)
    caster = caster if caster is not None else scene_caster(scene, backend)
    rays = pattern.frame_rays()
    instants, firing = np.unique(rays.time_s, return_inverse=True) if pattern.repeats else (None, None)
    return MovingScene(sensor, scene, platform, pattern, rays, caster, angular_grid=pattern.angular_grid,
                       subrays=[prepare_moving(s, scene, platform, backend, caster) for s in sensor.beam.scene_grids(sensor)],
                       instants_s=instants, firing=None if firing is None else firing.reshape(-1),
                       frame_tables=_sensor_frame_tables(sensor, rays) if pattern.repeats else None)


def cast_moving(moving: MovingScene, t0: float) -> SceneScan:
    """Cast the sweep starting at absolute time ``t0`` (s): every ray posed in the world at its own
    firing time t0 + time_s (one platform pose per firing instant, ``platform.rays_at_firings``:
    the rays a sensor fires together share it), then cast against the static scene. The scan's
    ``world_from_sensor`` is the pose at mid-sweep (it centres the people's angular windows;
    points stay in the sensor frame of their own firing instant)."""
    sensor, rays, platform = moving.sensor, moving.rays, moving.platform
    if not moving.pattern.repeats:  # this sweep's own rays: the pattern continues from frame to frame
        rays = make_pattern(sensor, int(round(t0 * sensor.rate_hz))).frame_rays()
        origins_w, dirs_w = platform.rays_in_world(t0 + rays.time_s, rays.origins, rays.directions)
    else:
        origins_w, dirs_w = platform.rays_at_firings(t0 + moving.instants_s, moving.firing, rays.origins, rays.directions)
    hits = moving.caster.cast(origins_w, dirs_w, t_max=sensor.return_model.max_range_m * 1.5)
    mid = platform.pose(t0 + 0.5 * sensor.sweep_period_s)
    return _static_scan(sensor, moving.scene, mid, origins_w, dirs_w, rays, hits, moving.frame_tables, platform=platform, t0=float(t0),
                        angular_grid=moving.angular_grid, subrays=[cast_moving(m, t0) for m in moving.subrays])
