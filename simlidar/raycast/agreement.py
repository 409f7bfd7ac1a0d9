"""Cross-check of the backends: cast the same rays into the same meshes with each and compare."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable

import numpy as np

from simlidar.raycast.factory import make_raycaster
from simlidar.raycast.hits import Hits


@dataclass
class Agreement:
    """How two backends' hits differ. ``prim_mismatch`` ignores hits within ``edge_margin`` of a
    triangle edge (in barycentric units), where either neighbour is a correct answer."""

    rays: int
    hits: int
    geom_mismatch: int
    prim_mismatch: int
    max_t_error: float  # metres, over rays both backends hit

    def ok(self, t_tol: float = 1e-4) -> bool:
        return self.geom_mismatch == 0 and self.prim_mismatch == 0 and self.max_t_error <= t_tol


def cast_with(
    backend: str,
    meshes: Iterable[tuple[str, np.ndarray, np.ndarray]],
    origins: np.ndarray,
    directions: np.ndarray,
    dynamic: Iterable[str] = (),
) -> Hits:
    """Build a caster of ``backend`` holding ``meshes`` (name, vertices, faces) and cast once."""
    dynamic = set(dynamic)
    caster = make_raycaster(backend)
    for name, vertices, faces in meshes:
        caster.add_mesh(name, vertices, faces, dynamic=name in dynamic)
    return caster.cast(origins, directions)


def compare_hits(a: Hits, b: Hits, edge_margin: float = 1e-3) -> Agreement:
    """Compare two casts of the same rays (``a`` decides which hits lie near an edge)."""
    both = (a.geom_id >= 0) & (b.geom_id >= 0)
    u, v = a.uv[:, 0], a.uv[:, 1]
    inside = np.minimum(np.minimum(u, v), 1 - u - v) > edge_margin
    t_err = np.abs(a.t[both].astype(np.float64) - b.t[both])
    return Agreement(
        rays=len(a.t),
        hits=int(both.sum()),
        geom_mismatch=int((a.geom_id != b.geom_id).sum()),
        prim_mismatch=int(((a.prim_id != b.prim_id) & both & inside).sum()),
        max_t_error=float(t_err.max()) if t_err.size else 0.0,
    )
