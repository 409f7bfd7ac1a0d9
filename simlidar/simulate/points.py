"""The point assembler: a sweep's returns as the point schema (``simlidar.point_fields``).

Each return becomes a sensor-frame point (beam origin + range x direction, float32) with its
ray's timing and ring and its labelling hit's class, instance, mesh, triangle, nearest body
vertex and SMPL part (``SweepPoints``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numba import njit

from simlidar.simulate.bodies import BodyInstance


@dataclass
class SweepPoints:
    """The returns of one sweep, sensor frame. ``time`` is seconds since the sweep's start.

    ``label`` is the semantic class (``simlidar.scene.SEMANTIC_CLASSES``), ``instance`` 0 for the
    background and 1..K for people, ``body_vertex`` the body vertex nearest the hit point (searched
    over the hit triangle's vertex ring; -1 off bodies), ``body_part`` that vertex's dominant SMPL
    skin weight (joint 0..23; -1 off bodies), ``geom_id`` the mesh id (scene meshes first, then
    people). A sensor with a beam footprint or a dual mode adds ``return_index`` and ``mixed``
    (``simlidar.point_fields.RETURN_FIELDS``).
    """

    fields: dict[str, np.ndarray]
    person_time_s: np.ndarray = field(default_factory=lambda: np.zeros(0))  # (K,) absolute time each person was scanned

    def __len__(self) -> int:
        return len(self.fields["x"])

    @property
    def xyz(self) -> np.ndarray:
        return np.stack([self.fields["x"], self.fields["y"], self.fields["z"]], axis=1)

    def __getitem__(self, key: str) -> np.ndarray:
        return self.fields[key]


@njit(cache=True, nogil=True)
def gather_points(v, src, range32, origins32, dirs32, ring, laser, column, time32, label, instance, geom, prim, part,
                   body_vertex):  # pragma: no cover (compiled)
    """The point fields of the returns (in ``POINT_FIELDS`` order, intensity left as zeros): the
    sensor-frame point beam origin + range * beam direction (float32, as numpy computes it) and
    each field gathered from its per-ray table, ``v`` (the sweep's ray) or ``src`` (the sub-ray
    hit that labels the return)."""
    m = v.shape[0]
    x, y, z = np.empty(m, np.float32), np.empty(m, np.float32), np.empty(m, np.float32)
    o_ring, o_laser, o_col = np.empty(m, np.int16), np.empty(m, np.int16), np.empty(m, np.int32)
    o_time, o_label, o_inst = np.empty(m, np.float32), np.empty(m, np.uint8), np.empty(m, np.uint16)
    o_geom, o_prim = np.empty(m, np.int32), np.empty(m, np.int32)
    o_part, o_vert = np.empty(m, np.int8), np.empty(m, np.int32)
    for i in range(m):
        r, s, d = v[i], src[i], range32[i]
        x[i] = origins32[r, 0] + d * dirs32[r, 0]
        y[i] = origins32[r, 1] + d * dirs32[r, 1]
        z[i] = origins32[r, 2] + d * dirs32[r, 2]
        o_ring[i], o_laser[i], o_col[i], o_time[i] = ring[r], laser[r], column[r], time32[r]
        o_label[i], o_inst[i], o_geom[i], o_prim[i] = label[s], instance[s], geom[s], prim[s]
        o_part[i], o_vert[i] = part[s], body_vertex[s]
    return (x, y, z, range32, np.zeros(m, np.float32), o_ring, o_laser, o_col, o_time, o_label, o_inst, o_geom,
            o_prim, o_part, o_vert)


def nearest_vertex(body: BodyInstance, key_verts: np.ndarray, key: np.ndarray, alpha: np.ndarray,
                    faces_hit: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Body vertex nearest each hit point: searched over the hit triangle's vertex ring
    (``body.face_ring``), or over its three corners when no ring is given, in the pose the hit
    was cast against: (1 - alpha) key_verts[key] + alpha key_verts[key + 1] (the first of equally
    near ones)."""
    cand = body.faces[faces_hit] if body.face_ring is None else body.face_ring[faces_hit]
    k1 = np.minimum(key + 1, len(key_verts) - 1)
    return _nearest_in_ring(np.ascontiguousarray(cand), np.asarray(key, np.int64), np.asarray(k1, np.int64),
                            np.asarray(alpha, np.float64), np.ascontiguousarray(key_verts, dtype=np.float64),
                            np.ascontiguousarray(points, dtype=np.float64))


@njit(cache=True, nogil=True)
def _nearest_in_ring(cand, key, k1, alpha, key_verts, points):  # pragma: no cover (compiled)
    out = np.empty(cand.shape[0], dtype=np.int64)
    for h in range(cand.shape[0]):
        a, best, arg = alpha[h], np.inf, cand[h, 0]
        for j in range(cand.shape[1]):
            v = cand[h, j]
            if v < 0:
                continue
            d2 = 0.0
            for c in range(3):
                x = (1.0 - a) * key_verts[key[h], v, c] + a * key_verts[k1[h], v, c] - points[h, c]
                d2 += x * x
            d = np.sqrt(d2)  # compared as distances (two squared distances may round to one distance)
            if d < best:
                best, arg = d, v
        out[h] = arg
    return out
