"""Ray casting against named triangle meshes: one interface, Embree, Mitsuba 3 and Open3D backends.

>>> caster = make_raycaster()                     # DEFAULT_BACKEND (mitsuba; hits finished exactly in float64)
>>> ground = caster.add_mesh("ground", V, F)      # -> 0
>>> body = caster.add_mesh("body", Vb, Fb, dynamic=True)
>>> caster.set_vertices("body", Vb_next)          # rebuilds the body only
>>> hits = caster.cast(origins, directions)       # Hits(t, geom_id, prim_id, uv, normal)

Posed meshes (many poses of one mesh, each over its own rays, one call):

>>> caster = posed_caster_for(scan)               # angular (rotating grid, fixed pose) or BVH
>>> ph = caster.cast_posed(PosedMesh.of_poses(F, [(V0, rays0), (V1, rays1)]), origins, directions)
>>> ph.ray, ph.pose, ph.t, ph.prim_id, ph.uv, ph.normal
>>> caster.cast_batch([(mesh, origins, directions, t_max), ...])  # many person-frames, on simlidar.parallel threads
"""

from simlidar.raycast.factory import DEFAULT_BACKEND, available_backends, make_raycaster
from simlidar.raycast.hits import Hits, RayCaster
from simlidar.raycast.posed import (PEOPLE_CASTERS, AngularPosedCaster, BVHPosedCaster, PosedHits, PosedMesh,
                                    PosedMeshCaster, RaySets, posed_caster_for)

__all__ = ["DEFAULT_BACKEND", "PEOPLE_CASTERS", "AngularPosedCaster", "BVHPosedCaster", "Hits", "PosedHits", "PosedMesh",
           "PosedMeshCaster", "RayCaster", "RaySets", "available_backends", "make_raycaster", "posed_caster_for"]

from simlidar.raycast import batched, clustered  # noqa: E402,F401  (their people-caster kinds register themselves)
