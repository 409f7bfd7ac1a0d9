"""Returns from the beam's footprint: a simple waveform per pulse, resolved into what is reported.

Each pulse's N sub-rays (``simlidar.sensor.footprint``) hit surfaces at ranges r_j. Sub-ray j
brings back the energy e_j = w_j * I_j: its weight in the beam times the return intensity of
its hit (``simlidar.sensor.returns.return_intensity``: reflectivity * |cos incidence| * range
fall-off). The waveform is resolved with the sensor's range resolution:

- sorted by range, sub-ray hits closer than ``range_resolution_m`` to the previous one merge
  into one return (a chain: a slanted surface spread over more than the resolution stays one
  return, as a stretched pulse does); its energy is E = sum e_j, its range the energy-weighted
  mean r_0 + sum e_j (r_j - r_0) / E (r_0 its nearest hit; the plain mean if E = 0). A return
  with energy from two surfaces (a person's edge against the wall within the resolution) has a
  range in between: the mixed pixel;
- its labels are those of the surface that brings it the most energy (the sub-ray hit with the
  most energy on that surface: its mesh, triangle, body vertex), and ``mixed`` says that more
  than one surface (mesh or person) contributed;
- ``return_model.mode`` picks what the sensor reports (``RETURN_MODES``): the strongest return, the
  last, Velodyne's dual (the last and the strongest; when the last is the strongest, the second
  strongest), or Ouster's dual (the strongest and the second strongest);
- each reported return gets the range noise, random drop, weak-return drop (on its energy) and
  range limits of ``simlidar.sensor.returns.noisy_returns``, with a fixed number of draws per
  pulse (three per reported-return slot: one slot, two for the dual modes), and its intensity
  becomes the sensor's ``intensity_channel`` of its energy at its true range (the last step,
  ``simlidar.sensor.returns``: a calibrated reflectivity keeps |cos| and the beam's share).

With one sub-ray (the default) every hit is its own return, and the output is exactly the thin-ray
model's: same ranges, intensities, draws and points.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from simlidar.sensor.footprint import footprint
from simlidar.sensor.model import Sensor
from simlidar.sensor.returns import noisy_returns, valid_returns

DUAL_MODES = ("dual", "dual_strongest")


def slots_per_pulse(sensor: Sensor) -> int:
    """Returns a pulse can report: 2 in a dual mode, else 1."""
    return 2 if sensor.return_model.mode in DUAL_MODES else 1


def reports_return_fields(sensor: Sensor) -> bool:
    """True when the sensor's points carry ``return_index`` and ``mixed``
    (``simlidar.point_fields.RETURN_FIELDS``): a beam model that reports them (``edge``,
    ``subrays``: ``BeamModel.reports_return_fields``) or a dual mode. Without
    them the files are those of the thin-ray model, byte for byte."""
    return sensor.beam.reports_return_fields or sensor.return_model.mode in DUAL_MODES


@dataclass
class PulseReturns:
    """The reported returns of one sweep, sorted by pulse, then range (nearest first)."""

    ray: np.ndarray           # (M,) int64 the pulse (grid ray index) of each return
    source: np.ndarray        # (M,) int64 the sub-ray hit its labels come from (index into the sub-ray tables)
    range_m: np.ndarray       # (M,) float32 noisy range from the beam origin, m
    intensity: np.ndarray     # (M,) float32 its energy E (1 = white Lambertian filling the footprint, normal, near)
    #                           as the sensor's intensity_channel reports it (simlidar.sensor.returns)
    return_index: np.ndarray  # (M,) uint8 0 = the nearer (or only) reported return of its pulse, 1 = the farther
    mixed: np.ndarray         # (M,) uint8 1 when more than one surface brought it energy

    def __len__(self) -> int:
        return int(self.ray.shape[0])

    @classmethod
    def none(cls) -> PulseReturns:
        i, f, u = np.zeros(0, np.int64), np.zeros(0, np.float32), np.zeros(0, np.uint8)
        return cls(ray=i, source=i, range_m=f, intensity=f, return_index=u, mixed=u)


def pulse_returns(
    sensor: Sensor,
    range_m: np.ndarray,
    intensity: np.ndarray,
    surface: np.ndarray,
    rays: np.ndarray,
    rng: np.random.Generator,
    p_weak: np.ndarray | None = None,
    weights: np.ndarray | None = None,
) -> PulseReturns:
    """The returns of the pulses ``rays`` from their sub-ray hits, vectorised.

    ``range_m``, ``intensity``, ``surface`` (S*R,): the hit of sub-ray s of grid ray r at index
    s * R + r (S = ``sensor.beam.subrays``; range inf = miss; ``intensity`` its return intensity,
    ``simlidar.sensor.returns.return_intensity``; ``surface`` an id per mesh or person). ``rays``
    (n,) the grid rays to resolve, ascending, each with at least one sub-ray hit. ``p_weak``
    (S*R,), optional: the weak-drop probability of each hit's intensity, used where a hit is its
    pulse's return (one thin ray, one slot). Takes exactly 3 * n * ``slots_per_pulse(sensor)``
    draws from ``rng``. ``weights`` (S,): the share of the beam each of a pulse's S entries stands
    for (default: the footprint's sub-ray weights); the beam-edge model passes its entries' energies
    as ``intensity`` with weights 1 (``simlidar.simulate.sweep``).
    """
    weights = footprint(sensor).weights if weights is None else np.asarray(weights, dtype=np.float64)
    n_sub = len(weights)
    rays = np.asarray(rays, dtype=np.int64)
    n = rays.shape[0]
    if n == 0:  # nothing hit: no return and no draw
        return PulseReturns.none()
    if n_sub == 1 and slots_per_pulse(sensor) == 1:  # thin rays, one slot: each hit is the pulse's return
        return _thin_returns(sensor, range_m, intensity, p_weak, rays, rng)
    entry = (len(range_m) // n_sub) * np.arange(n_sub)[:, None] + rays[None, :]  # (S,n) sub-ray hits of each pulse
    r = np.asarray(range_m)[entry].astype(np.float64)
    energy = weights[:, None] * np.asarray(intensity, dtype=np.float64)[entry]
    if n_sub == 1:  # one thin ray: every hit is its own return
        c_pulse, c_range, c_energy = np.arange(n), r[0], energy[0]
        c_source, c_mixed = entry[0], np.zeros(n, dtype=bool)
    else:
        c_pulse, c_range, c_energy, c_source, c_mixed = _clusters(r, energy, np.asarray(surface)[entry], entry,
                                                                  sensor.return_model.range_resolution_m)
    slot = _select(sensor.return_model.mode, c_pulse, c_energy, n)  # (n,K) cluster of each reported slot, -1 none
    has = slot >= 0
    c = np.where(has, slot, 0).ravel()
    ret = noisy_returns(sensor, np.where(has.ravel(), c_range[c], np.nan), np.where(has.ravel(), c_energy[c], 0.0), rng)
    q = np.flatnonzero(ret.valid)
    k = slot.shape[1]
    return PulseReturns(ray=rays[q // k], source=c_source[c[q]], range_m=ret.range_m[q], intensity=ret.intensity[q],
                        return_index=(q % k).astype(np.uint8), mixed=c_mixed[c[q]].astype(np.uint8))


RETURN_MODE_CODES = {"strongest": 0, "last": 1, "dual": 2, "dual_strongest": 3}  # _two_entry_slots' modes


def two_entry_returns(sensor: Sensor, range_m: np.ndarray, energy: np.ndarray, surface: np.ndarray,
                      rng: np.random.Generator) -> PulseReturns:
    """``pulse_returns`` for pulses of exactly two entries each — the beam-edge model's static hit
    and person — compiled: ``range_m``, ``energy``, ``surface`` (2m,), entry s of pulse i at s * m + i
    (range inf = none; every pulse with at least one), energies given (weights 1). The same
    clusters, selection, values and draws as the general path (``ray`` counts the m pulses)."""
    r = np.ascontiguousarray(range_m, dtype=np.float64)
    e = np.ascontiguousarray(energy, dtype=np.float64)
    g = np.ascontiguousarray(surface, dtype=np.int64)
    m = len(r) // 2
    if m == 0:
        return PulseReturns.none()
    mode = RETURN_MODE_CODES[sensor.return_model.mode]
    k = slots_per_pulse(sensor)
    c_range, c_energy, c_source, c_mixed = _two_entry_slots(r, e, g, m, float(sensor.return_model.range_resolution_m), mode, k)
    has = c_source >= 0
    q, range32, intensity32 = valid_returns(sensor, np.where(has, c_range, np.nan), np.where(has, c_energy, 0.0), rng)
    return PulseReturns(ray=q // k, source=c_source[q], range_m=range32, intensity=intensity32,
                        return_index=(q % k).astype(np.uint8), mixed=c_mixed[q].astype(np.uint8))


@njit(cache=True, nogil=True)
def _two_entry_slots(r, e, g, m, resolution, mode, k):  # pragma: no cover (compiled)
    """Per pulse of two entries: its clusters (one merged when within ``resolution``: energy-weighted
    range from the nearer, the more energetic entry's labels, mixed; else each alone, nearer
    first), then the ``k`` reported slots of ``mode`` (0 strongest, 1 last, 2 dual, 3
    dual_strongest), nearest first: (range, energy, source entry, mixed) per slot, source -1 empty."""
    out_r, out_e = np.full(m * k, np.nan), np.zeros(m * k)
    out_s, out_m = np.full(m * k, -1, np.int64), np.zeros(m * k, np.bool_)
    for i in range(m):
        a, b = i, m + i  # entries: the static hit, the person
        if not r[a] <= r[b]:  # nearer first (a miss sorts last; ties keep the static hit first, as a stable sort)
            a, b = b, a
        cr = np.empty(2)
        ce = np.empty(2)
        cs = np.empty(2, np.int64)
        cm = np.zeros(2, np.bool_)
        if not np.isfinite(r[b]):  # one entry
            n = 1
            cr[0], ce[0], cs[0] = r[a], e[a], a
        elif r[b] - r[a] <= resolution:  # one merged return: the mixed pixel
            n = 1
            tot = e[a] + e[b]
            cr[0] = r[a] + ((e[b] * (r[b] - r[a])) / tot if tot > 0.0 else 0.5 * (r[b] - r[a]))
            ce[0] = tot
            cs[0] = b if e[b] > e[a] or (e[b] == e[a] and g[b] < g[a]) else a  # ties: the lower surface id, as _merge
            cm[0] = g[a] != g[b]
        else:
            n = 2
            cr[0], ce[0], cs[0] = r[a], e[a], a
            cr[1], ce[1], cs[1] = r[b], e[b], b
        strongest = 1 if n == 2 and ce[1] > ce[0] else 0
        if mode == 0:
            pick0, pick1 = strongest, -1
        elif mode == 1:
            pick0, pick1 = n - 1, -1
        elif n == 1:
            pick0, pick1 = 0, -1
        else:  # both dual modes report both of two clusters (the last and the strongest, or the two strongest)
            pick0, pick1 = 0, 1
        base = i * k
        out_r[base], out_e[base], out_s[base], out_m[base] = cr[pick0], ce[pick0], cs[pick0], cm[pick0]
        if k == 2 and pick1 >= 0:
            out_r[base + 1], out_e[base + 1], out_s[base + 1], out_m[base + 1] = cr[pick1], ce[pick1], cs[pick1], cm[pick1]
    return out_r, out_e, out_s, out_m


def _thin_returns(sensor: Sensor, range_m, intensity, p_weak, rays: np.ndarray, rng: np.random.Generator) -> PulseReturns:
    """``pulse_returns`` for one thin ray per pulse and one reported slot (the default sensor):
    the same values and draws as the general path (one cluster per pulse, itself selected),
    without building clusters."""
    w0 = float(footprint(sensor).weights[0])
    if p_weak is None:  # the weak-drop probabilities of these hits' energies
        r = np.take(range_m, rays).astype(np.float64)
        energy = w0 * np.take(np.asarray(intensity, dtype=np.float64), rays)
        q, range32, intensity32 = valid_returns(sensor, r, energy, rng)
    else:  # known per hit: read in place
        q, range32, intensity32 = valid_returns(sensor, range_m, intensity, rng, p_weak=p_weak, rays=rays, scale=w0)
    none = np.zeros(len(q), dtype=np.uint8)
    ray = rays[q]
    return PulseReturns(ray=ray, source=ray, range_m=range32, intensity=intensity32, return_index=none, mixed=none)


def _clusters(r: np.ndarray, energy: np.ndarray, surface: np.ndarray, entry: np.ndarray, resolution_m: float):
    """Each pulse's sub-ray hits (S,n) merged into returns (clusters), sorted by pulse then range:
    (pulse, range, energy, source entry, mixed) per cluster. A pulse whose sub-rays all hit one
    surface within the resolution (most of them) is one cluster, without sorting; ``_merge`` the rest."""
    n = r.shape[1]
    lo = r.min(axis=0)
    single = (r.max(axis=0) - lo <= resolution_m) & (surface.min(axis=0) == surface.max(axis=0))  # a miss: inf spread
    i, j = np.flatnonzero(single), np.flatnonzero(~single)
    e, dr = energy[:, i], r[:, i] - lo[i]
    e_sum = e.sum(axis=0)
    s_range = lo[i] + np.divide((e * dr).sum(axis=0), e_sum, out=dr.mean(axis=0), where=e_sum > 0)
    s_source = entry[np.argmax(e, axis=0), i]
    m_pulse, m_range, m_energy, m_source, m_mixed = _merge(r[:, j].T, energy[:, j].T, surface[:, j].T, entry[:, j].T,
                                                           resolution_m)
    count = np.ones(n, dtype=np.int64)  # clusters per pulse, laid out pulse by pulse
    m_count = np.bincount(m_pulse, minlength=len(j))
    count[j] = m_count
    at = np.cumsum(count) - count
    single_at = at[i]
    merged_at = at[j][m_pulse] + np.arange(len(m_pulse)) - (np.cumsum(m_count) - m_count)[m_pulse]
    total = int(count.sum())
    out_pulse, out_range, out_energy = np.empty(total, dtype=np.int64), np.empty(total), np.empty(total)
    out_source, out_mixed = np.empty(total, dtype=np.int64), np.zeros(total, dtype=bool)
    out_pulse[single_at], out_range[single_at], out_energy[single_at], out_source[single_at] = i, s_range, e_sum, s_source
    out_pulse[merged_at], out_range[merged_at], out_energy[merged_at] = j[m_pulse], m_range, m_energy
    out_source[merged_at], out_mixed[merged_at] = m_source, m_mixed
    return out_pulse, out_range, out_energy, out_source, out_mixed


def _merge(r: np.ndarray, energy: np.ndarray, surface: np.ndarray, entry: np.ndarray, resolution_m: float):
    """Merge each pulse's sub-ray hits (n,S) into returns (clusters), sorted by pulse then range:
    (pulse row, range, energy, source entry, mixed) per cluster."""
    n, n_sub = r.shape
    order = (np.argsort(r, axis=1, kind="stable") + n_sub * np.arange(n)[:, None]).ravel()  # by range, pulse by pulse
    r, energy, surface, entry = (a.ravel()[order].reshape(n, n_sub) for a in (r, energy, surface, entry))
    new = np.ones((n, n_sub), dtype=bool)
    with np.errstate(invalid="ignore"):  # inf - inf between two misses
        new[:, 1:] = (r[:, 1:] - r[:, :-1]) > resolution_m
    hit = np.isfinite(r).ravel()  # misses sort last: dropping them keeps each cluster contiguous
    r, energy, surface, entry, new = (a.ravel()[hit] for a in (r, energy, surface, entry, new))
    pulse = np.repeat(np.arange(n), n_sub)[hit]
    start = np.flatnonzero(new)  # each pulse's first hit starts a cluster (sorted: it is a hit)
    count = np.diff(np.append(start, len(r)))
    cluster = np.repeat(np.arange(len(start)), count)
    dr = r - r[start][cluster]
    e_sum = np.add.reduceat(energy, start)
    weighted = np.divide(np.add.reduceat(energy * dr, start), e_sum, out=np.add.reduceat(dr, start) / count,
                         where=e_sum > 0)
    mixed = np.minimum.reduceat(surface, start) != np.maximum.reduceat(surface, start)
    # the dominant surface: in a mixed cluster, the one with the most summed energy
    on_best = np.ones(len(r), dtype=bool)
    m = np.flatnonzero(mixed[cluster])
    if len(m):
        o = m[np.lexsort((surface[m], cluster[m]))]  # each mixed cluster's hits grouped by surface
        cl, sf = cluster[o], surface[o]
        new_cl = np.r_[True, cl[1:] != cl[:-1]]
        first = np.flatnonzero(new_cl | np.r_[True, sf[1:] != sf[:-1]])
        surface_energy = np.repeat(np.add.reduceat(energy[o], first), np.diff(np.append(first, len(o))))
        group = np.cumsum(new_cl) - 1
        best = _first_max(surface_energy, np.flatnonzero(new_cl), group)
        on_best[o] = sf == sf[best][group]
    dominant = _first_max(np.where(on_best, energy, -1.0), start, cluster)
    return pulse[start], r[start] + weighted, e_sum, entry[dominant], mixed


def _first_max(values: np.ndarray, start: np.ndarray, group: np.ndarray) -> np.ndarray:
    """Index of the first largest value of each contiguous group (groups begin at ``start``)."""
    top = np.maximum.reduceat(values, start) if len(start) else values[:0]
    at = np.flatnonzero(values == top[group])
    first = np.ones(len(at), dtype=bool)
    first[1:] = group[at][1:] != group[at][:-1]
    return at[first]


def _select(mode: str, pulse: np.ndarray, energy: np.ndarray, n: int) -> np.ndarray:
    """(n,K) the clusters each pulse reports (-1: none), nearest first, for ``mode``; clusters
    sorted by pulse then range, every pulse with at least one."""
    start = np.flatnonzero(np.r_[True, pulse[1:] != pulse[:-1]])
    count = np.diff(np.append(start, len(pulse)))
    last = start + count - 1
    strongest = _first_max(energy, start, pulse)
    if mode == "last":
        return last[:, None]
    if mode == "strongest":
        return strongest[:, None]
    rest = energy.copy()
    rest[strongest] = -np.inf
    second = _first_max(rest, start, pulse)  # meaningful where count > 1
    other = second if mode == "dual_strongest" else np.where(strongest == last, second, strongest)
    first = last if mode == "dual" else strongest
    two = count > 1
    lo = np.where(two, np.minimum(first, other), first)
    hi = np.where(two, np.maximum(first, other), -1)
    return np.stack([lo, hi], axis=1)
