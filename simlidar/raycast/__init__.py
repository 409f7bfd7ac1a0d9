"""Ray casting against named triangle meshes: one interface, Embree and Mitsuba 3 backends.

>>> caster = make_raycaster()                     # DEFAULT_BACKEND (embree)
>>> ground = caster.add_mesh("ground", V, F)      # -> 0
>>> body = caster.add_mesh("body", Vb, Fb, dynamic=True)
>>> caster.set_vertices("body", Vb_next)          # rebuilds the body only
>>> hits = caster.cast(origins, directions)       # Hits(t, geom_id, prim_id, uv, normal)
"""

from simlidar.raycast.factory import DEFAULT_BACKEND, available_backends, make_raycaster
from simlidar.raycast.hits import Hits, RayCaster

__all__ = ["DEFAULT_BACKEND", "Hits", "RayCaster", "available_backends", "make_raycaster"]
