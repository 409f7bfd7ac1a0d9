"""A person as the simulator casts it: the posed-mesh functions, topology and labels of one body.

``BodyInstance`` is what a sweep needs of a person (``simlidar.simulate.people.Person.instance``
builds it from a body model and a motion): vertices at any absolute time, world metres; the
faces; the SMPL part of each vertex; reflectivity (per triangle when clothed).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
from scipy import sparse


@dataclass
class BodyInstance:
    """A person to cast. ``pose_fn(times_s) -> vertices (len(times),V,3)``, world metres, at
    absolute times; ``root_fn(times_s) -> (len(times),3)`` the root translation (cheap: no
    skinning, used to bound the motion within a sweep); ``faces`` (F,3); ``vertex_parts`` (V,)
    dominant SMPL joint per vertex. A clothed person (``simlidar.body.clothing``) adds
    ``face_reflectivity`` (F,) (else ``reflectivity`` everywhere) and ``vertex_body`` (V,), the
    body vertex each mesh vertex labels its hits with (else the vertex itself)."""

    pose_fn: Callable[[np.ndarray], np.ndarray]
    root_fn: Callable[[np.ndarray], np.ndarray]
    faces: np.ndarray
    vertex_parts: np.ndarray
    reflectivity: float = 0.5
    face_ring: np.ndarray | None = None  # (F,R) vertices near each triangle (-1 padded), see face_rings()
    joints_fn: Callable[[np.ndarray], np.ndarray] | None = None  # times -> (N,J,3) joints (forward kinematics only)
    reach_m: float = 0.0  # no vertex is farther than this from its nearest joint (bounds the mesh by its joints)
    cast: bool = True  # False: not seen by this sensor (the wearer of an attached sensor)
    face_reflectivity: np.ndarray | None = None  # (F,) float32 per-triangle reflectivity (clothing)
    vertex_body: np.ndarray | None = None        # (V,) int32 body vertex of each mesh vertex (clothing proxies)


def face_rings(faces: np.ndarray, n_vertices: int) -> np.ndarray:
    """(F,R) int32: for each triangle, the vertices of every triangle sharing a vertex with it
    (padded with -1). The body vertex nearest a hit point lies in this ring of the hit triangle."""
    nf = len(faces)
    inc = sparse.csr_matrix((np.ones(3 * nf, dtype=np.int32), (np.repeat(np.arange(nf), 3), faces.ravel())),
                            shape=(nf, n_vertices))
    ring = ((inc @ inc.T) @ inc).tocsr()
    ring.sort_indices()
    counts = np.diff(ring.indptr)
    out = np.full((nf, counts.max()), -1, dtype=np.int32)
    cols = np.arange(len(ring.indices)) - np.repeat(ring.indptr[:-1], counts)
    out[np.repeat(np.arange(nf), counts), cols] = ring.indices
    return out
