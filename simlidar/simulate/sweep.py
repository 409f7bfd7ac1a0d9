"""One LiDAR sweep of a static scene plus moving bodies: cast, returns, labels.

The stages, each in its own module: the scene scan (``simlidar.simulate.scene_scan``: the static
scene's hits for every ray, cast once for a static sensor or per sweep for a moving one), the
people planner (``simlidar.simulate.plan``: each person's angular window, rolling-shutter blocks
and key poses), the people caster (``simlidar.raycast.posed_caster_for``, through
``simlidar.simulate.subrays.SubrayCaster`` for the beam footprint's sub-ray grids), the return
model (``simlidar.sensor.waveform.pulse_returns``) and the point assembler
(``simlidar.simulate.points``). ``simulate_sweep`` composes them for one sweep; points come out
in the sensor frame (x forward, y left, z up) of their own firing instant, metres.

A sensor with a beam footprint (``sensor.beam.subrays`` > 1, ``simlidar.sensor.footprint``) fires N
sub-rays per pulse: sub-ray j is the same ray grid from a shifted beam table, so the static scene
is cast once per sub-ray grid (``StaticScan.subrays``, cached with the scan) and people are cast
per grid through the same posed-mesh casters; the waveform of each pulse's sub-ray hits gives
its returns.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from simlidar.point_fields import POINT_FIELDS, RETURN_FIELDS
from simlidar.raycast import PosedMeshCaster
from simlidar.raycast.scratch import copied
from simlidar.scene import PERSON_CLASS
from simlidar.sensor.returns import return_intensity, weak_drop_probability
from simlidar.sensor.waveform import pulse_returns, reports_return_fields, slots_per_pulse, two_entry_returns
from simlidar.simulate.bodies import BodyInstance
from simlidar.simulate.plan import PersonPlan, plan_people
from simlidar.simulate.points import SweepPoints, gather_points, nearest_vertex
from simlidar.simulate.scene_scan import StaticScan
from simlidar.simulate.subrays import SubrayCaster


def simulate_sweep(
    static: StaticScan,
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
    With a beam footprint (``static.subrays``) each person is cast over every sub-ray grid (one
    caster per grid, ``SubrayCaster``) and each pulse's sub-ray hits become its returns
    (``simlidar.sensor.waveform.pulse_returns``); points then also carry ``return_index`` and
    ``mixed`` (``simlidar.point_fields.RETURN_FIELDS``).
    Returns the valid returns only (misses, out-of-range and dropped rays are removed).
    """
    if scope not in ("all", "people"):
        raise ValueError(f"scope must be 'all' or 'people', got {scope!r}")
    sensor = static.sensor
    if plans is None:
        plans = plan_people(static, bodies, [t0], block_columns, margin_m)[0]
    person_time = np.array([t0 + 0.5 / sensor.rate_hz if p is None else p.time_s for p in plans])
    state = RayState.of(static, _window_rays(static, plans) if scope == "people" else None)
    caster = SubrayCaster(state.scans, body_caster)  # posed_caster_for, the one place that chooses, per sub-ray grid
    for k, (body, plan) in enumerate(zip(bodies, plans), start=1):
        if plan is not None:
            _cast_person(state, caster, body, plan, k)
    return _points(state, rng, person_time)


def _window_rays(static: StaticScan, plans: list[PersonPlan | None]) -> np.ndarray:
    """(n,) sorted: every ray of the columns inside some person's angular window."""
    sensor = static.sensor
    in_window = np.zeros(sensor.columns, dtype=bool)
    for p in plans:
        if p is not None:
            in_window[p.cols] = True
    return (np.flatnonzero(in_window)[:, None] * sensor.num_beams + np.arange(sensor.num_beams)).ravel()


@dataclass
class RayState:
    """The per-ray state of one sweep's rays ``sub`` (None: every ray), sub-ray s of ray ``sub[i]``
    at s * n + i: the static hits first, people replace them where nearer. The arrays are copies
    (this thread's reused ones for whole sweeps): the cached scans are never written."""

    static: StaticScan
    scans: list[StaticScan]
    sub: np.ndarray | None
    n: int
    t: np.ndarray
    geom: np.ndarray
    prim: np.ndarray
    label: np.ndarray
    strength: np.ndarray  # the return intensity of each hit
    p_weak: np.ndarray | None  # thin single returns: each hit's weak-drop probability (its return's)
    instance: np.ndarray
    part: np.ndarray
    bvert: np.ndarray
    edges: list | None = None  # beam edges: each person's entries (``_cast_edges``), the per-ray tables keeping the static hits

    @property
    def edge(self) -> bool:
        """The beam-edge model: the per-ray tables hold the static hits, ``edges`` the people's entries."""
        return self.edges is not None

    @classmethod
    def of(cls, static: StaticScan, sub: np.ndarray | None) -> RayState:
        scans = [static, *static.subrays]  # the footprint's sub-ray grids (one for thin rays)

        def gather(name: str, value) -> np.ndarray:  # value(scan) -> that scan's per-ray table; all grids, one array
            parts = [value(sc) if sub is None else value(sc)[sub] for sc in scans]
            return np.concatenate(parts) if len(parts) > 1 else copied(name, parts[0]) if sub is None else parts[0]

        t = gather("t", lambda sc: sc.hits.t).astype(np.float32, copy=False)
        geom, prim = gather("geom", lambda sc: sc.hits.geom_id), gather("prim", lambda sc: sc.hits.prim_id)
        label = gather("label", lambda sc: sc.ray_label)
        strength = gather("strength", lambda sc: sc.ray_intensity)
        n = len(static.hits.t) if sub is None else len(sub)
        edge = static.sensor.beam.model == "edge"
        thin = len(scans) == 1 and slots_per_pulse(static.sensor) == 1
        p_weak = gather("p_weak", lambda sc: sc.ray_pweak) if thin else None
        return cls(static, scans, sub, n, t, geom, prim, label, strength,
                   p_weak, np.zeros(len(t), dtype=np.uint16), np.full(len(t), -1, dtype=np.int8),
                   np.full(len(t), -1, dtype=np.int32), [] if edge else None)  # fmt: skip


def _cast_person(s: RayState, caster: SubrayCaster, body: BodyInstance, plan: PersonPlan, k: int) -> None:
    """Cast person ``k`` (1-based) of its ``plan`` and write its hits where nearer than what the
    rays hold (range, mesh, triangle, class, instance, body vertex and part, return intensity)."""
    static, sensor = s.static, s.static.sensor
    R = len(static.hits.t)
    h = plan.hits if plan.hits is not None and len(s.scans) == 1 else caster.cast_posed(plan.mesh(body), t_max=sensor.return_model.max_range_m * 1.5)
    if s.edge:
        _cast_edges(s, caster, h, body, plan, k)
        return
    grid, ray = np.divmod(h.ray, R)  # sub-ray s of grid ray r is s * R + r
    j = grid * s.n + (ray if s.sub is None else np.searchsorted(s.sub, ray))  # sub is sorted
    closer = h.t < s.t[j]
    if not closer.any():
        return
    j, jr = j[closer], h.ray[closer]
    f = h.prim_id[closer]
    pose = h.pose[closer]
    origins_j, dirs_j = caster.rays(jr)
    nearest = nearest_vertex(body, plan.key_verts, plan.key_b[pose], plan.alpha_b[pose], f,
                              origins_j + h.t[closer, None].astype(np.float64) * dirs_j)
    s.t[j] = h.t[closer]
    s.prim[j] = f
    s.geom[j] = static.num_static + k - 1
    cos_j = np.abs(np.einsum("ij,ij->i", h.normal[closer], dirs_j)).astype(np.float32)
    refl_j = np.float32(body.reflectivity) if body.face_reflectivity is None else body.face_reflectivity[f]
    s.strength[j] = return_intensity(sensor, s.t[j], cos_j, np.broadcast_to(np.asarray(refl_j, np.float32), cos_j.shape))
    if s.p_weak is not None:
        s.p_weak[j] = weak_drop_probability(sensor, s.strength[j])
    s.label[j] = PERSON_CLASS
    s.instance[j] = k
    s.bvert[j] = nearest if body.vertex_body is None else body.vertex_body[nearest]
    s.part[j] = body.vertex_parts[nearest]


def _cast_edges(s: RayState, caster: SubrayCaster, h, body: BodyInstance, plan: PersonPlan, k: int) -> None:
    """Person ``k``'s entries under the beam-edge model (``s.edges``): every ray whose beam
    reaches the person (``h.edges``; without them, a caster that measures no beams: its exact
    hits, each filling its beam) — at the exact hit's range where the ray's axis hits the person,
    else at the beam part's energy-weighted range, with energy reflectivity x sum(weight |cos|) x
    the range fall-off — unless the static hit lies in front of it by more than the range
    resolution (an occluder). ``_points`` resolves them with the static hits."""
    static, sensor = s.static, s.static.sensor
    e = h.edges
    ray, pose, cover, g, rng_m, prim = _exact_entries(h, caster)
    if e is not None and len(e):
        at = np.minimum(np.searchsorted(e.ray, ray), len(e) - 1)  # each exact hit's beam entry (both sorted by ray)
        found = e.ray[at] == ray
        rng_e, prim_e, pose_e = e.range_m.copy(), e.prim_id.copy(), e.pose.copy()
        # where the axis hits, the exact hit's range, triangle and pose
        rng_e[at[found]], prim_e[at[found]], pose_e[at[found]] = rng_m[found], prim[found], pose[found]
        only = ~found  # an exact hit the beam grid missed (a back face): it fills its beam
        ray, pose, cover, g, rng_m, prim = (np.concatenate([a_e, a[only]]) for a_e, a in (
            (e.ray, ray), (pose_e, pose), (e.coverage, cover), (e.energy_factor, g), (rng_e, rng_m), (prim_e, prim)))
    if s.sub is not None:  # only the rays of the people's windows are simulated
        at_sub = np.minimum(np.searchsorted(s.sub, ray), len(s.sub) - 1)
        inside = s.sub[at_sub] == ray
        ray, pose, cover, g, rng_m, prim, j = (a[inside] for a in (ray, pose, cover, g, rng_m, prim, at_sub))
    else:
        j = ray
    seen = ~(s.t[j] < rng_m - sensor.return_model.range_resolution_m)  # no static surface clearly in front
    ray, pose, cover, g, rng_m, prim, j = (a[seen] for a in (ray, pose, cover, g, rng_m, prim, j))
    refl = np.float32(body.reflectivity) if body.face_reflectivity is None else body.face_reflectivity[prim]
    energy = return_intensity(sensor, rng_m, g, np.broadcast_to(np.asarray(refl, np.float64), g.shape))
    origins_j, dirs_j = caster.rays(ray)
    nearest = nearest_vertex(body, plan.key_verts, plan.key_b[pose], plan.alpha_b[pose], prim,
                              origins_j + rng_m[:, None] * dirs_j)
    s.edges.append({"j": j, "t": rng_m, "prim": prim.astype(np.int32), "geom": np.full(len(j), static.num_static + k - 1, np.int32),
                    "strength": energy, "instance": np.full(len(j), k, np.uint16), "cover": cover,
                    "bvert": (nearest if body.vertex_body is None else body.vertex_body[nearest]).astype(np.int32),
                    "part": body.vertex_parts[nearest].astype(np.int8)})


def _exact_entries(h, caster: SubrayCaster) -> tuple:
    """(ray, pose, coverage, energy factor, range, triangle) of exact hits, each filling its beam."""
    cos_c = np.abs(np.einsum("ij,ij->i", h.normal.astype(np.float64), caster.rays(h.ray)[1])) if len(h) else np.zeros(0)
    return h.ray, h.pose, np.ones(len(h)), cos_c, h.t.astype(np.float64), h.prim_id


def _points(s: RayState, rng: np.random.Generator, person_time: np.ndarray) -> SweepPoints:
    """The return model on every pulse that hit something, then the point schema."""
    sensor = s.static.sensor
    if s.edge:
        return _edge_points(s, rng, person_time)
    pulse_hit = s.geom >= 0 if len(s.scans) == 1 else (s.geom.reshape(len(s.scans), -1) >= 0).any(axis=0)
    ret = pulse_returns(sensor, s.t, s.strength, s.geom, np.flatnonzero(pulse_hit), rng, p_weak=s.p_weak)
    v = ret.ray if s.sub is None else s.sub[ret.ray]  # each return's ray of the sweep
    f = _assemble(s, ret, v, ret.source, (s.label, s.instance, s.geom, s.prim, s.part, s.bvert))
    return SweepPoints(f, person_time)


def _edge_points(s: RayState, rng: np.random.Generator, person_time: np.ndarray) -> SweepPoints:
    """The beam-edge model's returns: pulses no person's beam entry reaches are thin single entries
    (the fast path); the others have two, the static hit (its energy times the share of the beam no
    person took; none when people took it all) and the strongest person's entry, resolved by the
    waveform model. Points sorted by pulse, as the thin path's."""
    sensor = s.static.sensor
    if s.edges:
        e = {key: np.concatenate([p[key] for p in s.edges]) for key in s.edges[0]}
    else:
        e = {"j": np.zeros(0, np.int64)}
    uj, inv = np.unique(e["j"], return_inverse=True)
    alone = s.geom >= 0
    alone[uj] = False  # the pulses no person's beam reaches
    thin_rays = np.flatnonzero(alone)
    parts = []
    thin = pulse_returns(sensor, s.t, s.strength, s.geom, thin_rays, rng, p_weak=s.p_weak, weights=np.ones(1))
    parts.append((thin, thin.ray, (s.label, s.instance, s.geom, s.prim, s.part, s.bvert)))
    if len(uj):
        m = len(uj)
        rest = np.clip(1.0 - np.bincount(inv, weights=e["cover"], minlength=m), 0.0, 1.0)
        order = np.lexsort((-e["strength"], inv))  # per ray, its strongest person entry first
        first = np.ones(len(order), dtype=bool)
        first[1:] = inv[order][1:] != inv[order][:-1]
        best = order[first]
        gone = rest < 1e-6  # a beam wholly on people: no static entry
        cat = np.concatenate
        t2 = cat([np.where(gone, np.inf, s.t[uj]), e["t"][best]])
        e2 = cat([s.strength[uj] * rest, e["strength"][best]])
        g2 = cat([np.where(gone, -1, s.geom[uj]), e["geom"][best]])
        tables = (cat([s.label[uj], np.full(m, PERSON_CLASS, s.label.dtype)]), cat([s.instance[uj], e["instance"][best]]), g2,
                  cat([s.prim[uj], e["prim"][best]]), cat([s.part[uj], e["part"][best]]), cat([s.bvert[uj], e["bvert"][best]]))
        edge = two_entry_returns(sensor, t2, e2, g2, rng)
        parts.append((edge, uj[edge.ray], tables))
    fields = []
    for ret, ray, tables in parts:
        v = ray if s.sub is None else s.sub[ray]
        fields.append(_assemble(s, ret, v, ret.source, tables))
    if len(fields) == 1:
        return SweepPoints(fields[0], person_time)
    # the edge pulses' returns slotted into the thin ones' (both sorted by pulse; a pulse is in one part only)
    ray_thin, ray_edge = parts[0][1], parts[1][1]
    slot = np.searchsorted(ray_thin, ray_edge) + np.arange(len(ray_edge))
    total = len(ray_thin) + len(ray_edge)
    thin_slot = np.ones(total, dtype=bool)
    thin_slot[slot] = False
    merged = {}
    for k, a in fields[0].items():
        out = np.empty(total, dtype=a.dtype)
        out[thin_slot] = a
        out[slot] = fields[1][k]
        merged[k] = out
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
