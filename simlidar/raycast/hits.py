"""The result of a ray cast and the interface every ray-casting backend implements."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np


@dataclass
class Hits:
    """First hits of N rays. Distances in metres along unit rays, in the frame of the rays.

    A miss has ``t = inf``, ``geom_id = prim_id = -1`` and zero ``uv`` and ``normal``.
    """

    t: np.ndarray  # (N,) float32 distance along the (unit) ray; np.inf for a miss
    geom_id: np.ndarray  # (N,) int32 id returned by add_mesh; -1 for a miss
    prim_id: np.ndarray  # (N,) int32 triangle index within that mesh; -1 for a miss
    uv: np.ndarray  # (N,2) float32 barycentric (u, v): p = (1-u-v) v0 + u v1 + v v2
    normal: np.ndarray  # (N,3) float32 unit cross(v1-v0, v2-v0) of the hit triangle; zeros on a miss

    @property
    def hit(self) -> np.ndarray:
        """(N,) bool: the ray hit something."""
        return self.geom_id >= 0

    @classmethod
    def misses(cls, n: int) -> "Hits":
        """N rays that hit nothing."""
        return cls(
            t=np.full(n, np.inf, np.float32),
            geom_id=np.full(n, -1, np.int32),
            prim_id=np.full(n, -1, np.int32),
            uv=np.zeros((n, 2), np.float32),
            normal=np.zeros((n, 3), np.float32),
        )


class RayCaster(Protocol):
    """A scene of named triangle meshes that casts batches of rays (see docs/RAYCAST.md)."""

    backend: str

    def add_mesh(self, name: str, vertices: np.ndarray, faces: np.ndarray, dynamic: bool = False) -> int:
        """Add a mesh (vertices (V,3) metres, faces (F,3) vertex indices); returns its geometry id."""
        ...

    def set_vertices(self, name: str, vertices: np.ndarray) -> None:
        """Replace a mesh's vertices (same count); only that mesh's acceleration structure is rebuilt."""
        ...

    def cast(
        self, origins: np.ndarray, directions: np.ndarray, t_min: float = 0.0, t_max: float = np.inf
    ) -> Hits:
        """First hit of each ray with t in [t_min, t_max]; origins (N,3) or (3,), unit directions (N,3)."""
        ...
