"""The people planner: for each person and sweep, which rays can see it and in which pose.

A person is cast only inside its angular window (the columns whose rays can reach it, padded by
its motion within the sweep and, for a moving sensor, by the sensor's travel and turn). The
window's columns are grouped in rolling-shutter blocks of ``block_columns``; each block sees the
body at the block's mid firing time, interpolated between key poses skinned no more than 4 ms
apart (``PersonPlan``). Planning a batch of sweeps calls every body function once.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from simlidar.raycast import PosedMesh, RaySets
from simlidar.raycast.posed import fixed_grid
from simlidar.sensor.footprint import reach_rad, vertical_reach_rad
from simlidar.simulate.bodies import BodyInstance
from simlidar.simulate.scene_scan import SceneScan


def angular_window(static: SceneScan, verts_w: np.ndarray, margin_m: float, turn_rad: float = 0.0) -> np.ndarray:
    """Column indices whose rays can reach the body whose vertices (any frames) are ``verts_w``;
    ``turn_rad`` widens the window by how far a moving sensor turns within the sweep."""
    sensor = static.sensor
    _, dist, centre, extent = _body_angles(static, verts_w)
    pad = margin_m / dist.min() + np.abs(sensor.azimuth_offset_rad).max() + sensor.beam_origin_offset_m / dist.min()
    if turn_rad:
        pad = pad + turn_rad
    # azimuth of every column's encoder angle (beam 0 offset removed) — from the ray table
    L = sensor.num_beams
    col_az = static.rays.azimuth_rad.reshape(-1, L)[:, 0] - sensor.azimuth_offset_rad[0]
    half = extent + pad
    diff = np.abs(np.angle(np.exp(1j * (col_az - centre))))
    return np.nonzero(diff <= half + 2 * np.pi / sensor.columns)[0]


def reaching_rays(static: SceneScan, verts_w: np.ndarray, margin_m: float, turn_rad: tuple[float, float],
                  rays: np.ndarray) -> np.ndarray:
    """(len(rays),) bool: which of the sweep's rays ``rays`` (indices) can reach the body whose
    vertices (any frames) are ``verts_w``, their distance widened by ``margin_m`` and their angles
    by ``turn_rad`` (azimuth, elevation). ``angular_window``'s test ray by ray: each ray's own
    azimuth and elevation (its laser's offsets and angle), where the window pads its columns by the
    largest azimuth offset and keeps every laser. Displacements count as the angle they subtend
    at the body's nearest horizontal distance (arcsin), the rays' origins off the axis included."""
    pts, rho, centre, extent = _body_angles(static, verts_w)
    off_axis = float(static.rays.origin_offset_m[rays].max()) if len(rays) else 0.0
    shift = (margin_m + off_axis) / rho.min()
    if shift >= 1.0:  # the body reaches the sensor: every ray may
        return np.ones(len(rays), dtype=bool)
    pad = np.arcsin(shift) + 2 * np.pi / static.sensor.columns  # and the window's one-column slack
    half = extent + pad + turn_rad[0]
    el = np.arctan2(pts[:, 2], rho)
    el_lo, el_hi = el.min() - pad - turn_rad[1], el.max() + pad + turn_rad[1]
    ray_az, ray_el = (a[rays] for a in static.rays.direction_angles)
    return (np.abs(_wrapped(ray_az - centre)) <= half) & (ray_el >= el_lo) & (ray_el <= el_hi)


def _body_angles(static: SceneScan, verts_w: np.ndarray) -> tuple[np.ndarray, np.ndarray, float, float]:
    """The body's points ``verts_w`` (world) in the scan's sensor frame: the points (N,3), their
    horizontal distances (N,) (at least 1 mm), their mean azimuth and their largest azimuth from
    it (rad)."""
    T = static.world_from_sensor
    pts = (verts_w.reshape(-1, 3) - T[:3, 3]) @ T[:3, :3]
    az = np.arctan2(pts[:, 1], pts[:, 0])
    centre = np.angle(np.mean(np.exp(1j * az)))
    extent = np.max(np.abs(np.angle(np.exp(1j * (az - centre)))))
    return pts, np.maximum(np.hypot(pts[:, 0], pts[:, 1]), 1e-3), centre, extent


def _wrapped(angle: np.ndarray) -> np.ndarray:
    """Angles (rad) wrapped to [-pi, pi)."""
    return np.mod(angle + np.pi, 2.0 * np.pi) - np.pi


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


def cast_plans(static: SceneScan, bodies: list[BodyInstance], plans: list[list[PersonPlan | None]], caster) -> None:
    """Cast every planned person of every sweep in one ``caster.cast_batch`` call (a batched
    caster, ``simlidar.raycast.batched``), all seen by ``static``; the hits go to ``plan.hits``.
    A beam footprint's sub-ray grids are cast in ``simulate_sweep`` instead (nothing done here)."""
    if static.subrays:
        return
    todo = [(body, plan) for sweep in plans for body, plan in zip(bodies, sweep) if plan is not None]
    t_max = static.sensor.return_model.max_range_m * 1.5
    hits = caster.cast_batch([(plan.mesh(body), static.origins_w, static.dirs_w, t_max) for body, plan in todo])
    for (_, plan), h in zip(todo, hits):
        plan.hits = h


def plan_people(static: SceneScan | list[SceneScan], bodies: list[BodyInstance], t0s, block_columns: int = 1,
                margin_m: float = 0.3) -> list[list[PersonPlan | None]]:
    """Plan the people of the sweeps starting at ``t0s`` (absolute s), seen by ``static``: one
    scan for all (a static platform's), or a list, each sweep's own (a moving platform's, a
    pattern's that continues from frame to frame): per sweep, per body, its ``PersonPlan`` or
    None (not cast, or outside the field of view).

    Every body function is called once for all the sweeps (its root at each sweep's start, middle
    and end; its joints at the middles; its key poses), so that planning a batch of sweeps costs
    hardly more than one; a sweep's plan does not depend on the batch it was planned in.
    """
    t0s = np.asarray(t0s, dtype=np.float64).reshape(-1)
    scans = _sweep_scans(static, len(t0s))
    sensor = scans[0].sensor
    period = 1.0 / sensor.rate_hz
    mids = t0s + 0.5 * period
    margins, spins = _window_pads(scans, t0s, period, margin_m)
    reach = (reach_rad(sensor), vertical_reach_rad(sensor))
    plans: list[list[PersonPlan | None]] = [[None] * len(bodies) for _ in t0s]
    for k, body in enumerate(bodies):
        if not body.cast:
            continue
        # window: the body at mid-sweep, padded by how far its root moves within the sweep
        roots = body.root_fn(np.stack([t0s, mids, t0s + period], axis=1).ravel()).reshape(len(t0s), 3, 3)
        drift = np.linalg.norm(roots - roots[:, 1:2], axis=2).max(axis=1)
        if body.joints_fn is not None:  # bound the mesh by its joints: no skinning needed
            bound, body_reach = body.joints_fn(mids), body.reach_m
        else:
            bound, body_reach = body.pose_fn(mids), 0.0
        pending = []
        for f in range(len(t0s)):
            pad_m = margins[f] + float(drift[f]) + body_reach
            plan = _person_plan(scans[f], float(t0s[f]), bound[f : f + 1], pad_m,
                                (reach[0] + spins[f], reach[1] + spins[f]), block_columns)
            if plan is not None:
                pending.append((f, plan))
        if pending:  # every key pose of every sweep in one call
            verts = body.pose_fn(np.concatenate([p.key_times for _, p in pending]))
            ends = np.cumsum([len(p.key_times) for _, p in pending])
            for (f, plan), a, b in zip(pending, ends - [len(p.key_times) for _, p in pending], ends):
                plan.key_verts = verts[a:b]
                plans[f][k] = plan
    return plans


def _person_plan(scan: SceneScan, t0: float, bound: np.ndarray, pad_m: float, turn_rad: tuple[float, float],
                 block_columns: int) -> PersonPlan | None:
    """One person's plan in the sweep of ``scan`` starting at ``t0`` (absolute s), the body bounded
    by ``bound`` (any points, world) widened by ``pad_m`` and ``turn_rad`` (azimuth, elevation):
    its window's columns in blocks, each block's rays that can reach it (``reaching_rays``; every
    ray of the window's columns for a fixed rotating grid, which the angular caster inverts), and key
    times spanning the blocks (without key poses: ``plan_people`` skins them for the whole batch).
    None when no column can see it."""
    sensor, col_time = scan.sensor, scan.column_time
    L = sensor.num_beams
    cols = angular_window(scan, bound, pad_m, turn_rad[0])
    if len(cols) == 0:
        return None
    blocks, block_of, counts = np.unique(cols // block_columns, return_inverse=True, return_counts=True)
    cols_sorted = cols[np.argsort(block_of, kind="stable")]
    lo, hi = np.full(len(blocks), np.inf), np.full(len(blocks), -np.inf)
    np.minimum.at(lo, block_of, col_time[cols])
    np.maximum.at(hi, block_of, col_time[cols])
    t_blocks = t0 + 0.5 * (lo + hi)  # each block's mid firing time
    rays = (cols_sorted[:, None] * L + np.arange(L)).ravel()
    # the any-ray casters cast every ray they are given; the angular caster of a fixed rotating
    # grid finds each triangle's rays itself (filtering them first would only cost)
    keep = np.ones(len(rays), dtype=bool) if fixed_grid(scan) else reaching_rays(scan, bound, pad_m, turn_rad, rays)
    kept = np.bincount(np.repeat(np.arange(len(blocks)), counts * L), weights=keep, minlength=len(blocks)).astype(np.int64)
    keys = _key_times(t_blocks, block_columns / (sensor.columns * sensor.rate_hz))
    key_b, alpha_b = _key_weights(keys, t_blocks)
    # block b's rays: those of its columns that can reach the body; its pose: interpolated between two key poses
    block_rays = RaySets(rays[keep], np.concatenate([[0], np.cumsum(kept)]))
    return PersonPlan(cols, block_rays, keys, None, key_b, alpha_b, t0 + _window_mid_time(col_time, cols, sensor.columns))


def _sweep_scans(static: SceneScan | list[SceneScan], n: int) -> list[SceneScan]:
    """The scan of each of ``n`` sweeps: ``static`` itself for all, or its list (one per sweep)."""
    scans = list(static) if isinstance(static, (list, tuple)) else [static] * n
    if len(scans) != n:
        raise ValueError(f"one scan per sweep: {len(scans)} scans for {n} sweeps")
    if any(s.moving for s in scans) and not isinstance(static, (list, tuple)) and n != 1:
        raise ValueError("a moving scan is one sweep's: plan a batch with a scan per sweep")
    return scans


def _window_pads(scans: list[SceneScan], t0s: np.ndarray, period: float, margin_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Per sweep, the windows' margin (m) and the sensor's turn (rad): ``margin_m`` and nothing,
    widened on a moving sweep (its windows centred on the mid-sweep pose) by the sensor's travel
    and turn within it."""
    margins, spins = np.full(len(t0s), float(margin_m)), np.zeros(len(t0s))
    for f, scan in enumerate(scans):
        if scan.moving:
            travel, spins[f] = scan.platform.max_travel(t0s[f], t0s[f] + period)
            margins[f] = margin_m + travel
    return margins, spins


def _key_times(t_blocks: np.ndarray, block_s: float, max_gap_s: float = 0.004) -> np.ndarray:
    """Key times (K,) ascending, spanning the blocks' times, no more than ``max_gap_s`` apart, at
    which the body is skinned. Between keys a vertex moves on a line to well under a millimetre
    (acceleration a: error a h^2 / 8, 0.04 mm for a = 20 m/s^2, h = 4 ms), so the pose at any
    time inside is the linear interpolation of its two keys. Blocks (``block_s`` long) further
    apart than two blocks and ``max_gap_s`` — a window across the sweep's seam, seen at its start
    and at its end — get keys of their own runs, none in the gap between them."""
    t = np.sort(np.asarray(t_blocks, dtype=np.float64))
    runs = np.split(t, np.flatnonzero(np.diff(t) > max(max_gap_s, 2.0 * block_s)) + 1)
    return np.concatenate([_run_keys(float(r[0]), float(r[-1]), max_gap_s) for r in runs])


def _run_keys(t_lo: float, t_hi: float, max_gap_s: float) -> np.ndarray:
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
