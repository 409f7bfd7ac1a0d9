"""The batched posed-mesh caster: many person-frames in one launch, on a GPU or the CPU (NVIDIA Warp).

``BatchedPosedCaster.cast_batch(items)`` casts many ``PosedMesh`` es, each with its own rays (a
person in each of 16 sweeps, several people), in one kernel launch. Per item, a BVH is built on
the device over each triangle's box swept over the item's key poses (``wp.Bvh``); every ray then
walks its item's BVH (float32 traversal; boxes padded by ``BOX_PAD_M`` for its rounding),
intersects each candidate triangle as posed for that ray (its key pose, or the interpolation
between two keys) by Moller-Trumbore in float64, and keeps the nearest (ties: the smaller
triangle). The winners' distance, barycentrics and normal are then recomputed on the host by the
numpy reference's formulas (``angular.hits_from_nearest``), so the hits equal the reference's to
the last bit whenever the same triangle wins; a GPU's fused multiply-adds can make another
triangle win only between two triangles at the same distance to within rounding (a shared edge:
the distance is then the same to ~1e-15 m).

Any rays (rotating grids, moving sensors, the Risley rosette): it is exact where the angular
caster needs a rotating grid from a fixed pose. The same kernel source runs on ``cuda`` (Warp's
NVRTC) and on ``cpu`` (Warp's LLVM); on the CPU it is correct but not fast (one thread, a BVH
build per item) — the compiled angular caster is the CPU path. Needs ``warp-lang`` (the ``gpu``
extra; the test extra installs it).
"""

from __future__ import annotations

import importlib.util
from dataclasses import dataclass, field

import numpy as np

from simlidar.errors import fail
from simlidar.raycast.angular import hits_from_nearest
from simlidar.raycast.posed import PEOPLE_CASTERS, PosedHits, PosedMesh

__all__ = ["BOX_PAD_M", "BatchedPosedCaster", "warp_available"]

BOX_PAD_M = 1e-3  # triangle boxes grow by this much: float32 traversal of rays up to ~1 km stays conservative


def warp_available() -> bool:
    return importlib.util.find_spec("warp") is not None


@PEOPLE_CASTERS.register
@dataclass
class BatchedPosedCaster:
    """Posed meshes cast in batches through Warp on ``device`` ("auto": "cuda" when Warp sees a
    GPU, else "cpu"). ``cast_posed`` is one item of ``cast_batch``."""

    device: str = "auto"
    name: str = "warp"
    _resolved: str | None = field(default=None, repr=False)

    type = "warp"
    any_rays = True
    batched = True
    threaded = False
    per_scan = False

    @classmethod
    def for_scan(cls, scan) -> BatchedPosedCaster:
        return cls()

    @property
    def resolved_device(self) -> str:
        if self._resolved is None:
            if not warp_available():
                raise fail("raycast", "people_caster", "the Python package warp-lang for 'warp' "
                                                       "(pip install -e \".[gpu]\")")
            # lazy: warp-lang is optional (the gpu extra)
            import warp as wp

            # lazy: simlidar.raycast.warp_kernel loads warp
            import simlidar.raycast.warp_kernel  # noqa: F401  (initialises Warp)
            self._resolved = ("cuda" if wp.is_cuda_available() else "cpu") if self.device == "auto" else self.device
        return self._resolved

    def cast_posed(self, mesh: PosedMesh, origins: np.ndarray, directions: np.ndarray,
                   t_max: float = np.inf) -> PosedHits:
        return self.cast_batch([(mesh, origins, directions, t_max)])[0]

    def cast_batch(self, items: list[tuple[PosedMesh, np.ndarray, np.ndarray, float]]) -> list[PosedHits]:
        """``[(mesh, origins, directions, t_max), ...]`` -> one ``PosedHits`` per item (as
        ``cast_posed``), every ray of every item in one launch."""
        # lazy: warp-lang is optional (the gpu extra)
        import warp as wp

        dev = self.resolved_device
        # lazy: simlidar.raycast.warp_kernel loads warp
        from simlidar.raycast.warp_kernel import nearest as kernel

        live = [i for i, (m, *_) in enumerate(items) if m.num_poses and sum(len(r) for r in m.pose_rays)]
        out = [PosedHits.none() for _ in items]
        if not live:
            return out
        rays, cols = [], {n: [] for n in ("item", "o", "d", "base", "alpha")}
        pts, faces, face0, nv, interp, t_max, bvhs = [], [], [], [], [], [], []  # bvhs: alive until read back
        n_pts = n_faces = 0
        for slot, i in enumerate(live):
            mesh, origins, directions, tm = items[i]
            kv = np.asarray(mesh.key_vertices, dtype=np.float64)
            f = np.asarray(mesh.faces, dtype=np.int64)
            r, pose = mesh.flat_rays()
            key = np.asarray(mesh.pose_key, dtype=np.int64)[pose]
            a = np.zeros(len(r)) if mesh.pose_alpha is None else np.asarray(mesh.pose_alpha, dtype=np.float64)[pose]
            rays.append((r, pose, key, a))
            cols["item"].append(np.full(len(r), slot, np.int32))
            cols["o"].append(np.asarray(origins, dtype=np.float64)[r])
            cols["d"].append(np.asarray(directions, dtype=np.float64)[r])
            cols["base"].append((n_pts + key * kv.shape[1]).astype(np.int32))
            cols["alpha"].append(a)
            nv.append(kv.shape[1])
            interp.append(int(mesh.pose_alpha is not None and kv.shape[0] > 1))
            t_max.append(float(tm) if np.isfinite(tm) else 1e300)
            face0.append(n_faces)
            pts.append(kv.reshape(-1, 3))
            faces.append(f)
            n_pts += kv.shape[0] * kv.shape[1]
            n_faces += len(f)
            corners = kv[:, f]  # (K, F, 3, 3): a triangle's box swept over the keys
            lo = corners.min(axis=(0, 2)) - BOX_PAD_M
            hi = corners.max(axis=(0, 2)) + BOX_PAD_M
            bvh = wp.Bvh(wp.array(lo.astype(np.float32), dtype=wp.vec3, device=dev),
                         wp.array(hi.astype(np.float32), dtype=wp.vec3, device=dev))
            bvhs.append(bvh)
        o = np.concatenate(cols["o"])
        d = np.concatenate(cols["d"])
        n = len(o)
        arr = lambda x, dt: wp.array(np.ascontiguousarray(x), dtype=dt, device=dev)  # noqa: E731
        best_t = wp.array(np.full(n, np.inf), dtype=wp.float64, device=dev)
        best_tri = wp.zeros(n, dtype=wp.int32, device=dev)
        wp.launch(kernel, dim=n, device=dev, inputs=[
            arr(np.array([b.id for b in bvhs], dtype=np.uint64), wp.uint64), arr(np.concatenate(cols["item"]), wp.int32),
            arr(o.astype(np.float32), wp.vec3), arr(d.astype(np.float32), wp.vec3), arr(o, wp.float64), arr(d, wp.float64),
            arr(np.concatenate(cols["base"]), wp.int32), arr(np.concatenate(cols["alpha"]), wp.float64),
            arr(np.array(nv, np.int32), wp.int32), arr(np.array(interp, np.int32), wp.int32),
            arr(np.concatenate(faces).astype(np.int32), wp.int32), arr(np.array(face0, np.int32), wp.int32),
            arr(np.concatenate(pts), wp.float64), arr(np.array(t_max), wp.float64), best_t, best_tri])
        tri_all = best_tri.numpy().astype(np.int64)
        t_all = best_t.numpy()
        start = 0
        for slot, i in enumerate(live):
            mesh, origins, directions, _ = items[i]
            r, pose, key, a = rays[slot]
            sl = slice(start, start + len(r))
            start += len(r)
            # the winners finished by the numpy reference's formulas, on this item's rays only
            kv = np.asarray(mesh.key_vertices, dtype=np.float64)
            bh = hits_from_nearest(t_all[sl], tri_all[sl], kv, np.asarray(mesh.faces, dtype=np.int64), key,
                                   a if interp[slot] else None, np.asarray(origins, dtype=np.float64)[r],
                                   np.asarray(directions, dtype=np.float64)[r])
            order = np.argsort(r[bh.ray], kind="stable")  # sorted by the cast's ray index
            h = bh.ray[order]
            out[i] = PosedHits(ray=r[h], pose=pose[h], t=bh.t[order].astype(np.float32), prim_id=bh.prim_id[order],
                               uv=bh.uv[order].astype(np.float32), normal=bh.normal[order].astype(np.float32))
        return out
