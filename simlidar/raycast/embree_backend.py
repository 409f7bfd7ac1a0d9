"""Ray casting through Intel Embree (``embreex``): one Embree scene per layer, single-threaded."""

from __future__ import annotations

from embreex import mesh_construction, rtcore_scene

from simlidar.raycast.layered import LayeredCaster, Mesh


class EmbreeCaster(LayeredCaster):
    """RayCaster on embreex. ``embreex`` cannot edit a committed scene, so a dynamic mesh's
    one-mesh scene is rebuilt on ``set_vertices`` (a BVH build of that mesh only)."""

    backend = "embree"

    def _build_layer(self, meshes: list[Mesh]) -> rtcore_scene.EmbreeScene:
        scene = rtcore_scene.EmbreeScene()
        for mesh in meshes:
            mesh_construction.TriangleMesh(scene, mesh.vertices, mesh.faces)
        return scene

    def _cast_layer(self, handle, origins, directions, t_far):
        out = handle.run(origins, directions, dists=t_far.copy(), output=1)
        return out["tfar"], out["geomID"], out["primID"]
