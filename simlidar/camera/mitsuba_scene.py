"""The Mitsuba scene one camera sees (``CameraScene``): the static meshes built once, the people's
shapes rebuilt when their meshes change and updated in place (``mi.traverse``) otherwise; the RGB
render of the ideal pinhole image and exact first hits of any rays."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, Sequence

import numpy as np

if TYPE_CHECKING:
    from simlidar.camera.render import IdealImage, PosedPerson

# Mitsuba's camera space is x left, y up, z forward (look_at); OpenCV's is x right, y down, z forward
MITSUBA_FROM_OPENCV = np.diag([-1.0, -1.0, 1.0, 1.0])


def face_colors(face_albedo: np.ndarray) -> np.ndarray:
    """(3F,) float32 grey RGB per triangle of a per-triangle albedo (F,)."""
    return np.repeat(np.asarray(face_albedo, dtype=np.float32), 3)


class CameraScene:
    """The scene of ``static_meshes`` (``simlidar.scene.model.SceneMesh``: world metres, the
    reflectivity as the diffuse albedo) under ``lights`` (Mitsuba emitter dictionaries by name),
    seen by a perspective sensor of the ``ideal`` pinhole image, integrated by ``path`` to
    ``max_depth``; people are added by the first ``update``."""

    def __init__(self, ideal: IdealImage, static_meshes: Sequence[Any], lights: dict[str, dict], max_depth: int) -> None:
        # lazy: Mitsuba loads only when it renders or casts
        import mitsuba as mi

        self._mi = mi
        self.ideal = ideal
        self._lights = lights
        self._max_depth = int(max_depth)
        self._static = []
        for i, m in enumerate(static_meshes):
            if len(m.faces):
                self._static.append((f"static_{i}", self._mesh(f"static_{i}", np.asarray(m.vertices), np.asarray(m.faces),
                                                               float(m.reflectivity))))
        self._scene = None
        self._params = None
        self._signature: tuple | None = None
        self._owner = np.zeros(1, np.int32)

    def _mesh(self, name: str, vertices: np.ndarray, faces: np.ndarray, albedo: float, face_albedo=None):
        """A Mitsuba mesh with a two-sided diffuse BSDF of ``albedo``, or per triangle ``face_albedo``
        (a ``face_color`` attribute read by a ``mesh_attribute`` texture)."""
        mi = self._mi
        props = mi.Properties()
        reflectance = ({"type": "rgb", "value": [albedo] * 3} if face_albedo is None
                       else {"type": "mesh_attribute", "name": "face_color"})
        props["bsdf"] = mi.load_dict({"type": "twosided", "bsdf": {"type": "diffuse", "reflectance": reflectance}})
        m = mi.Mesh(name, len(vertices), len(faces), props=props, has_vertex_normals=False, has_vertex_texcoords=False)
        p = mi.traverse(m)
        p["vertex_positions"] = mi.Float(np.ascontiguousarray(vertices, dtype=np.float32).ravel())
        p["faces"] = mi.UInt32(np.ascontiguousarray(faces, dtype=np.uint32).ravel())
        p.update()
        if face_albedo is not None:
            m.add_attribute("face_color", 3, mi.Float(face_colors(face_albedo)))
        return m

    def _sensor(self, world_from_camera: np.ndarray) -> dict:
        mi = self._mi
        ideal = self.ideal
        return {"type": "perspective", "fov_axis": "y", "fov": math.degrees(2 * math.atan(ideal.height / (2 * ideal.f))),
                # Mitsuba's principal point offset is a fraction of the film, from its centre; its
                # film samples have pixel centres at +0.5 where OpenCV's are at integers
                "principal_point_offset_x": (ideal.width / 2 - ideal.cx - 0.5) / ideal.width,
                "principal_point_offset_y": (ideal.height / 2 - ideal.cy - 0.5) / ideal.height,
                "near_clip": 1e-3, "far_clip": 1e6,
                "to_world": mi.ScalarTransform4f((world_from_camera @ MITSUBA_FROM_OPENCV).tolist()),
                "film": {"type": "hdrfilm", "width": ideal.width, "height": ideal.height, "rfilter": {"type": "box"},
                         "pixel_format": "rgb", "component_format": "float32"},
                "sampler": {"type": "independent", "sample_count": 1}}

    def _build(self, world_from_camera: np.ndarray, people: Sequence[PosedPerson]) -> None:
        # lazy: Mitsuba loads only when it renders or casts
        import drjit as dr

        mi = self._mi
        persons = [(f"person_{k}", self._mesh(f"person_{k}", p.vertices, p.faces, p.albedo, p.face_albedo))
                   for k, p in enumerate(people)]
        scene = {"type": "scene", "integrator": {"type": "path", "max_depth": self._max_depth},
                 "sensor": self._sensor(world_from_camera), **self._lights, **dict(self._static), **dict(persons)}
        self._scene = mi.load_dict(scene)
        self._params = mi.traverse(self._scene)
        regs = [int(dr.reinterpret_array(mi.UInt32, mi.ShapePtr(s))[0]) for _, s in self._static + persons]
        owner = np.full(max(regs, default=0) + 1, -1, np.int32)  # registry index -> -1 miss, 0 static, k + 1 person k
        for i, r in enumerate(regs):
            owner[r] = 0 if i < len(self._static) else i - len(self._static) + 1
        self._owner = owner

    @staticmethod
    def _topology(people: Sequence[PosedPerson]) -> tuple:
        return tuple((len(p.vertices), hash(p.faces.tobytes()), p.face_albedo is None) for p in people)

    def update(self, world_from_camera: np.ndarray, people: Sequence[PosedPerson]) -> None:
        """The camera at ``world_from_camera`` (4,4, OpenCV camera frame to world) and ``people`` in
        their poses: the scene rebuilt when the people's meshes differ from the last frame's,
        their vertices and albedos updated in place otherwise."""
        mi = self._mi
        sig = self._topology(people)
        if self._scene is None or sig != self._signature:
            self._build(world_from_camera, people)
            self._signature = sig
            return
        params = self._params
        params["sensor.to_world"] = mi.ScalarTransform4f((world_from_camera @ MITSUBA_FROM_OPENCV).tolist())
        for k, p in enumerate(people):
            params[f"person_{k}.vertex_positions"] = mi.Float(np.ascontiguousarray(p.vertices, dtype=np.float32).ravel())
            if p.face_albedo is None:
                params[f"person_{k}.bsdf.brdf_0.reflectance.value"] = mi.Color3f(p.albedo, p.albedo, p.albedo)
            else:
                params[f"person_{k}.face_color"] = mi.Float(face_colors(p.face_albedo))
        params.update()

    def cast(self, origin: np.ndarray, dirs: np.ndarray):
        """First hits in the scene: t (N,) float64 (inf: none), owner (N,) (-1, 0, k + 1),
        prim (N,), barycentric uv (N,2)."""
        # lazy: Mitsuba loads only when it renders or casts
        import drjit as dr

        mi = self._mi
        o = np.broadcast_to(np.asarray(origin, np.float32), dirs.shape)
        ray = mi.Ray3f(mi.Point3f(*(mi.Float(np.ascontiguousarray(c)) for c in o.T)),
                       mi.Vector3f(*(mi.Float(np.ascontiguousarray(c, dtype=np.float32)) for c in dirs.T)))
        pi = self._scene.ray_intersect_preliminary(ray, coherent=True)
        reg = dr.reinterpret_array(mi.UInt32, pi.shape)
        dr.eval(pi.t, pi.prim_index, pi.prim_uv, reg)
        reg = reg.numpy().astype(np.int64)
        owner = np.where(reg < len(self._owner), self._owner[np.minimum(reg, len(self._owner) - 1)], -1)
        t = pi.t.numpy().astype(np.float64)
        t = np.where(owner >= 0, t, np.inf)
        return t, owner, pi.prim_index.numpy().view(np.int32), np.stack([pi.prim_uv.x.numpy(), pi.prim_uv.y.numpy()], 1)

    def render_rgb(self, seed: int, spp: int) -> np.ndarray:
        """(h,w,3) float32 linear radiance of the ideal pinhole image (``mi.render``)."""
        return np.array(self._mi.render(self._scene, seed=int(seed), spp=int(spp)), dtype=np.float32)[..., :3]
