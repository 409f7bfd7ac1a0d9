"""RGB, depth, instance and SMPL-part images of a scene with people, rendered with Mitsuba 3.

``CameraRenderer(camera, static_meshes)`` builds the Mitsuba scene once (``CameraScene`` in
``simlidar.camera.mitsuba_scene``; plain plugin dictionaries: ``twosided`` ``diffuse`` BSDFs whose
albedo is the LiDAR reflectivity, a ``constant`` sky and a ``directional`` sun, a ``perspective``
sensor, the ``path`` integrator); the labels are ``simlidar.camera.labels``'s; ``render`` then
updates only the camera pose and the people's vertices (``mi.traverse``) when the people keep
their meshes, and rebuilds the people's shapes otherwise. ``render_frame`` is the one-call form.

What one frame holds (``CameraFrame``; docs/CAMERA.md):

- ``rgb`` (H,W,3) uint8 sRGB: ``mi.render(scene, seed, spp)`` of an ideal pinhole image (box pixel
  filter), resampled bilinearly (in linear radiance) into the distorted image at each distorted
  pixel centre mapped through ``undistort_pixels``; without distortion and with fx == fy the
  render is the image itself.
- ``depth`` (H,W) float32 metres along the camera's z axis (not the ray length), ``inf`` where the
  ray hits nothing; ``instance`` (H,W) uint16, 0 for background and static meshes, person k
  (``PosedPerson.instance_id`` = k) is k + 1; ``part`` (H,W) uint8, SMPL part index + 1 of the
  person surface seen, 0 elsewhere. These three are exact: one ray through the centre of each
  distorted pixel (lens distortion undone), cast in the same Mitsuba scene, not sampled.
- ``joints_uv`` (P,24,2) float32 distorted pixels of the 24 SMPL joints (``project``; NaN for a
  joint behind the camera) and ``joints_visible`` (P,24) bool: the joint lies in front of the
  camera and inside the image (``in_image``), and the first surface that the straight ray from the
  camera centre to the joint meets is either beyond the joint (nothing in front of it) or the
  person's own skin over the joint: a triangle of this person, hit before the joint, whose SMPL
  part (``hit_parts``, as in ``part``) is the joint's own part, its parent's or one of its
  children's (distances within 2 mm + 1e-5 x the distance). Anything else met first hides the
  joint: the scene, another person, or another part of the same body (a crossed arm, the torso in
  front of the far elbow).
- ``boxes`` (P,4) float32 amodal boxes x0, y0, x1, y1 (pixels, OpenCV centres): the extent of the
  person's projected mesh vertices that lie in front of the camera, clipped to the image
  [-0.5, W-0.5] x [-0.5, H-0.5]; NaN when the person is out of view. With lens distortion, a vertex
  outside the field the image covers extends the box to the image edge on its side (the
  distortion polynomial is not used beyond its calibrated field). ``visible_boxes`` (P,4) the
  extent of the person's instance mask (pixel edges), NaN when no pixel shows the person.

Fixed ``spp`` and ``seed`` give byte-identical images on one machine and Mitsuba variant.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np
import torch

from simlidar.camera.labels import NUM_JOINTS, hit_parts, person_labels
from simlidar.camera.mitsuba_scene import CameraScene
from simlidar.camera.model import Camera, pixel_rays
from simlidar.errors import fail
from simlidar.raycast.mitsuba_backend import choose_variant


@dataclass(frozen=True, eq=False)
class PosedPerson:
    """One posed person for a camera frame, z-up world, metres.

    ``vertices`` (V,3) and ``faces`` (F,3) of the surface seen; ``joints`` (24,3) the SMPL joints;
    exactly one of ``vertex_parts`` (V,) or ``face_parts`` (F,), the SMPL part (joint index 0..23)
    of each vertex or triangle (a pixel on a triangle takes the part of the triangle or of the
    triangle's vertex nearest the hit); ``instance_id`` k >= 0 (the instance image shows k + 1);
    ``albedo`` in [0, 1], the diffuse albedo of the whole person (its LiDAR reflectivity), or
    ``face_albedo`` (F,) one per triangle (a clothed person: each garment's reflectivity, as the
    LiDAR sees it; ``BodyInstance.face_reflectivity``).
    """

    vertices: np.ndarray
    faces: np.ndarray
    joints: np.ndarray
    instance_id: int
    vertex_parts: np.ndarray | None = None
    face_parts: np.ndarray | None = None
    albedo: float = 0.5
    face_albedo: np.ndarray | None = None

    def __post_init__(self) -> None:
        src = f"person {self.instance_id!r}"
        if isinstance(self.instance_id, bool) or not isinstance(self.instance_id, (int, np.integer)) \
                or not 0 <= self.instance_id < 65535:
            raise fail(src, "instance_id", "an integer in [0, 65534] (the instance image holds instance_id + 1 as uint16)")
        object.__setattr__(self, "instance_id", int(self.instance_id))
        v = np.asarray(self.vertices, dtype=np.float64)
        if v.ndim != 2 or v.shape[1] != 3 or not np.all(np.isfinite(v)):
            raise fail(src, "vertices", f"a finite (V,3) array, got shape {v.shape}")
        f = np.asarray(self.faces)
        if f.ndim != 2 or f.shape[1] != 3 or not np.issubdtype(f.dtype, np.integer) \
                or (f.size and (f.min() < 0 or f.max() >= len(v))):
            raise fail(src, "faces", f"an integer (F,3) array of vertex indices below {len(v)}")
        j = np.asarray(self.joints, dtype=np.float64)
        if j.shape != (NUM_JOINTS, 3) or not np.all(np.isfinite(j)):
            raise fail(src, "joints", f"a finite (24,3) array of the SMPL joints, got shape {j.shape}")
        if (self.vertex_parts is None) == (self.face_parts is None):
            raise fail(src, "vertex_parts/face_parts", "exactly one of the two")
        name, n = ("vertex_parts", len(v)) if self.face_parts is None else ("face_parts", len(f))
        parts = np.asarray(getattr(self, name))
        if parts.shape != (n,) or not np.issubdtype(parts.dtype, np.integer) \
                or (n and (parts.min() < 0 or parts.max() >= NUM_JOINTS)):
            raise fail(src, name, f"({n},) integer SMPL part indices in [0, 23]")
        if not 0.0 <= float(self.albedo) <= 1.0:
            raise fail(src, "albedo", f"a number in [0, 1], got {self.albedo!r}")
        if self.face_albedo is not None:
            fa = np.asarray(self.face_albedo, dtype=np.float64)
            if fa.shape != (len(f),) or not np.all((fa >= 0.0) & (fa <= 1.0)):
                raise fail(src, "face_albedo", f"({len(f)},) numbers in [0, 1], one per triangle")
            object.__setattr__(self, "face_albedo", fa)
        object.__setattr__(self, "vertices", v)
        object.__setattr__(self, "faces", f.astype(np.int32))
        object.__setattr__(self, "joints", j)
        object.__setattr__(self, name, parts.astype(np.int16))
        object.__setattr__(self, "albedo", float(self.albedo))

    @classmethod
    def from_body(cls, body, pose: np.ndarray, betas: np.ndarray | None = None, trans: np.ndarray | None = None, *,
                  instance_id: int, albedo: float = 0.5) -> "PosedPerson":
        """A person posed by a ``simlidar.body.BodyModel``: ``pose`` (72,) axis-angle (root first,
        carrying the y-up body into the z-up world as AMASS does), ``betas``, ``trans`` (3,) m."""
        with torch.no_grad():
            out = body(np.asarray(pose, np.float64)[None], None if betas is None else np.asarray(betas, np.float64)[None],
                       None if trans is None else np.asarray(trans, np.float64)[None])
        return cls(out.vertices[0].double().numpy(), body.faces_np, out.joints[0].double().numpy(), instance_id,
                   vertex_parts=body.vertex_parts.cpu().numpy(), albedo=albedo)


@dataclass
class CameraFrame:
    """One rendered camera frame (the module docstring defines every field)."""

    rgb: np.ndarray             # (H,W,3) uint8 sRGB
    depth: np.ndarray           # (H,W) float32 metres along the camera z axis; inf: nothing
    instance: np.ndarray        # (H,W) uint16: 0 background/static, person k -> k + 1
    part: np.ndarray            # (H,W) uint8: SMPL part + 1 of the person seen, 0 elsewhere
    joints_uv: np.ndarray       # (P,24,2) float32 distorted pixels (NaN behind the camera)
    joints_visible: np.ndarray  # (P,24) bool
    boxes: np.ndarray           # (P,4) float32 amodal x0, y0, x1, y1 (projected vertices, clipped); NaN: out of view
    visible_boxes: np.ndarray   # (P,4) float32 extent of the instance mask; NaN: not seen
    instance_ids: np.ndarray    # (P,) int32 PosedPerson.instance_id, in the order of the people given
    world_from_camera: np.ndarray  # (4,4) float64, camera frame (x right, y down, z forward) -> world
    camera: Camera
    spp: int
    seed: int


@dataclass
class IdealImage:
    """The pinhole image Mitsuba renders: focal ``f``, principal point (cx, cy), size, in pixels;
    ``sample_uv`` (H,W,2) where each distorted pixel centre lies in it (None: it is the image)."""

    f: float
    cx: float
    cy: float
    width: int
    height: int
    sample_uv: np.ndarray | None


def _ideal_image(camera: Camera, rays_xy: np.ndarray, max_scale: float = 4.0) -> IdealImage:
    if not camera.has_distortion and camera.fx == camera.fy:
        return IdealImage(camera.fx, camera.cx, camera.cy, camera.width, camera.height, None)
    xy = rays_xy.reshape(-1, 2)
    ok = np.all(np.isfinite(xy), axis=1)
    lo, hi = xy[ok].min(0), xy[ok].max(0)
    f = max(camera.fx, camera.fy)
    span = hi - lo
    # cap the ideal image at max_scale x the camera's size (a wide lens lowers the resolution, not the coverage)
    f = min(f, (max_scale * camera.width - 3) / max(span[0], 1e-12), (max_scale * camera.height - 3) / max(span[1], 1e-12))
    cx, cy = 1.0 - f * lo[0], 1.0 - f * lo[1]
    width, height = int(math.ceil(f * span[0])) + 3, int(math.ceil(f * span[1])) + 3
    sample = np.where(ok[:, None], np.stack([f * xy[:, 0] + cx, f * xy[:, 1] + cy], 1), np.nan)
    return IdealImage(f, cx, cy, width, height, sample.reshape(camera.height, camera.width, 2))


def renders_images() -> bool:
    """Whether Mitsuba can render here: a CUDA variant, or Dr.Jit's LLVM backend on LLVM >= 16
    (LLVM 15 aborts the process compiling a render kernel, on fminimum)."""
    # lazy: Mitsuba loads only when it renders or casts
    import drjit as dr

    return not choose_variant().startswith("llvm") or tuple(dr.detail.llvm_version()) >= (16,)


def _check_backend() -> None:
    if not renders_images():
        # lazy: Mitsuba loads only when it renders or casts
        import drjit as dr

        version = ".".join(map(str, dr.detail.llvm_version()))
        raise fail("Dr.Jit LLVM backend", None,
                   f"LLVM {version} cannot compile Mitsuba's renderer (it aborts on fminimum); "
                   "install libLLVM 16 or newer (Debian: libllvm19) and point DRJIT_LIBLLVM_PATH at it")


def _srgb8(linear: np.ndarray) -> np.ndarray:
    """Linear RGB -> 8-bit sRGB (IEC 61966-2-1 transfer function), rounded, clipped."""
    x = np.clip(np.nan_to_num(np.asarray(linear, np.float32), nan=0.0, posinf=1.0), 0.0, 1.0)
    s = np.where(x <= np.float32(0.0031308), np.float32(12.92) * x,
                 np.float32(1.055) * np.power(x, np.float32(1 / 2.4)) - np.float32(0.055))
    return np.round(s * np.float32(255.0)).astype(np.uint8)


class _Bilinear:
    """Bilinear sampling of an (h,w,C) image at fixed continuous pixel coordinates ``uv`` (H,W,2)
    (pixel centres at integers); outside or NaN -> 0. The indices and weights are computed once."""

    def __init__(self, uv: np.ndarray, h: int, w: int) -> None:
        u, v = uv[..., 0].ravel(), uv[..., 1].ravel()
        ok = np.isfinite(u) & np.isfinite(v) & (u >= 0) & (u <= w - 1) & (v >= 0) & (v <= h - 1)
        u, v = np.where(ok, u, 0.0), np.where(ok, v, 0.0)
        u0 = np.clip(np.floor(u).astype(np.int64), 0, max(w - 2, 0))
        v0 = np.clip(np.floor(v).astype(np.int64), 0, max(h - 2, 0))
        u1, v1 = np.minimum(u0 + 1, w - 1), np.minimum(v0 + 1, h - 1)
        a, b = u - u0, v - v0
        self.index = np.stack([v0 * w + u0, v0 * w + u1, v1 * w + u0, v1 * w + u1])
        self.weight = (np.stack([(1 - a) * (1 - b), a * (1 - b), (1 - a) * b, a * b]) * ok).astype(np.float32)
        self.shape = uv.shape[:2]

    def __call__(self, img: np.ndarray) -> np.ndarray:
        flat = img.reshape(-1, img.shape[-1])
        out = sum(flat[i] * w[:, None] for i, w in zip(self.index, self.weight))
        return out.reshape(*self.shape, img.shape[-1])


class CameraRenderer:
    """Renders ``CameraFrame``s of one camera in a scene of static meshes and moving people.

    ``camera``: the ``Camera``; ``static_meshes``: ``simlidar.scene.model.SceneMesh`` (vertices
    world metres, faces, reflectivity as the diffuse albedo), built into the Mitsuba scene once.
    Lighting: a constant sky of ``sky_radiance`` (linear RGB radiance) and a sun of
    ``sun_irradiance`` (linear RGB irradiance) from elevation / azimuth (radians, world frame,
    azimuth 0 on +x, counter-clockwise); ``max_depth`` the path length (2: direct light only).
    """

    def __init__(self, camera: Camera, static_meshes: Sequence[Any] = (), *,
                 sky_radiance: tuple[float, float, float] = (0.45, 0.55, 0.75),
                 sun_irradiance: tuple[float, float, float] = (2.6, 2.5, 2.3),
                 sun_elevation_rad: float = math.radians(50.0), sun_azimuth_rad: float = math.radians(200.0),
                 max_depth: int = 3) -> None:
        self.camera = camera
        self.variant = choose_variant()
        _check_backend()
        rays = pixel_rays(camera)                                   # (H,W,3) unit, camera frame
        self._ray_ok = np.all(np.isfinite(rays), axis=-1).reshape(-1)
        self._rays = np.where(self._ray_ok[:, None], rays.reshape(-1, 3), [0.0, 0.0, 1.0])
        self.ideal = _ideal_image(camera, rays[..., :2] / rays[..., 2:3])
        self._resample = None if self.ideal.sample_uv is None else \
            _Bilinear(self.ideal.sample_uv, self.ideal.height, self.ideal.width)
        ok_xy = self._rays[self._ray_ok, :2] / self._rays[self._ray_ok, 2:3]
        margin = 2.0 / max(camera.fx, camera.fy)  # the normalized field the image covers (amodal boxes)
        self._field = (ok_xy.min(0) - margin, ok_xy.max(0) + margin)
        ce, se = math.cos(sun_elevation_rad), math.sin(sun_elevation_rad)
        to_sun = np.array([ce * math.cos(sun_azimuth_rad), ce * math.sin(sun_azimuth_rad), se])
        lights = {
            "sky": {"type": "constant", "radiance": {"type": "rgb", "value": [float(c) for c in sky_radiance]}},
            "sun": {"type": "directional", "direction": (-to_sun).tolist(),
                    "irradiance": {"type": "rgb", "value": [float(c) for c in sun_irradiance]}},
        }
        self.scene = CameraScene(self.ideal, static_meshes, lights, max_depth)

    def render(self, world_from_camera: np.ndarray, people: Sequence[PosedPerson] = (), *, spp: int,
               seed: int) -> CameraFrame:
        """Render one frame. ``world_from_camera`` (4,4): camera frame (OpenCV: x right, y down,
        z forward) -> z-up world, metres (``simlidar.camera.world_from_camera`` from a LiDAR pose);
        ``people``: ``PosedPerson``s with distinct ``instance_id``; ``spp`` samples per pixel of the
        RGB render, ``seed`` its sampler seed."""
        if choose_variant() != self.variant:
            raise fail("CameraRenderer", "variant", f"the Mitsuba variant it was built with ({self.variant})")
        cam = self.camera
        T = np.array(world_from_camera, dtype=np.float64)
        if T.shape != (4, 4) or not np.all(np.isfinite(T)) or not np.allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-4) \
                or np.linalg.det(T[:3, :3]) < 0:
            raise fail("render", "world_from_camera", "a (4,4) rigid transform (orthonormal rotation, no scale)")
        u_, _, vt_ = np.linalg.svd(T[:3, :3])  # exactly orthonormal (published extrinsics are good to ~1e-6)
        T[:3, :3] = u_ @ vt_
        if isinstance(spp, bool) or int(spp) != spp or spp < 1:
            raise fail("render", "spp", f"a positive integer, got {spp!r}")
        people = list(people)
        ids = [p.instance_id for p in people]
        if len(set(ids)) != len(ids):
            raise fail("render", "people", f"distinct instance_id values, got {ids}")
        self.scene.update(T, people)

        # RGB: the ideal pinhole render, resampled into the distorted image
        img = self.scene.render_rgb(seed, spp)
        if self._resample is not None:
            img = self._resample(img)
        rgb = _srgb8(img)

        # labels: one exact ray per distorted pixel centre
        R, c = T[:3, :3], T[:3, 3]
        t, owner, prim, uv = self.scene.cast(c, self._rays @ R.T)
        t = np.where(self._ray_ok, t, np.inf)
        owner = np.where(self._ray_ok & np.isfinite(t), owner, -1)
        depth = (t * self._rays[:, 2]).astype(np.float32)
        instance = np.zeros(len(t), np.uint16)
        part = np.zeros(len(t), np.uint8)
        for k, p in enumerate(people):
            sel = owner == k + 1
            if not sel.any():
                continue
            instance[sel] = p.instance_id + 1
            part[sel] = hit_parts(p, prim[sel], uv[sel]) + 1
        H, W = cam.height, cam.width
        instance, part, depth = instance.reshape(H, W), part.reshape(H, W), depth.reshape(H, W)

        joints_uv, visible, boxes, vboxes = person_labels(cam, self._field, self.scene.cast, T, people, instance)
        return CameraFrame(rgb=rgb, depth=depth, instance=instance, part=part, joints_uv=joints_uv,
                           joints_visible=visible, boxes=boxes, visible_boxes=vboxes,
                           instance_ids=np.array(ids, np.int32), world_from_camera=T, camera=cam,
                           spp=int(spp), seed=int(seed))



def render_frame(camera: Camera, world_from_camera: np.ndarray, static_meshes: Sequence[Any],
                 people: Sequence[PosedPerson], *, spp: int, seed: int, **lighting: Any) -> CameraFrame:
    """One frame in one call (builds a ``CameraRenderer``; keep one for a sequence)."""
    return CameraRenderer(camera, static_meshes, **lighting).render(world_from_camera, people, spp=spp, seed=seed)
