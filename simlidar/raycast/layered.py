"""Backend-independent part of a caster: meshes, ids, input checks, layers and hit merging.

Meshes live in *layers*, each one backend acceleration structure: one layer holds every static
mesh, and each dynamic mesh has a layer of its own, so replacing a body's vertices rebuilds only
that body's structure. A cast runs through the layers, each limited to the nearest hit found so
far, and keeps the closest hit. Backends implement ``_build_layer``, ``_update_layer`` and
``_cast_layer`` on float32 arrays; they decide which triangle each ray hits, and the hit's
distance and barycentrics are then recomputed exactly in float64 (``simlidar.raycast.exact``),
so that backends finding the same triangle return the same bytes.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from simlidar.errors import fail
from simlidar.raycast.exact import finish_hits, merge_layer
from simlidar.raycast.hits import Hits


@dataclass
class Mesh:
    """One named triangle mesh: vertices (V,3) float32 metres, faces (F,3) int32."""

    name: str
    geom_id: int
    vertices: np.ndarray
    faces: np.ndarray
    dynamic: bool
    face_normals: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        self.face_normals = unit_face_normals(self.vertices, self.faces)


@dataclass
class Layer:
    """Meshes sharing one backend structure; ``handle`` is the backend's object for it."""

    meshes: list[Mesh]
    handle: Any = None

    @property
    def geom_ids(self) -> np.ndarray:
        """Local mesh index -> geometry id, with -1 last so that index -1 (a miss) maps to -1."""
        return np.array([m.geom_id for m in self.meshes] + [-1], np.int32)


def unit_face_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(F,3) float32 unit cross(v1-v0, v2-v0) per face; zeros for degenerate faces."""
    v0, v1, v2 = (vertices[faces[:, k]] for k in range(3))
    n = np.cross(v1 - v0, v2 - v0)
    length = np.linalg.norm(n, axis=1, keepdims=True)
    return np.divide(n, length, out=np.zeros_like(n), where=length > 0).astype(np.float32)


def as_vertices(source: str, vertices: np.ndarray) -> np.ndarray:
    v = np.asarray(vertices)
    if v.ndim != 2 or v.shape[1] != 3 or v.shape[0] < 3:
        raise fail(source, "vertices", f"an array of shape (V>=3, 3), got shape {v.shape}")
    v = np.ascontiguousarray(v, dtype=np.float32)
    if not np.isfinite(v).all():
        raise fail(source, "vertices", "finite coordinates (found NaN or inf)")
    return v


def as_faces(source: str, faces: np.ndarray, n_vertices: int) -> np.ndarray:
    f = np.asarray(faces)
    if f.ndim != 2 or f.shape[1] != 3 or f.shape[0] < 1 or not np.issubdtype(f.dtype, np.integer):
        raise fail(source, "faces", f"an integer array of shape (F>=1, 3), got {f.dtype} {f.shape}")
    if f.min() < 0 or f.max() >= n_vertices:
        raise fail(source, "faces", f"vertex indices in [0, {n_vertices}), got [{f.min()}, {f.max()}]")
    return np.ascontiguousarray(f, dtype=np.int32)


def as_rays(origins: np.ndarray, directions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Float32 contiguous (N,3) origins and directions; (3,) origins are broadcast."""
    d = np.asarray(directions)
    if d.ndim != 2 or d.shape[1] != 3:
        raise fail("cast", "directions", f"an array of shape (N, 3), got shape {d.shape}")
    o = np.asarray(origins)
    if o.shape == (3,):
        o = np.broadcast_to(o, d.shape)
    if o.shape != d.shape:
        raise fail("cast", "origins", f"shape (3,) or {d.shape} like directions, got {o.shape}")
    return np.ascontiguousarray(o, dtype=np.float32), np.ascontiguousarray(d, dtype=np.float32)


class LayeredCaster:
    """Shared implementation of the RayCaster interface; subclasses supply the backend."""

    backend = "abstract"

    def __init__(self) -> None:
        self._meshes: dict[str, Mesh] = {}
        self._static = Layer([])
        self._dynamic: dict[str, Layer] = {}
        self._static_dirty = False
        self._normal_table: np.ndarray | None = None
        self._face_offset = np.zeros(1, np.int64)
        self._exact_table: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None  # vertices, faces, vertex starts

    # --- public interface -------------------------------------------------------------------
    def add_mesh(self, name: str, vertices: np.ndarray, faces: np.ndarray, dynamic: bool = False) -> int:
        """Add a mesh; returns its geometry id (0, 1, 2, ... in call order, in every backend)."""
        source = f"mesh {name!r}"
        if name in self._meshes:
            raise fail(source, "name", "a name not used by another mesh of this caster")
        v = as_vertices(source, vertices)
        mesh = Mesh(name, len(self._meshes), v, as_faces(source, faces, len(v)), bool(dynamic))
        self._meshes[name] = mesh
        self._exact_table = None
        if mesh.dynamic:
            self._dynamic[name] = Layer([mesh], self._build_layer([mesh]))
        else:
            self._static.meshes.append(mesh)
            self._static_dirty = True
        self._normal_table = None
        return mesh.geom_id

    def set_vertices(self, name: str, vertices: np.ndarray) -> None:
        """Replace the vertices of mesh ``name`` (same count and faces), in metres.

        A dynamic mesh's own structure is rebuilt; calling this on a static mesh rebuilds the
        static layer at the next cast.
        """
        if name not in self._meshes:
            raise fail(f"mesh {name!r}", "name", f"one of the meshes added: {sorted(self._meshes)}")
        mesh = self._meshes[name]
        v = as_vertices(f"mesh {name!r}", vertices)
        if v.shape != mesh.vertices.shape:
            raise fail(f"mesh {name!r}", "vertices", f"shape {mesh.vertices.shape} as added, got {v.shape}")
        mesh.vertices = v
        mesh.face_normals = unit_face_normals(v, mesh.faces)
        self._normal_table = None
        if self._exact_table is not None:  # that mesh's rows of the exact-hit table, in place
            start = self._exact_table[2][mesh.geom_id]
            self._exact_table[0][start : start + len(v)] = v
        if mesh.dynamic:
            layer = self._dynamic[name]
            layer.handle = self._update_layer(layer.handle, mesh)
        else:
            self._static_dirty = True

    def cast(
        self, origins: np.ndarray, directions: np.ndarray, t_min: float = 0.0, t_max: float = np.inf
    ) -> Hits:
        """First hit of each ray with distance in [t_min, t_max] (metres, unit directions).

        origins (N,3) or (3,), directions (N,3); any float dtype (cast to float32).
        """
        o, d = as_rays(origins, directions)
        exact_o, exact_d = np.asarray(origins), np.asarray(directions)  # as given (float64 stays float64)
        if not (t_min >= 0.0 and t_max > t_min):
            raise fail("cast", "t_min/t_max", f"0 <= t_min < t_max, got t_min={t_min}, t_max={t_max}")
        n = len(d)
        layers = self._layers()
        if n == 0 or not layers:
            return Hits.misses(n)
        if t_min > 0.0:
            o = (o + np.float32(t_min) * d).astype(np.float32)
        best = np.full(n, np.float32(t_max - t_min), np.float32)
        geom = np.full(n, -1, np.int32)
        prim = np.full(n, -1, np.int32)
        for layer in layers:
            t, local, p = self._cast_layer(layer.handle, o, d, best)
            merge_layer(best, geom, prim, np.asarray(t, np.float32), np.asarray(local, np.int32), np.asarray(p, np.int32),
                        layer.geom_ids)
        # the backend chose the triangle; the distance and (u, v) are recomputed exactly
        t_hit, uv, normal = finish_hits(exact_o, exact_d, *self._tables(), geom, prim, best + np.float32(t_min))
        return Hits(t=t_hit, geom_id=geom, prim_id=prim, uv=uv, normal=normal)

    # --- internals ----------------------------------------------------------------------------
    def _layers(self) -> list[Layer]:
        if self._static_dirty:
            self._static.handle = self._build_layer(self._static.meshes)
            self._static_dirty = False
        static = [self._static] if self._static.meshes else []
        return static + list(self._dynamic.values())

    def _tables(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Every mesh in one table, as ``finish_hits`` reads them: float32 vertices (V,3), faces
        (F,3) indexed by ``face_offset[geom] + triangle``, unit face normals (F,3) and
        ``face_offset`` (meshes + 1,). Rebuilt when a mesh is added; ``set_vertices`` updates
        its mesh's vertex rows in place and the normals."""
        meshes = list(self._meshes.values())
        if self._exact_table is None:
            starts = np.cumsum([0] + [len(m.vertices) for m in meshes])
            verts = np.concatenate([m.vertices for m in meshes])
            faces = np.concatenate([m.faces.astype(np.int64) + s for m, s in zip(meshes, starts)])
            self._exact_table = (verts, faces, starts)
        if self._normal_table is None:
            self._normal_table = np.concatenate([m.face_normals for m in meshes])
            self._face_offset = np.cumsum([0] + [len(m.faces) for m in meshes])
        return self._exact_table[0], self._exact_table[1], self._normal_table, self._face_offset

    def _build_layer(self, meshes: list[Mesh]) -> Any:
        """Backend structure holding ``meshes`` (local index = position in the list)."""
        raise NotImplementedError

    def _update_layer(self, handle: Any, mesh: Mesh) -> Any:
        """Structure for a one-mesh layer after ``mesh.vertices`` changed (default: rebuild)."""
        return self._build_layer([mesh])

    def _cast_layer(
        self, handle: Any, origins: np.ndarray, directions: np.ndarray, t_far: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(t, local mesh index or -1, prim) for float32 rays limited to t < t_far (the exact
        finish recomputes t and the barycentrics; t only orders the layers' hits)."""
        raise NotImplementedError
