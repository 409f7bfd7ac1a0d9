"""The posed-mesh caster interface: many poses of one mesh, each cast over its own rays, in one call.

A person seen by a rolling-shutter sensor is posed once per block of columns, and each pose is
seen only by its block's rays. ``PosedMeshCaster.cast_posed(mesh, origins, directions)`` casts
all of them at once and returns the nearest hit of every ray that hits (``PosedHits``).
Implementations (pick one with ``posed_caster_for(scan)``):

- ``AngularPosedCaster``: a rotating pattern from a fixed pose; inverts the (column, laser) ray
  grid, builds no acceleration structure — compiled (``simlidar.raycast.compiled``, the default)
  or its numpy reference (``simlidar.raycast.angular``), the same hits bit for bit.
- ``ClusteredPosedCaster`` (``simlidar.raycast.clustered``): any rays (moving sensors, other
  scan patterns), compiled; a fixed triangle clustering whose boxes are refitted per pose, no
  BVH build; on a rotating grid it gives the angular caster's hits bit for bit.
- ``BVHPosedCaster``: any rays, the reference; one Embree or Mitsuba structure, rebuilt per pose
  (``make_raycaster``).
- ``BatchedPosedCaster`` (``simlidar.raycast.batched``, NVIDIA Warp): any rays, many person-frames
  per launch (``cast_batch``), on a GPU when Warp sees one.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from simlidar.errors import fail
from simlidar.parallel import thread_map
from simlidar.raycast.angular import cast_angular
from simlidar.raycast.compiled import cast_angular_compiled, segment_keys
from simlidar.raycast.edge import BeamShape, EdgeHits, cast_edges
from simlidar.raycast.factory import POSED_BVH_BACKEND, available_backends, make_raycaster
from simlidar.raycast.scratch import filled, restore
from simlidar.registry import Registry
from simlidar.sensor.rays import RotatingGrid


class RaySets(Sequence):
    """Consecutive sets of ray indices held as one array: set p is ``rays[start[p]:start[p + 1]]``
    (a view, made when asked for). What a sweep's rolling-shutter blocks are, without one array
    per block."""

    def __init__(self, rays: np.ndarray, start: np.ndarray):
        self.rays = np.asarray(rays, dtype=np.int64)
        self.start = np.asarray(start, dtype=np.int64)  # (P+1,) ascending, start[0] = 0, start[-1] = len(rays)

    def __len__(self) -> int:
        return len(self.start) - 1

    def __getitem__(self, p):
        if isinstance(p, slice):
            return [self[i] for i in range(*p.indices(len(self)))]
        p = range(len(self))[p]  # negatives count from the end; past it: IndexError (ends iteration)
        return self.rays[self.start[p] : self.start[p + 1]]

    def set_of_each(self) -> np.ndarray:
        """(len(rays),) the set each ray belongs to."""
        return np.repeat(np.arange(len(self)), np.diff(self.start))


@dataclass
class PosedMesh:
    """One triangle mesh in P poses, pose p seen by the rays ``pose_rays[p]``.

    ``key_vertices`` (K,V,3) metres, in the frame of the rays; ``faces`` (F,3). Pose p is the key
    ``key_vertices[pose_key[p]]``, or with ``pose_alpha`` the interpolation
    (1 - a) key_vertices[k] + a key_vertices[k + 1], k = pose_key[p], a = pose_alpha[p] (then
    k + 1 < K when K > 1). ``pose_rays[p]`` indexes the rays of the cast; the subsets do not
    overlap (a list of arrays, or ``RaySets``).
    """

    faces: np.ndarray
    key_vertices: np.ndarray
    pose_rays: Sequence[np.ndarray]
    pose_key: np.ndarray
    pose_alpha: np.ndarray | None = None

    @classmethod
    def of_poses(cls, faces: np.ndarray, poses: list[tuple[np.ndarray, np.ndarray]]) -> "PosedMesh":
        """From explicit poses: a list of (vertices (V,3), ray indices) pairs."""
        kv = np.stack([np.asarray(v, dtype=np.float64) for v, _ in poses])
        rays = [np.asarray(r, dtype=np.int64) for _, r in poses]
        return cls(np.asarray(faces), kv, rays, np.arange(len(poses), dtype=np.int64))

    @property
    def num_poses(self) -> int:
        return len(self.pose_rays)

    def flat_rays(self) -> tuple[np.ndarray, np.ndarray]:
        """(every pose's rays, pose by pose; the pose of each) as two (R,) int64 arrays."""
        if isinstance(self.pose_rays, RaySets):
            return self.pose_rays.rays, self.pose_rays.set_of_each()
        rays = [np.asarray(r, dtype=np.int64) for r in self.pose_rays]
        return (np.concatenate(rays) if rays else np.zeros(0, np.int64),
                np.repeat(np.arange(len(rays)), [len(r) for r in rays]))

    def vertices(self, p: int) -> np.ndarray:
        """(V,3) the vertices of pose p."""
        kv, k = self.key_vertices, int(self.pose_key[p])
        if self.pose_alpha is None:
            return kv[k]
        a = self.pose_alpha[p]
        return (1.0 - a) * kv[k] + a * kv[min(k + 1, len(kv) - 1)]


@dataclass
class PosedHits:
    """Nearest hit of each ray that hits the posed mesh, sorted by ray; frame of the rays, metres.

    ``ray`` indexes the cast's rays, ``pose`` the pose that ray saw; ``t``, ``prim_id``, ``uv``,
    ``normal`` as in ``simlidar.raycast.Hits`` (float32, unit cross(v1-v0, v2-v0) of the posed
    triangle). ``edges``: with a caster given a beam (``AngularPosedCaster.beam``), the part of
    every ray's Gaussian beam on the mesh (``simlidar.raycast.edge.EdgeHits``, its ``pose`` the
    pose index), also for rays whose axis misses it.
    """

    ray: np.ndarray      # (H,) int64
    pose: np.ndarray     # (H,) int64
    t: np.ndarray        # (H,) float32
    prim_id: np.ndarray  # (H,) int32
    uv: np.ndarray       # (H,2) float32
    normal: np.ndarray   # (H,3) float32
    edges: EdgeHits | None = None  # the beams' parts on the mesh (a caster with a beam)

    def __len__(self) -> int:
        return int(self.ray.shape[0])

    @classmethod
    def none(cls) -> "PosedHits":
        return cls(np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0, np.float32), np.zeros(0, np.int32),
                   np.zeros((0, 2), np.float32), np.zeros((0, 3), np.float32))


class PosedMeshCaster(Protocol):
    """Casts a mesh in many poses, each over its own subset of the rays, in one call. A kind
    (a class in ``PEOPLE_CASTERS``) declares its capabilities: ``any_rays`` (False: only a
    rotating grid seen from a fixed pose), ``batched`` (``cast_batch`` casts many person-frames at
    once), ``threaded`` (its kernels run compiled on ``simlidar.parallel`` threads without the
    GIL: a shard may cast the next batch aside) and ``per_scan`` (True: a caster holds one scan's
    grid or pose, so each sweep's scan and sub-ray grid gets its own; False: one caster serves
    every scan), and is built for a scan by ``for_scan(scan)``."""

    name: str
    any_rays: bool
    batched: bool
    threaded: bool
    per_scan: bool

    def cast_posed(self, mesh: PosedMesh, origins: np.ndarray, directions: np.ndarray,
                   t_max: float = np.inf) -> PosedHits:
        """Nearest hit (0 <= t <= t_max) of each ray of ``mesh.pose_rays`` with its pose;
        ``origins`` / ``directions`` (N,3) unit rays in the frame of ``mesh.key_vertices``."""
        ...


class PeopleCasters(Registry):
    """The people casters (``PosedMeshCaster`` kinds) by ``type``, and the one choice among them:
    ``choose(name, scan)``. "auto" is the registry's choice for a scan: ``FIXED_GRID`` for a
    rotating grid seen from a fixed pose, ``ANY_RAYS`` otherwise."""

    CAPABILITIES = ("any_rays", "batched", "threaded", "per_scan", "for_scan", "cast_posed")
    FIXED_GRID = "angular"
    ANY_RAYS = "clustered"

    def register(self, kind: type[PosedMeshCaster]) -> type[PosedMeshCaster]:
        missing = [a for a in self.CAPABILITIES if not hasattr(kind, a)]
        if missing:
            raise TypeError(f"a people caster kind needs {', '.join(missing)} ({kind.__qualname__})")
        return super().register(kind)

    @property
    def names(self) -> tuple[str, ...]:
        """What ``simulation.people_caster`` accepts: auto and every registered type."""
        return ("auto", *self.types)

    def check_name(self, name: str) -> str:
        """``name`` when it is auto or a registered type (a config's ``simulation.people_caster``)."""
        if name not in self.names:
            raise ValueError(f"one of {', '.join(self.names)}")
        return name

    def choose(self, name: str, scan) -> type[PosedMeshCaster]:
        """The kind ``name`` (auto or a registered type) for ``scan`` (a ``SceneScan`` or a
        ``MovingScene``); a kind that takes only a fixed rotating grid is refused for other scans."""
        if name == "auto":
            name = self.FIXED_GRID if fixed_grid(scan) else self.ANY_RAYS
        if name not in self:
            raise fail("simulation", "people_caster", f"one of {', '.join(self.names)} or a backend name, found {name!r}")
        kind = self[name]
        self.check(kind, scan)
        return kind

    @staticmethod
    def check(kind: type[PosedMeshCaster], scan) -> None:
        if not kind.any_rays and not fixed_grid(scan):
            raise fail("simulation", "people_caster", f"a caster that takes any rays for a moving sensor or a non-rotating "
                                                      f"pattern ({kind.type!r} takes a fixed rotating grid only)")  # fmt: skip


PEOPLE_CASTERS = PeopleCasters("people caster")


@PEOPLE_CASTERS.register
@dataclass
class AngularPosedCaster:
    """The angular caster for a rotating pattern seen from a fixed pose: the rays must be the
    full (column, laser) ``grid`` (a ``simlidar.sensor.rays.RotatingGrid``; index column * L +
    laser) from ``world_from_sensor``.
    ``compiled`` (default): the numba kernel (``simlidar.raycast.compiled``); False: the numpy
    reference (``simlidar.raycast.angular``) — the same hits, bit for bit. ``beam``: also measure
    each ray's Gaussian beam on the mesh (``simlidar.raycast.edge``; ``PosedHits.edges``), as
    ``for_scan`` sets from the scan (``scan.beam``: the edge model's beam)."""

    grid: RotatingGrid
    world_from_sensor: np.ndarray
    compiled: bool = True
    beam: BeamShape | None = None

    type = "angular"
    any_rays = False
    batched = True
    threaded = True
    per_scan = True

    @classmethod
    def for_scan(cls, scan) -> AngularPosedCaster:
        return cls(scan.grid, scan.world_from_sensor, beam=scan.beam)

    @property
    def name(self) -> str:
        return "angular" if self.compiled else "angular-numpy"

    def cast_posed(self, mesh: PosedMesh, origins: np.ndarray, directions: np.ndarray,
                   t_max: float = np.inf) -> PosedHits:
        cast = cast_angular_compiled if self.compiled else cast_angular
        if mesh.num_poses == 0:
            return PosedHits.none()
        n = len(directions)
        rays, pose_of = mesh.flat_rays()
        # per-ray tables of the whole sweep, reused (only these rays are written, then restored)
        key, pose = filled("key", n, -1, np.int64), filled("pose", n, -1, np.int64)
        key[rays] = np.asarray(mesh.pose_key)[pose_of]
        pose[rays] = pose_of
        alpha = None
        if mesh.pose_alpha is not None:
            alpha = filled("alpha", n, 0.0, np.float64)
            alpha[rays] = np.asarray(mesh.pose_alpha, dtype=np.float64)[pose_of]
        try:
            extra, edges = {}, None
            if self.beam is not None and self.compiled:  # the vertex tables, once for the exact cast and the beams
                verts = np.ascontiguousarray(mesh.key_vertices, dtype=np.float64)
                T = np.asarray(self.world_from_sensor, dtype=np.float64)
                interp = alpha is not None and verts.shape[0] > 1
                extra["segments"] = list(segment_keys(verts, np.ascontiguousarray(T[:3, :3]), np.ascontiguousarray(T[:3, 3]),
                                                      self.grid.columns, int(interp)))
            bh = cast(self.grid, self.world_from_sensor, origins, directions, mesh.key_vertices, mesh.faces,
                      key, t_max=t_max, ray_alpha=alpha, **extra)
            hit_pose = pose[bh.ray]
            if self.beam is not None:
                edges = cast_edges(self.grid, self.world_from_sensor, origins, directions, mesh.key_vertices, mesh.faces,
                                   key, self.beam, t_max=t_max, ray_alpha=alpha, **extra)
                edges.pose = pose[edges.ray]
        finally:
            restore(key, rays, -1)
            restore(pose, rays, -1)
            if alpha is not None:
                restore(alpha, rays, 0.0)
        return PosedHits(ray=bh.ray, pose=hit_pose, t=bh.t.astype(np.float32), prim_id=bh.prim_id,
                         uv=bh.uv.astype(np.float32), normal=bh.normal.astype(np.float32), edges=edges)

    def cast_batch(self, items: list[tuple[PosedMesh, np.ndarray, np.ndarray, float]]) -> list[PosedHits]:
        """``[(mesh, origins, directions, t_max), ...]`` -> one ``PosedHits`` per item (as
        ``cast_posed``), the items on ``simlidar.parallel.threads()`` threads (the compiled kernels
        release the GIL; each thread has its own scratch tables)."""
        return thread_map(lambda item: self.cast_posed(*item), items)


@PEOPLE_CASTERS.register
class AngularReferenceCaster(AngularPosedCaster):
    """The angular caster's numpy reference (``compiled=False``): the same hits, bit for bit."""

    type = "angular-numpy"
    threaded = False

    @classmethod
    def for_scan(cls, scan) -> AngularReferenceCaster:
        return cls(scan.grid, scan.world_from_sensor, compiled=False, beam=scan.beam)


@PEOPLE_CASTERS.register
@dataclass
class BVHPosedCaster:
    """Any rays: each pose's mesh in one dynamic mesh of a ``make_raycaster(backend)`` caster
    (Embree, Mitsuba or Open3D), rebuilt per pose and cast over that pose's rays (exact, one build
    per pose: the reference). Default: ``POSED_BVH_BACKEND``, the core backend that rebuilds a
    body fastest."""

    backend: str = POSED_BVH_BACKEND

    type = "bvh"
    any_rays = True
    batched = False
    threaded = False
    per_scan = False

    @classmethod
    def for_scan(cls, scan) -> BVHPosedCaster:
        return cls()

    @property
    def name(self) -> str:
        return self.backend

    def cast_posed(self, mesh: PosedMesh, origins: np.ndarray, directions: np.ndarray,
                   t_max: float = np.inf) -> PosedHits:
        if mesh.num_poses == 0:
            return PosedHits.none()
        caster = make_raycaster(self.backend)
        parts = []
        for p, idx in enumerate(mesh.pose_rays):  # one structure build per pose, not per ray
            verts = mesh.vertices(p)
            if p == 0:
                caster.add_mesh("mesh", verts, mesh.faces, dynamic=True)
            else:
                caster.set_vertices("mesh", verts)
            idx = np.asarray(idx, dtype=np.int64)
            h = caster.cast(origins[idx], directions[idx], t_max=t_max)
            hit = h.geom_id >= 0
            parts.append((idx[hit], np.full(int(hit.sum()), p, np.int64), h.t[hit], h.prim_id[hit], h.uv[hit],
                          h.normal[hit]))
        ray, pose, t, prim, uv, normal = (np.concatenate(a) for a in zip(*parts))
        order = np.lexsort((t, ray))  # nearest per ray (subsets may in general overlap)
        ray_s = ray[order]
        first = order[np.concatenate([[True], ray_s[1:] != ray_s[:-1]])] if len(order) else order
        return PosedHits(ray=ray[first], pose=pose[first], t=t[first], prim_id=prim[first], uv=uv[first],
                         normal=normal[first])


def fixed_grid(scan) -> bool:
    """True when ``scan``'s rays are a rotating (column, laser) grid seen from a fixed pose (a
    scan posed by a platform, ``SceneScan.platform`` or a ``MovingScene``'s, is not)."""
    return (not getattr(scan, "moving", False) and getattr(scan, "platform", None) is None
            and getattr(scan, "angular_grid", True))


def posed_caster_for(scan, prefer: str | type[PosedMeshCaster] | PosedMeshCaster = "auto") -> PosedMeshCaster:
    """The people caster for a sweep ``scan`` (``sensor``, ``world_from_sensor``, ``moving``,
    ``angular_grid``: a ``simlidar.simulate.scene_scan.SceneScan``), through the one choice,
    ``PEOPLE_CASTERS.choose``.

    ``prefer``: "auto" (default: the compiled angular caster when the rays are a rotating grid
    from a fixed pose, else the compiled any-ray ``clustered`` caster) or a kind of
    ``PEOPLE_CASTERS`` by name ("angular", "angular-numpy", "clustered", "bvh", "warp"; one that
    takes only a fixed rotating grid is refused for other scans); a kind itself (a registered
    class: built for this scan); a ray-casting backend name ("embree", "mitsuba", "open3d",
    "default": the BVH reference caster on it); or a caster object, used as is.
    """
    if isinstance(prefer, str):
        if prefer in ("default", *available_backends()) and prefer not in PEOPLE_CASTERS.names:
            return BVHPosedCaster(prefer)
        prefer = PEOPLE_CASTERS.choose(prefer, scan)
    if isinstance(prefer, type):  # a kind: its caster for this scan
        PEOPLE_CASTERS.check(prefer, scan)
        return prefer.for_scan(scan)
    return prefer
