"""One LiDAR sweep of a static scene plus moving bodies: cast, returns, labels.

The stages, each in its own module: the scene scan (``simlidar.simulate.scene_scan``: the static
scene's hits for every ray, cast once for a static sensor or per sweep for a moving one), the
people planner (``simlidar.simulate.plan``: each person's angular window, rolling-shutter blocks
and key poses), the people caster (``simlidar.raycast.posed_caster_for``, through
``simlidar.simulate.subrays.SubrayCaster`` for the beam footprint's sub-ray grids), the beam
model (``sensor.beam``, a ``simlidar.sensor.beams`` kind: the people cast and the return step of
the sweep, ``sweep_returns``, on this module's ``RayState``) and the point assembler
(``simlidar.simulate.points``, ``_points``). ``simulate_sweep`` composes them for one sweep; points come out
in the sensor frame (x forward, y left, z up) of their own firing instant, metres.

A sensor with a beam footprint (``sensor.beam.subrays`` > 1, ``simlidar.sensor.footprint``) fires N
sub-rays per pulse: sub-ray j is the same ray grid from a shifted beam table, so the static scene
is cast once per sub-ray grid (``SceneScan.subrays``, cached with the scan) and people are cast
per grid through the same posed-mesh casters; the waveform of each pulse's sub-ray hits gives
its returns.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from simlidar.point_fields import POINT_FIELDS, RETURN_FIELDS
from simlidar.raycast import PosedMeshCaster
from simlidar.raycast.scratch import copied
from simlidar.scene import PERSON_CLASS
from simlidar.sensor.beams import ReturnPart
from simlidar.sensor.returns import return_intensity, weak_drop_probability
from simlidar.sensor.waveform import reports_return_fields, slots_per_pulse
from simlidar.simulate.bodies import BodyInstance
from simlidar.simulate.plan import PersonPlan, plan_people
from simlidar.simulate.points import SweepPoints, gather_points, nearest_vertex
from simlidar.simulate.scene_scan import SceneScan
from simlidar.simulate.subrays import SubrayCaster


def simulate_sweep(
    static: SceneScan,
    bodies: list[BodyInstance],
    t0: float,
    rng: np.random.Generator,
    block_columns: int = 1,
    margin_m: float = 0.3,
    body_caster: str | PosedMeshCaster = "auto",
    scope: str = "all",
    plans: list[PersonPlan | None] | None = None,
) -> SweepPoints:
    """Simulate one sweep starting at absolute time ``t0`` (s) with people ``bodies``.

    Rolling shutter: the rays of each block of ``block_columns`` columns inside a body's angular
    window see the body at the block's mid firing time (1 = every column its own time). The body
    is skinned at a few key times across the window (<= 4 ms apart) and interpolated linearly to
    each block's time; nearer hits replace static ones. People are cast through the posed-mesh
    caster ``simlidar.raycast.posed_caster_for(static, body_caster)``, one ``cast_posed`` call per
    person with every block's pose: ``body_caster`` "auto" (default: the compiled angular caster
    for a rotating pattern from a fixed pose, the compiled any-ray caster otherwise), a kind of
    ``simlidar.raycast.PEOPLE_CASTERS`` ("angular", "angular-numpy": its numpy reference,
    "clustered", "bvh", "warp"), a ray-casting backend name ("embree", "mitsuba", "default": the
    BVH reference path, one build per block) or a ``PosedMeshCaster``.
    ``margin_m`` pads the angular window. ``plans``: the people planned beforehand
    (``plan_people``, e.g. for a batch of sweeps); by default planned here.
    ``scope``: "all" returns the whole sweep; "people" only the columns of the people's angular
    windows (every return there, people and background; the rest of the sweep is skipped, which
    is what LiDARCap-style data needs, several times faster).
    A moving scan (``static.moving``, from ``cast_moving``) widens the people's windows by the
    sensor's travel and turn within the sweep.
    The sensor's beam model (``sensor.beam``, a ``simlidar.sensor.beams`` kind) casts the people
    and resolves every pulse into returns, in one call (``sweep_returns``); with a beam
    footprint (``static.subrays``) each person is cast over every sub-ray grid (one caster per
    grid, ``SubrayCaster``). Points of a kind that ``reports_return_fields`` (or of a dual mode)
    also carry ``return_index`` and ``mixed`` (``simlidar.point_fields.RETURN_FIELDS``).
    Returns the valid returns only (misses, out-of-range and dropped rays are removed).
    """
    if scope not in ("all", "people"):
        raise ValueError(f"scope must be 'all' or 'people', got {scope!r}")
    sensor = static.sensor
    if plans is None:
        plans = plan_people(static, bodies, [t0], block_columns, margin_m)[0]
    person_time = np.array([t0 + 0.5 / sensor.rate_hz if p is None else p.time_s for p in plans])
    people = [(k, body, plan) for k, (body, plan) in enumerate(zip(bodies, plans), start=1) if plan is not None]
    state = RayState.of(static, _window_rays(static, plans) if scope == "people" else None, people)
    caster = SubrayCaster(state.scans, body_caster)  # posed_caster_for, the one place that chooses, per sub-ray grid
    return _points(state, sensor.beam.sweep_returns(state, caster, rng), person_time)


def _window_rays(static: SceneScan, plans: list[PersonPlan | None]) -> np.ndarray:
    """(n,) sorted: every ray of the columns inside some person's angular window."""
    sensor = static.sensor
    in_window = np.zeros(sensor.columns, dtype=bool)
    for p in plans:
        if p is not None:
            in_window[p.cols] = True
    return (np.flatnonzero(in_window)[:, None] * sensor.num_beams + np.arange(sensor.num_beams)).ravel()


@dataclass
class RayState:
    """The per-ray state of one sweep's rays ``ray_ids`` (None: every ray), sub-ray s of ray ``ray_ids[i]``
    at s * num_rays + i: the static hits first, people replace them where nearer. The arrays are copies
    (this thread's reused ones for whole sweeps): the cached scans are never written. What a
    beam model gets of the sweep (``simlidar.sensor.beams.Sweep``): these tables, ``people``
    ((k, body, plan) of each cast person, k 1-based) and the helpers below."""

    static: SceneScan
    scans: list[SceneScan]
    ray_ids: np.ndarray | None
    num_rays: int
    t: np.ndarray
    geom: np.ndarray
    prim: np.ndarray
    label: np.ndarray
    strength: np.ndarray  # the return intensity of each hit
    p_weak: np.ndarray | None  # thin single returns: each hit's weak-drop probability (its return's)
    instance: np.ndarray
    part: np.ndarray
    body_vertex: np.ndarray
    people: list = field(default_factory=list)
    person_class: int = PERSON_CLASS

    @property
    def sensor(self):
        return self.static.sensor

    @property
    def tables(self) -> tuple:
        """The label tables (label, instance, geom, prim, part, body vertex) of the entries."""
        return self.label, self.instance, self.geom, self.prim, self.part, self.body_vertex

    @classmethod
    def of(cls, static: SceneScan, ray_ids: np.ndarray | None, people: list | None = None) -> RayState:
        scans = [static, *static.subrays]  # the scene's other grids (a footprint's sub-ray grids; one for thin rays)

        def gather(name: str, value) -> np.ndarray:  # value(scan) -> that scan's per-ray table; all grids, one array
            parts = [value(sc) if ray_ids is None else value(sc)[ray_ids] for sc in scans]
            return np.concatenate(parts) if len(parts) > 1 else copied(name, parts[0]) if ray_ids is None else parts[0]

        t = gather("t", lambda sc: sc.hits.t).astype(np.float32, copy=False)
        geom, prim = gather("geom", lambda sc: sc.hits.geom_id), gather("prim", lambda sc: sc.hits.prim_id)
        label = gather("label", lambda sc: sc.ray_label)
        strength = gather("strength", lambda sc: sc.ray_intensity)
        num_rays = len(static.hits.t) if ray_ids is None else len(ray_ids)
        thin = len(scans) == 1 and slots_per_pulse(static.sensor) == 1
        p_weak = gather("p_weak", lambda sc: sc.ray_pweak) if thin else None
        return cls(static, scans, ray_ids, num_rays, t, geom, prim, label, strength,
                   p_weak, np.zeros(len(t), dtype=np.uint16), np.full(len(t), -1, dtype=np.int8),
                   np.full(len(t), -1, dtype=np.int32), list(people or []))  # fmt: skip

    def person_hits(self, caster: SubrayCaster, body: BodyInstance, plan: PersonPlan):
        """The person's hits on every grid: cast beforehand (``plan.hits``, one grid), else now."""
        if plan.hits is not None and len(self.scans) == 1:
            return plan.hits
        return caster.cast_posed(plan.mesh(body), t_max=self.sensor.return_model.max_range_m * 1.5)

    def geom_id(self, k: int) -> int:
        """The mesh id of person ``k`` (1-based): after the scene's meshes."""
        return self.static.num_static + k - 1

    def reflectivity(self, body: BodyInstance, prim: np.ndarray):
        """The person's reflectivity at its triangles ``prim``: one float32, or per triangle (clothing)."""
        return np.float32(body.reflectivity) if body.face_reflectivity is None else body.face_reflectivity[prim]

    def body_labels(self, body: BodyInstance, plan: PersonPlan, pose: np.ndarray, prim: np.ndarray,
                    points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(body vertex, SMPL part) of the person's hits at ``points`` (world) on triangles
        ``prim``, each cast against pose ``pose`` (``nearest_vertex``)."""
        nearest = nearest_vertex(body, plan.key_verts, plan.key_b[pose], plan.alpha_b[pose], prim, points)
        return (nearest if body.vertex_body is None else body.vertex_body[nearest]), body.vertex_parts[nearest]

    def keep_nearer(self, h, caster: SubrayCaster, body: BodyInstance, plan: PersonPlan, k: int) -> None:
        """Write person ``k``'s hits ``h`` where nearer than what the entries hold (range, mesh,
        triangle, class, instance, body vertex and part, return intensity)."""
        sensor = self.sensor
        R = len(self.static.hits.t)
        grid, ray = np.divmod(h.ray, R)  # sub-ray s of grid ray r is s * R + r
        j = grid * self.num_rays + (ray if self.ray_ids is None else np.searchsorted(self.ray_ids, ray))  # ray_ids is sorted
        closer = h.t < self.t[j]
        if not closer.any():
            return
        j, jr = j[closer], h.ray[closer]
        f = h.prim_id[closer]
        pose = h.pose[closer]
        origins_j, dirs_j = caster.rays(jr)
        body_vertex, part = self.body_labels(body, plan, pose, f, origins_j + h.t[closer, None].astype(np.float64) * dirs_j)
        self.t[j] = h.t[closer]
        self.prim[j] = f
        self.geom[j] = self.geom_id(k)
        cos_j = np.abs(np.einsum("ij,ij->i", h.normal[closer], dirs_j)).astype(np.float32)
        refl_j = self.reflectivity(body, f)
        self.strength[j] = return_intensity(sensor, self.t[j], cos_j, np.broadcast_to(np.asarray(refl_j, np.float32), cos_j.shape))
        if self.p_weak is not None:
            self.p_weak[j] = weak_drop_probability(sensor, self.strength[j])
        self.label[j] = self.person_class
        self.instance[j] = k
        self.body_vertex[j] = body_vertex
        self.part[j] = part


def _points(s: RayState, parts: list[ReturnPart], person_time: np.ndarray) -> SweepPoints:
    """The point schema of the beam model's returns ``parts`` (each sorted by pulse, pulses
    disjoint), merged in pulse order."""
    fields = [_assemble(s, p.returns, p.ray if s.ray_ids is None else s.ray_ids[p.ray], p.returns.source, p.tables) for p in parts]
    merged, rays = fields[0], parts[0].ray
    for part, more in zip(parts[1:], fields[1:]):  # each further part's returns slotted into the pulses before it
        slot = np.searchsorted(rays, part.ray) + np.arange(len(part.ray))
        total = len(rays) + len(part.ray)
        kept = np.ones(total, dtype=bool)
        kept[slot] = False
        out = {}
        for k, a in merged.items():
            o = np.empty(total, dtype=a.dtype)
            o[kept] = a
            o[slot] = more[k]
            out[k] = o
        merged = out
        if len(parts) > 2:
            r = np.empty(total, dtype=np.int64)
            r[kept], r[slot] = rays, part.ray
            rays = r
    return SweepPoints(merged, person_time)


def _assemble(s: RayState, ret, v: np.ndarray, src: np.ndarray, tables: tuple) -> dict[str, np.ndarray]:
    """The point fields of returns ``ret`` of the sweep's rays ``v``, labelled from ``tables``
    (label, instance, geom, prim, part, body vertex) at ``src``."""
    static, sensor = s.static, s.static.sensor
    rays = static.rays
    f = dict(zip(POINT_FIELDS, gather_points(
        v, src, ret.range_m, static.origins_s32, static.dirs_s32, rays.ring, rays.laser, rays.column, static.time_s32,
        *tables)))
    f["intensity"] = ret.intensity
    if reports_return_fields(sensor):
        f.update(return_index=ret.return_index, mixed=ret.mixed)
    return {k: np.ascontiguousarray(a, dtype={**POINT_FIELDS, **RETURN_FIELDS}[k]) for k, a in f.items()}
