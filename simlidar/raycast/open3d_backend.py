"""Ray casting through Open3D's ``RaycastingScene`` (Embree inside, all cores; one scene per layer).

Open3D's scenes cannot edit a mesh, so a dynamic mesh's one-mesh scene is rebuilt on
``set_vertices``, as with embreex. Its hits equal embreex's to within one float32 unit in the
last place of the distance (a different Embree build), not bit for bit: ``default`` stays embree.
Needs ``open3d`` (the bench/test extras) and, on Debian/Ubuntu, the system's ``libusb-1.0-0``.
"""

from __future__ import annotations

import numpy as np

from simlidar.raycast.layered import LayeredCaster, Mesh


class Open3DCaster(LayeredCaster):
    backend = "open3d"

    def _build_layer(self, meshes: list[Mesh]):
        # lazy: open3d is optional (the bench extra)
        import open3d as o3d

        scene = o3d.t.geometry.RaycastingScene()
        ids = [scene.add_triangles(o3d.core.Tensor(np.ascontiguousarray(m.vertices, dtype=np.float32)),
                                   o3d.core.Tensor(np.ascontiguousarray(m.faces, dtype=np.uint32))) for m in meshes]
        lookup = np.full(max(ids) + 2, -1, np.int32)  # Open3D geometry id -> local mesh index
        lookup[ids] = np.arange(len(ids), dtype=np.int32)
        return scene, lookup

    def _cast_layer(self, handle, origins, directions, t_far):
        # lazy: open3d is optional (the bench extra)
        import open3d as o3d

        scene, lookup = handle
        ans = scene.cast_rays(o3d.core.Tensor(np.concatenate([origins, directions], axis=1)))
        t = ans["t_hit"].numpy()
        gid = ans["geometry_ids"].numpy().astype(np.int64)
        hit = (gid < len(lookup) - 1) & (t <= t_far)  # a miss has INVALID_ID (2**32 - 1)
        local = np.where(hit, lookup[np.minimum(gid, len(lookup) - 1)], -1).astype(np.int32)
        return t, local, ans["primitive_ids"].numpy().view(np.int32)
