"""The beam-edge model (``edge``, the presets' default): the thin ray for the static scene, the
Gaussian beam's part on each person.

The people casters measure each beam's part on a posed person (``people_beam``: a
``BeamShape``; ``simlidar.raycast.edge`` fills ``PosedHits.edges``: covered share f, energy
factor G, energy-weighted range, the most energetic triangle). Each pulse some person's beam
reaches has two entries: the static hit (its energy x (1 - f), the scene cast thin once per
sequence) and the strongest person (reflectivity x G x the range fall-off, at the exact hit's
range where the axis hits the person), resolved within the range resolution by
``simlidar.sensor.waveform.two_entry_returns``; the other pulses are thin single entries.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from simlidar.schema import field_error
from simlidar.sensor.beams import BEAM_MODELS, BeamModel, ReturnPart, Sweep
from simlidar.sensor.footprint import REACH
from simlidar.sensor.returns import return_intensity
from simlidar.sensor.waveform import pulse_returns, two_entry_returns

EDGE_CELL = 0.5    # raster cell, in half widths at half maximum
EDGE_REACH = REACH  # a beam's reach, in half widths (its power beyond: 2^-6.25 = 1.3 %), as the sub-ray reference's


@dataclass(frozen=True)
class BeamShape:
    """A Gaussian beam: ``divergence_rad`` (horizontal, vertical) full widths at half maximum;
    rasterised in cells of ``cell`` half widths, reaching ``reach`` half widths."""

    divergence_rad: tuple[float, float]
    cell: float = EDGE_CELL
    reach: float = EDGE_REACH

    @property
    def half_width_rad(self) -> tuple[float, float]:
        return 0.5 * float(self.divergence_rad[0]), 0.5 * float(self.divergence_rad[1])


@BEAM_MODELS.register
@dataclass(frozen=True)
class EdgeBeam(BeamModel):
    """The Gaussian beam of ``divergence_rad`` on people, a thin ray on the static scene."""

    type = "edge"

    @classmethod
    def check(cls, section) -> None:
        if not all(section.get("divergence_mrad")):
            raise field_error("beam.divergence_mrad", f"expected both divergences above 0 with model: edge, "
                                                      f"found {section.divergence_mrad}")  # fmt: skip

    @property
    def reach_half_widths(self) -> float:
        return EDGE_REACH

    def people_beam(self) -> BeamShape:
        return BeamShape(tuple(self.divergence_rad))

    def sweep_returns(self, sweep: Sweep, caster, rng: np.random.Generator) -> list[ReturnPart]:
        entries = [_person_entries(sweep, caster, body, plan, k) for k, body, plan in sweep.people]
        return _edge_returns(sweep, entries, rng)


def _person_entries(s: Sweep, caster, body, plan, k: int) -> dict:
    """Person ``k``'s entries: every ray whose beam reaches the person (``h.edges``; without them,
    a caster that measures no beams: its exact hits, each filling its beam) — at the exact hit's
    range where the ray's axis hits the person, else at the beam part's energy-weighted range,
    with energy reflectivity x sum(weight |cos|) x the range fall-off — unless the static hit
    lies in front of it by more than the range resolution (an occluder)."""
    sensor = s.sensor
    h = s.person_hits(caster, body, plan)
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
    if s.ray_ids is not None:  # only the rays of the people's windows are simulated
        at_sub = np.minimum(np.searchsorted(s.ray_ids, ray), len(s.ray_ids) - 1)
        inside = s.ray_ids[at_sub] == ray
        ray, pose, cover, g, rng_m, prim, j = (a[inside] for a in (ray, pose, cover, g, rng_m, prim, at_sub))
    else:
        j = ray
    seen = ~(s.t[j] < rng_m - sensor.return_model.range_resolution_m)  # no static surface clearly in front
    ray, pose, cover, g, rng_m, prim, j = (a[seen] for a in (ray, pose, cover, g, rng_m, prim, j))
    refl = s.reflectivity(body, prim)
    energy = return_intensity(sensor, rng_m, g, np.broadcast_to(np.asarray(refl, np.float64), g.shape))
    origins_j, dirs_j = caster.rays(ray)
    body_vertex, part = s.body_labels(body, plan, pose, prim, origins_j + rng_m[:, None] * dirs_j)
    return {"j": j, "t": rng_m, "prim": prim.astype(np.int32), "geom": np.full(len(j), s.geom_id(k), np.int32),
            "strength": energy, "instance": np.full(len(j), k, np.uint16), "cover": cover,
            "body_vertex": body_vertex.astype(np.int32), "part": part.astype(np.int8)}


def _exact_entries(h, caster) -> tuple:
    """(ray, pose, coverage, energy factor, range, triangle) of exact hits, each filling its beam."""
    cos_c = np.abs(np.einsum("ij,ij->i", h.normal.astype(np.float64), caster.rays(h.ray)[1])) if len(h) else np.zeros(0)
    return h.ray, h.pose, np.ones(len(h)), cos_c, h.t.astype(np.float64), h.prim_id


def _edge_returns(s: Sweep, entries: list[dict], rng: np.random.Generator) -> list[ReturnPart]:
    """Pulses no person's beam entry reaches are thin single entries (the fast path); the others
    have two, the static hit (its energy times the share of the beam no person took; none when
    people took it all) and the strongest person's entry, resolved by the waveform model."""
    sensor = s.sensor
    if entries:
        e = {key: np.concatenate([p[key] for p in entries]) for key in entries[0]}
    else:
        e = {"j": np.zeros(0, np.int64)}
    uj, inv = np.unique(e["j"], return_inverse=True)
    alone = s.geom >= 0
    alone[uj] = False  # the pulses no person's beam reaches
    thin_rays = np.flatnonzero(alone)
    thin = pulse_returns(sensor, s.t, s.strength, s.geom, thin_rays, rng, p_weak=s.p_weak, weights=np.ones(1))
    parts = [ReturnPart(thin, thin.ray, s.tables)]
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
        tables = (cat([s.label[uj], np.full(m, s.person_class, s.label.dtype)]), cat([s.instance[uj], e["instance"][best]]),
                  g2, cat([s.prim[uj], e["prim"][best]]), cat([s.part[uj], e["part"][best]]), cat([s.body_vertex[uj], e["body_vertex"][best]]))
        edge = two_entry_returns(sensor, t2, e2, g2, rng)
        parts.append(ReturnPart(edge, uj[edge.ray], tables))
    return parts
