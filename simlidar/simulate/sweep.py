"""One LiDAR sweep of a static scene plus moving bodies: cast, returns, labels.

The scan pattern (``simlidar.sensor.pattern``) gives the sweep's rays in the sensor frame. For a
sensor on a static mount the static scene is cast once per (sensor, mount) and cached
(``cast_static``: the fast path); for a moving platform (``simlidar.platform``) every ray is
posed at its own firing time and the scene is cast once per sweep (``prepare_moving`` +
``cast_moving``). Bodies are cast per frame only inside their angular window, posed per block of
columns at the time those columns fire (rolling shutter). Hits become returns through the return
model (``simlidar.sensor.waveform.pulse_returns``). Points come out in the sensor frame (x forward,
y left, z up) of their own firing instant, metres.

A sensor with a beam footprint (``sensor.subrays`` > 1, ``simlidar.sensor.footprint``) fires N
sub-rays per pulse: sub-ray j is the same ray grid from a shifted beam table, so the static scene
is cast once per sub-ray grid (``StaticScan.subrays``, cached with the scan) and people are cast
per grid through the same posed-mesh casters (``SubrayCaster``); the waveform of each pulse's
sub-ray hits gives its returns.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from numba import njit

from simlidar.formats.point_fields import POINT_FIELDS, RETURN_FIELDS
from simlidar.raycast import Hits, PosedMesh, PosedMeshCaster, RaySets, make_raycaster
from simlidar.raycast.scratch import copied
from simlidar.scene import PERSON_CLASS, Scene
from simlidar.sensor import Sensor, world_from_sensor
from simlidar.sensor.footprint import reach_rad, subray_sensors
from simlidar.sensor.pattern import RotatingPattern, make_pattern
from simlidar.sensor.returns import return_intensity, weak_drop_probability
from simlidar.sensor.waveform import pulse_returns, reports_return_fields, slots_per_pulse
from simlidar.simulate.subrays import SubrayCaster


@dataclass
class SweepPoints:
    """The returns of one sweep, sensor frame. ``time`` is seconds since the sweep's start.

    ``label`` is the semantic class (``simlidar.scene.SEMANTIC_CLASSES``), ``instance`` 0 for the
    background and 1..K for people, ``body_vertex`` the body vertex nearest the hit point (searched
    over the hit triangle's vertex ring; -1 off bodies), ``body_part`` that vertex's dominant SMPL
    skin weight (joint 0..23; -1 off bodies), ``geom_id`` the mesh id (scene meshes first, then
    people). A sensor with a beam footprint or a dual mode adds ``return_index`` and ``mixed``
    (``simlidar.formats.point_fields.RETURN_FIELDS``).
    """

    fields: dict[str, np.ndarray]
    person_time_s: np.ndarray = field(default_factory=lambda: np.zeros(0))  # (K,) absolute time each person was scanned

    def __len__(self) -> int:
        return len(self.fields["x"])

    @property
    def xyz(self) -> np.ndarray:
        return np.stack([self.fields["x"], self.fields["y"], self.fields["z"]], axis=1)

    def __getitem__(self, key: str) -> np.ndarray:
        return self.fields[key]


@dataclass
class BodyInstance:
    """A person to cast. ``pose_fn(times_s) -> vertices (len(times),V,3)``, world metres, at
    absolute times; ``root_fn(times_s) -> (len(times),3)`` the root translation (cheap: no
    skinning, used to bound the motion within a sweep); ``faces`` (F,3); ``vertex_parts`` (V,)
    dominant SMPL joint per vertex. A clothed person (``simlidar.body.clothing``) adds
    ``face_reflectivity`` (F,) (else ``reflectivity`` everywhere) and ``vertex_body`` (V,), the
    body vertex each mesh vertex labels its hits with (else the vertex itself)."""

    pose_fn: Callable[[np.ndarray], np.ndarray]
    root_fn: Callable[[np.ndarray], np.ndarray]
    faces: np.ndarray
    vertex_parts: np.ndarray
    reflectivity: float = 0.5
    face_ring: np.ndarray | None = None  # (F,R) vertices near each triangle (-1 padded), see face_rings()
    joints_fn: Callable[[np.ndarray], np.ndarray] | None = None  # times -> (N,J,3) joints (forward kinematics only)
    reach_m: float = 0.0  # no vertex is farther than this from its nearest joint (bounds the mesh by its joints)
    cast: bool = True  # False: not seen by this sensor (the wearer of an attached sensor)
    face_reflectivity: np.ndarray | None = None  # (F,) float32 per-triangle reflectivity (clothing)
    vertex_body: np.ndarray | None = None        # (V,) int32 body vertex of each mesh vertex (clothing proxies)


def face_rings(faces: np.ndarray, n_vertices: int) -> np.ndarray:
    """(F,R) int32: for each triangle, the vertices of every triangle sharing a vertex with it
    (padded with -1). The body vertex nearest a hit point lies in this ring of the hit triangle."""
    from scipy import sparse

    nf = len(faces)
    inc = sparse.csr_matrix((np.ones(3 * nf, dtype=np.int32), (np.repeat(np.arange(nf), 3), faces.ravel())),
                            shape=(nf, n_vertices))
    ring = ((inc @ inc.T) @ inc).tocsr()
    ring.sort_indices()
    counts = np.diff(ring.indptr)
    out = np.full((nf, counts.max()), -1, dtype=np.int32)
    cols = np.arange(len(ring.indices)) - np.repeat(ring.indptr[:-1], counts)
    out[np.repeat(np.arange(nf), counts), cols] = ring.indices
    return out


@dataclass
class StaticScan:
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
    subrays: list[StaticScan] = field(default_factory=list)  # the beam footprint's other sub-ray grids (sub-ray 1..N-1)

    @property
    def moving(self) -> bool:
        """True when every ray was posed by a moving platform at its own firing time (``cast_moving``)."""
        return self.platform is not None


def cast_static(sensor: Sensor, scene: Scene, mount=None, backend: str = "default", frame_index: int = 0) -> StaticScan:
    """Cast every ray of one sweep of the sensor's scan pattern (``simlidar.sensor.pattern``) at
    frame ``frame_index`` (a non-repeating pattern's frames differ) against the static scene,
    once. ``mount`` overrides the scene's (x, y, z, roll, pitch, yaw in metres/radians)."""
    T = world_from_sensor(mount if mount is not None else scene.sensor_mount)
    pattern = make_pattern(sensor, frame_index)
    rays = pattern.frame_rays()
    R, p = T[:3, :3], T[:3, 3]
    origins_w = rays.origins @ R.T + p
    dirs_w = rays.directions @ R.T
    caster = _scene_caster(scene, backend)
    hits = caster.cast(origins_w, dirs_w, t_max=sensor.max_range_m * 1.5)
    subrays = [cast_static(s, scene, mount, backend) for s in _subray_sensors(sensor, pattern)]  # thin sub-ray grids
    if pattern.angular_grid:
        return _static_scan(sensor, scene, T, origins_w, dirs_w, rays, hits, subrays=subrays)
    return _static_scan(sensor, scene, T, origins_w, dirs_w, rays, hits, angular_grid=False)


def _subray_sensors(sensor: Sensor, pattern) -> list[Sensor]:
    """The thin-ray sensors of the footprint's sub-rays 1..N-1 (none for one sub-ray); a footprint
    needs the rotating pattern (its sub-rays are shifted beam tables)."""
    if sensor.subrays == 1:
        return []
    if not isinstance(pattern, RotatingPattern):
        from simlidar.errors import fail

        raise fail(f"sensor '{sensor.name}'", "beam.subrays", f"1 with the {getattr(pattern, 'kind', 'given')} pattern "
                   f"(a beam footprint needs the rotating pattern), found {sensor.subrays}")
    return subray_sensors(sensor)[1:]


def _scene_caster(scene: Scene, backend: str):
    caster = make_raycaster(backend)
    for m in scene.meshes:
        caster.add_mesh(m.name, m.vertices, m.faces)
    return caster


def _static_scan(sensor: Sensor, scene: Scene, T: np.ndarray, origins_w: np.ndarray, dirs_w: np.ndarray, rays,
                 hits: Hits, **extra) -> StaticScan:
    """The per-ray tables of a static-scene cast (world rays ``origins_w``/``dirs_w``)."""
    refl = np.array([m.reflectivity for m in scene.meshes], dtype=np.float32)
    sem = np.array([m.semantic_id for m in scene.meshes], dtype=np.uint8)
    hit = hits.geom_id >= 0
    g = np.clip(hits.geom_id, 0, len(scene.meshes) - 1)
    # a static hit's return intensity (|cos incidence|, reflectivity as float32), the same every sweep
    ray_cos = np.abs(np.einsum("ij,ij->i", hits.normal, dirs_w.astype(np.float32))).astype(np.float32)
    intensity = return_intensity(sensor, hits.t, ray_cos, np.where(hit, refl[g], 0).astype(np.float32))
    return StaticScan(sensor, T, origins_w, dirs_w, rays, hits, refl, sem, len(scene.meshes),
                      ray_label=np.where(hit, sem[g], 0).astype(np.uint8),
                      ray_intensity=intensity, ray_pweak=weak_drop_probability(sensor, intensity),
                      column_time=rays.time_s.reshape(-1, sensor.num_beams)[:, 0].copy(),
                      time_s32=rays.time_s.astype(np.float32),
                      origins_s32=rays.origins.astype(np.float32), dirs_s32=rays.directions.astype(np.float32), **extra)


@dataclass
class MovingScene:
    """The static scene seen from a moving sensor (or through a non-repeating pattern): the caster
    is built once, each sweep's rays are posed through the platform and cast (``cast_moving``)."""

    sensor: Sensor
    scene: Scene
    platform: object  # simlidar.platform.Platform
    pattern: object   # the sensor's scan pattern at frame 0 (simlidar.sensor.pattern)
    rays: object      # its frame rays (simlidar.sensor.SweepRays), sensor frame
    caster: object
    angular_grid: bool = True
    subrays: list[MovingScene] = field(default_factory=list)  # the beam footprint's other sub-ray grids

    @property
    def world_from_sensor(self) -> np.ndarray:
        """(4,4) the sensor's pose at t = 0."""
        return self.platform.pose(0.0)


def prepare_moving(sensor: Sensor, scene: Scene, platform, backend: str = "default") -> MovingScene:
    """Build the static scene's caster once for a sensor carried by ``platform`` (a moving one, or
    the static mount of a sensor whose pattern does not repeat)."""
    pattern = make_pattern(sensor)
    return MovingScene(sensor, scene, platform, pattern, pattern.frame_rays(), _scene_caster(scene, backend),
                       angular_grid=pattern.angular_grid,
                       subrays=[prepare_moving(s, scene, platform, backend) for s in _subray_sensors(sensor, pattern)])


def cast_moving(moving: MovingScene, t0: float) -> StaticScan:
    """Cast the sweep starting at absolute time ``t0`` (s): every ray posed in the world at its own
    firing time t0 + time_s (``platform.world_from_sensor``, one pose per ray), then cast against
    the static scene. The scan's ``world_from_sensor`` is the pose at mid-sweep (it centres the
    people's angular windows; points stay in the sensor frame of their own firing instant)."""
    from simlidar.platform import rotate_vectors, transform_points

    sensor, rays, platform = moving.sensor, moving.rays, moving.platform
    if not moving.pattern.repeats:  # this sweep's own rays: the pattern continues from frame to frame
        rays = make_pattern(sensor, int(round(t0 * sensor.rate_hz))).frame_rays()
    poses = platform.world_from_sensor(t0 + rays.time_s)
    origins_w = transform_points(poses, rays.origins)
    dirs_w = rotate_vectors(poses, rays.directions)
    hits = moving.caster.cast(origins_w, dirs_w, t_max=sensor.max_range_m * 1.5)
    mid = platform.pose(t0 + 0.5 * sensor.sweep_period_s)
    return _static_scan(sensor, moving.scene, mid, origins_w, dirs_w, rays, hits, platform=platform, t0=float(t0),
                        angular_grid=moving.angular_grid, subrays=[cast_moving(m, t0) for m in moving.subrays])


def _angular_window(static: StaticScan, verts_w: np.ndarray, margin_m: float, turn_rad: float = 0.0) -> np.ndarray:
    """Column indices whose rays can reach the body whose vertices (any frames) are ``verts_w``;
    ``turn_rad`` widens the window by how far a moving sensor turns within the sweep."""
    sensor = static.sensor
    T = static.world_from_sensor
    pts = (verts_w.reshape(-1, 3) - T[:3, 3]) @ T[:3, :3]  # sensor frame
    az = np.arctan2(pts[:, 1], pts[:, 0])
    dist = np.maximum(np.hypot(pts[:, 0], pts[:, 1]), 1e-3)
    pad = margin_m / dist.min() + np.abs(sensor.azimuth_offset_rad).max() + sensor.beam_origin_offset_m / dist.min()
    if turn_rad:
        pad = pad + turn_rad
    # azimuth of every column's encoder angle (beam 0 offset removed) — from the ray table
    L = sensor.num_beams
    col_az = static.rays.azimuth_rad.reshape(-1, L)[:, 0] - sensor.azimuth_offset_rad[0]
    centre = np.angle(np.mean(np.exp(1j * az)))
    half = np.max(np.abs(np.angle(np.exp(1j * (az - centre))))) + pad
    diff = np.abs(np.angle(np.exp(1j * (col_az - centre))))
    return np.nonzero(diff <= half + 2 * np.pi / sensor.columns)[0]


@dataclass
class PersonPlan:
    """One person's part of one sweep, planned before the cast: the columns of its angular window
    grouped in rolling-shutter blocks (``block_rays``: every laser of a block's columns), the key
    times (K,) absolute s and the key poses (K,V,3) world metres, each block's key interval and
    weight (``key_b``, ``alpha_b``), and ``time_s``: when the window's middle column fired.
    ``hits``: the person's hits when cast beforehand (``cast_plans``: a batched caster)."""

    cols: np.ndarray
    block_rays: RaySets
    key_times: np.ndarray
    key_verts: np.ndarray
    key_b: np.ndarray
    alpha_b: np.ndarray
    time_s: float
    hits: object | None = None  # simlidar.raycast.PosedHits

    def mesh(self, body: BodyInstance) -> PosedMesh:
        """The person's posed mesh for this sweep: each block's rays see its interpolated pose."""
        return PosedMesh(body.faces, self.key_verts, self.block_rays, self.key_b, self.alpha_b)


def cast_plans(static: StaticScan, bodies: list[BodyInstance], plans: list[list[PersonPlan | None]], caster) -> None:
    """Cast every planned person of every sweep in one ``caster.cast_batch`` call (a batched
    caster, ``simlidar.raycast.batched``), all seen by ``static``; the hits go to ``plan.hits``.
    A beam footprint's sub-ray grids are cast in ``simulate_sweep`` instead (nothing done here)."""
    if static.subrays:
        return
    todo = [(body, plan) for sweep in plans for body, plan in zip(bodies, sweep) if plan is not None]
    t_max = static.sensor.max_range_m * 1.5
    hits = caster.cast_batch([(plan.mesh(body), static.origins_w, static.dirs_w, t_max) for body, plan in todo])
    for (_, plan), h in zip(todo, hits):
        plan.hits = h


def plan_people(static: StaticScan, bodies: list[BodyInstance], t0s, block_columns: int = 1,
                margin_m: float = 0.3) -> list[list[PersonPlan | None]]:
    """Plan the people of the sweeps starting at ``t0s`` (absolute s), all seen by ``static``
    (one scan: a static platform's, or one moving sweep's): per sweep, per body, its
    ``PersonPlan`` or None (not cast, or outside the field of view).

    Every body function is called once for all the sweeps (its root at each sweep's start, middle
    and end; its joints at the middles; its key poses), so that planning a batch of sweeps costs
    hardly more than one; a sweep's plan does not depend on the batch it was planned in.
    """
    sensor = static.sensor
    L = sensor.num_beams
    period = 1.0 / sensor.rate_hz
    t0s = np.asarray(t0s, dtype=np.float64).reshape(-1)
    mids = t0s + 0.5 * period
    turn = reach_rad(sensor)  # the windows widen by how far sub-rays reach beside their beam (0: thin rays)
    if static.moving:  # the windows (centred on the mid-sweep pose) widen by the sensor's travel and turn
        if len(t0s) != 1:
            raise ValueError("a moving scan is planned one sweep at a time")
        travel, spin = static.platform.max_travel(t0s[0], t0s[0] + period)
        margin_m, turn = margin_m + travel, turn + spin
    col_time = static.column_time
    plans: list[list[PersonPlan | None]] = [[None] * len(bodies) for _ in t0s]
    for k, body in enumerate(bodies):
        if not body.cast:
            continue
        # window: the body at mid-sweep, padded by how far its root moves within the sweep
        roots = body.root_fn(np.stack([t0s, mids, t0s + period], axis=1).ravel()).reshape(len(t0s), 3, 3)
        drift = np.linalg.norm(roots - roots[:, 1:2], axis=2).max(axis=1)
        if body.joints_fn is not None:  # bound the mesh by its joints: no skinning needed
            bound, reach = body.joints_fn(mids), body.reach_m
        else:
            bound, reach = body.pose_fn(mids), 0.0
        pending = []
        for f in range(len(t0s)):
            cols = _angular_window(static, bound[f : f + 1], margin_m + float(drift[f]) + reach, turn)
            if len(cols) == 0:
                continue
            blocks, block_of, counts = np.unique(cols // block_columns, return_inverse=True, return_counts=True)
            cols_sorted = cols[np.argsort(block_of, kind="stable")]
            lo, hi = np.full(len(blocks), np.inf), np.full(len(blocks), -np.inf)
            np.minimum.at(lo, block_of, col_time[cols])
            np.maximum.at(hi, block_of, col_time[cols])
            t_blocks = t0s[f] + 0.5 * (lo + hi)  # each block's mid firing time
            keys = _key_times(t_blocks)
            key_b, alpha_b = _key_weights(keys, t_blocks)
            # block b's rays: every laser of its columns; its pose: interpolated between two key poses
            block_rays = RaySets((cols_sorted[:, None] * L + np.arange(L)).ravel(), np.concatenate([[0], np.cumsum(counts) * L]))
            pending.append((f, PersonPlan(cols, block_rays, keys, None, key_b, alpha_b,
                                          t0s[f] + _window_mid_time(col_time, cols, sensor.columns))))
        if pending:  # every key pose of every sweep in one call
            verts = body.pose_fn(np.concatenate([p.key_times for _, p in pending]))
            ends = np.cumsum([len(p.key_times) for _, p in pending])
            for (f, plan), a, b in zip(pending, ends - [len(p.key_times) for _, p in pending], ends):
                plan.key_verts = verts[a:b]
                plans[f][k] = plan
    return plans


def simulate_sweep(
    static: StaticScan,
    bodies: list[BodyInstance],
    t0: float,
    rng: np.random.Generator,
    block_columns: int = 1,
    margin_m: float = 0.3,
    body_caster: str | PosedMeshCaster = "angular",
    scope: str = "all",
    plans: list[PersonPlan | None] | None = None,
) -> SweepPoints:
    """Simulate one sweep starting at absolute time ``t0`` (s) with people ``bodies``.

    Rolling shutter: the rays of each block of ``block_columns`` columns inside a body's angular
    window see the body at the block's mid firing time (1 = every column its own time). The body
    is skinned at a few key times across the window (<= 4 ms apart) and interpolated linearly to
    each block's time; nearer hits replace static ones. People are cast through the posed-mesh
    caster ``simlidar.raycast.posed_caster_for(static, body_caster)``, one ``cast_posed`` call per
    person with every block's pose: ``body_caster`` "angular" (default: the compiled angular
    caster for a rotating pattern from a fixed pose, the BVH caster on
    ``simlidar.raycast.factory.POSED_BVH_BACKEND`` otherwise), "angular-numpy" (its numpy reference), a ray-casting backend name ("embree",
    "mitsuba", "default": the BVH reference path, one build per block) or a ``PosedMeshCaster``.
    ``margin_m`` pads the angular window. ``plans``: the people planned beforehand
    (``plan_people``, e.g. for a batch of sweeps); by default planned here.
    ``scope``: "all" returns the whole sweep; "people" only the columns of the people's angular
    windows (every return there, people and background; the rest of the sweep is skipped, which
    is what LiDARCap-style data needs, several times faster).
    A moving scan (``static.moving``, from ``cast_moving``) widens the people's windows by the
    sensor's travel and turn within the sweep.
    With a beam footprint (``static.subrays``) each person is cast over every sub-ray grid (one
    caster per grid, ``SubrayCaster``) and each pulse's sub-ray hits become its returns
    (``simlidar.sensor.waveform.pulse_returns``); points then also carry ``return_index`` and
    ``mixed`` (``simlidar.formats.point_fields.RETURN_FIELDS``).
    Returns the valid returns only (misses, out-of-range and dropped rays are removed).
    """
    if scope not in ("all", "people"):
        raise ValueError(f"scope must be 'all' or 'people', got {scope!r}")
    sensor, rays = static.sensor, static.rays
    scans = [static, *static.subrays]  # the footprint's sub-ray grids (one for thin rays)
    L = sensor.num_beams
    R = len(static.hits.t)
    if plans is None:
        plans = plan_people(static, bodies, [t0], block_columns, margin_m)[0]
    person_time = np.array([t0 + 0.5 / sensor.rate_hz if p is None else p.time_s for p in plans])
    if scope == "people":  # only the windows' rays: the rest of the sweep is never touched
        in_window = np.zeros(sensor.columns, dtype=bool)
        for p in plans:
            if p is not None:
                in_window[p.cols] = True
        sub = (np.flatnonzero(in_window)[:, None] * L + np.arange(L)).ravel()
    else:
        sub = None  # every ray
    n = R if sub is None else len(sub)
    # per-ray state of the rays in ``sub``, sub-ray s of ray sub[i] at s * n + i (static hits first;
    # people replace them where nearer); copies (this thread's reused ones for whole sweeps): the
    # cached scans are never written
    def gather(name: str, value) -> np.ndarray:  # value(scan) -> that scan's per-ray table; all grids, one array
        parts = [value(sc) if sub is None else value(sc)[sub] for sc in scans]
        return np.concatenate(parts) if len(parts) > 1 else copied(name, parts[0]) if sub is None else parts[0]

    t = gather("t", lambda sc: sc.hits.t).astype(np.float32, copy=False)
    geom, prim = gather("geom", lambda sc: sc.hits.geom_id), gather("prim", lambda sc: sc.hits.prim_id)
    label = gather("label", lambda sc: sc.ray_label)
    strength = gather("strength", lambda sc: sc.ray_intensity)  # the return intensity of each hit
    thin = len(scans) == 1 and slots_per_pulse(sensor) == 1  # then a hit's weak-drop probability is its return's
    p_weak = gather("p_weak", lambda sc: sc.ray_pweak) if thin else None
    instance = np.zeros(len(t), dtype=np.uint16)
    part = np.full(len(t), -1, dtype=np.int8)
    bvert = np.full(len(t), -1, dtype=np.int32)
    caster = SubrayCaster(scans, body_caster)  # posed_caster_for, the one place that chooses, per sub-ray grid
    t_max = sensor.max_range_m * 1.5
    for k, (body, plan) in enumerate(zip(bodies, plans), start=1):
        if plan is None:
            continue
        h = plan.hits if plan.hits is not None and len(scans) == 1 else caster.cast_posed(plan.mesh(body), t_max=t_max)
        grid, ray = np.divmod(h.ray, R)  # sub-ray s of grid ray r is s * R + r
        j = grid * n + (ray if sub is None else np.searchsorted(sub, ray))  # sub is sorted
        closer = h.t < t[j]
        if not closer.any():
            continue
        j, jr = j[closer], h.ray[closer]
        f = h.prim_id[closer]
        pose = h.pose[closer]
        origins_j, dirs_j = caster.rays(jr)
        nearest = _nearest_vertex(body, plan.key_verts, plan.key_b[pose], plan.alpha_b[pose], f,
                                  origins_j + h.t[closer, None].astype(np.float64) * dirs_j)
        t[j] = h.t[closer]
        prim[j] = f
        geom[j] = static.num_static + k - 1
        cos_j = np.abs(np.einsum("ij,ij->i", h.normal[closer], dirs_j)).astype(np.float32)
        refl_j = np.float32(body.reflectivity) if body.face_reflectivity is None else body.face_reflectivity[f]
        strength[j] = return_intensity(sensor, t[j], cos_j, np.broadcast_to(np.asarray(refl_j, np.float32), cos_j.shape))
        if thin:
            p_weak[j] = weak_drop_probability(sensor, strength[j])
        label[j] = PERSON_CLASS
        instance[j] = k
        bvert[j] = nearest if body.vertex_body is None else body.vertex_body[nearest]
        part[j] = body.vertex_parts[nearest]
    pulse_hit = geom >= 0 if len(scans) == 1 else (geom.reshape(len(scans), -1) >= 0).any(axis=0)
    ret = pulse_returns(sensor, t, strength, geom, np.flatnonzero(pulse_hit), rng, p_weak=p_weak)
    v, src = ret.ray if sub is None else sub[ret.ray], ret.source  # each return's ray of the sweep, and its labels' hit
    f = dict(zip(POINT_FIELDS, _gather_points(
        v, src, ret.range_m, static.origins_s32, static.dirs_s32, rays.ring, rays.laser, rays.column, static.time_s32,
        label, instance, geom, prim, part, bvert)))
    f["intensity"] = ret.intensity
    if reports_return_fields(sensor):
        f.update(return_index=ret.return_index, mixed=ret.mixed)
    f = {k: np.ascontiguousarray(a, dtype={**POINT_FIELDS, **RETURN_FIELDS}[k]) for k, a in f.items()}
    return SweepPoints(f, person_time)


@njit(cache=True, nogil=True)
def _gather_points(v, src, range32, origins32, dirs32, ring, laser, column, time32, label, instance, geom, prim, part,
                   bvert):  # pragma: no cover (compiled)
    """The point fields of the returns (in ``POINT_FIELDS`` order, intensity left as zeros): the
    sensor-frame point beam origin + range * beam direction (float32, as numpy computes it) and
    each field gathered from its per-ray table, ``v`` (the sweep's ray) or ``src`` (the sub-ray
    hit that labels the return)."""
    m = v.shape[0]
    x, y, z = np.empty(m, np.float32), np.empty(m, np.float32), np.empty(m, np.float32)
    o_ring, o_laser, o_col = np.empty(m, np.int16), np.empty(m, np.int16), np.empty(m, np.int32)
    o_time, o_label, o_inst = np.empty(m, np.float32), np.empty(m, np.uint8), np.empty(m, np.uint16)
    o_geom, o_prim = np.empty(m, np.int32), np.empty(m, np.int32)
    o_part, o_vert = np.empty(m, np.int8), np.empty(m, np.int32)
    for i in range(m):
        r, s, d = v[i], src[i], range32[i]
        x[i] = origins32[r, 0] + d * dirs32[r, 0]
        y[i] = origins32[r, 1] + d * dirs32[r, 1]
        z[i] = origins32[r, 2] + d * dirs32[r, 2]
        o_ring[i], o_laser[i], o_col[i], o_time[i] = ring[r], laser[r], column[r], time32[r]
        o_label[i], o_inst[i], o_geom[i], o_prim[i] = label[s], instance[s], geom[s], prim[s]
        o_part[i], o_vert[i] = part[s], bvert[s]
    return (x, y, z, range32, np.zeros(m, np.float32), o_ring, o_laser, o_col, o_time, o_label, o_inst, o_geom,
            o_prim, o_part, o_vert)


def _nearest_vertex(body: BodyInstance, key_verts: np.ndarray, key: np.ndarray, alpha: np.ndarray,
                    faces_hit: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Body vertex nearest each hit point: searched over the hit triangle's vertex ring
    (``body.face_ring``), or over its three corners when no ring is given, in the pose the hit
    was cast against: (1 - alpha) key_verts[key] + alpha key_verts[key + 1] (the first of equally
    near ones)."""
    cand = body.faces[faces_hit] if body.face_ring is None else body.face_ring[faces_hit]
    k1 = np.minimum(key + 1, len(key_verts) - 1)
    return _nearest_in_ring(np.ascontiguousarray(cand), np.asarray(key, np.int64), np.asarray(k1, np.int64),
                            np.asarray(alpha, np.float64), np.ascontiguousarray(key_verts, dtype=np.float64),
                            np.ascontiguousarray(points, dtype=np.float64))


@njit(cache=True, nogil=True)
def _nearest_in_ring(cand, key, k1, alpha, key_verts, points):  # pragma: no cover (compiled)
    out = np.empty(cand.shape[0], dtype=np.int64)
    for h in range(cand.shape[0]):
        a, best, arg = alpha[h], np.inf, cand[h, 0]
        for j in range(cand.shape[1]):
            v = cand[h, j]
            if v < 0:
                continue
            d2 = 0.0
            for c in range(3):
                x = (1.0 - a) * key_verts[key[h], v, c] + a * key_verts[k1[h], v, c] - points[h, c]
                d2 += x * x
            d = np.sqrt(d2)  # compared as distances (two squared distances may round to one distance)
            if d < best:
                best, arg = d, v
        out[h] = arg
    return out


def _key_times(t_blocks: np.ndarray, max_gap_s: float = 0.004) -> np.ndarray:
    """Key times (K,) spanning the blocks' times, no more than ``max_gap_s`` apart, at which the
    body is skinned. Between keys a vertex moves on a line to well under a millimetre
    (acceleration a: error a h^2 / 8, 0.04 mm for a = 20 m/s^2, h = 4 ms), so the pose at any
    time inside is the linear interpolation of its two keys."""
    t_lo, t_hi = float(t_blocks.min()), float(t_blocks.max())
    n_keys = 1 if t_hi - t_lo < 1e-9 else int(np.ceil((t_hi - t_lo) / max_gap_s)) + 1
    return np.linspace(t_lo, t_hi, n_keys)


def _key_weights(keys: np.ndarray, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For each time: the key interval (index of its first key) and the weight of the second."""
    if len(keys) == 1:
        return np.zeros(len(times), dtype=np.int64), np.zeros(len(times))
    pos = np.interp(times, keys, np.arange(len(keys)))
    key = np.minimum(np.floor(pos).astype(np.int64), len(keys) - 2)
    return key, pos - key


def _window_mid_time(col_time: np.ndarray, cols: np.ndarray, n_columns: int) -> float:
    """Mid firing time of a (possibly wrapping) set of columns, seconds within the sweep."""
    c = np.sort(cols)
    gaps = np.diff(np.concatenate([c, [c[0] + n_columns]]))
    start = c[(np.argmax(gaps) + 1) % len(c)]  # first column after the largest gap
    span = (c - start) % n_columns
    mid = (start + span.max() // 2) % n_columns
    return float(col_time[mid])
