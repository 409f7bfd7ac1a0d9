"""Ray casting through Mitsuba 3 / Dr.Jit: ``Scene.ray_intersect_preliminary`` on all cores
(``llvm_ad_rgb``) or on the GPU (``cuda_ad_rgb``), one Mitsuba scene per layer."""

from __future__ import annotations

import glob
import os
import re
import sys
from dataclasses import dataclass

import numpy as np

from simlidar.raycast.layered import LayeredCaster, Mesh


def prefer_newest_llvm() -> str | None:
    """Point Dr.Jit at the newest system libLLVM (``DRJIT_LIBLLVM_PATH``) before it first loads,
    unless the user set the variable: Dr.Jit takes the first one it finds, and LLVM 15 (Debian
    12's default) casts rays but aborts the process compiling Mitsuba's render kernels (camera
    images; ``simlidar.camera``). Returns the library used, None when Dr.Jit picks."""
    if "DRJIT_LIBLLVM_PATH" in os.environ or "drjit" in sys.modules:
        return os.environ.get("DRJIT_LIBLLVM_PATH")
    found = []
    for path in glob.glob("/usr/lib/x86_64-linux-gnu/libLLVM*.so*") + glob.glob("/usr/lib/llvm-*/lib/libLLVM*.so*"):
        m = re.match(r"libLLVM(?:-(\d+)|\.so\.(\d+))", os.path.basename(path))  # libLLVM-15.so.1, libLLVM.so.19.1
        if m and os.path.isfile(path):
            found.append((int(m.group(1) or m.group(2)), path))
    if not found:
        return None
    os.environ["DRJIT_LIBLLVM_PATH"] = max(found)[1]
    return os.environ["DRJIT_LIBLLVM_PATH"]


def choose_variant() -> str:
    """``cuda_ad_rgb`` when Dr.Jit sees a CUDA device, else ``llvm_ad_rgb``; sets it in Mitsuba."""
    prefer_newest_llvm()
    # lazy: Mitsuba loads only when it renders or casts
    import drjit as dr
    import mitsuba as mi

    variant = "cuda_ad_rgb" if dr.has_backend(dr.JitBackend.CUDA) else "llvm_ad_rgb"
    if mi.variant() != variant:
        mi.set_variant(variant)
    return variant


@dataclass
class MitsubaLayer:
    scene: object  # mi.Scene
    params: object  # mi.SceneParameters of that scene
    shape_lookup: np.ndarray  # Dr.Jit registry index of a shape -> local mesh index (-1: none)


def _mitsuba_mesh(mesh: Mesh):
    # lazy: Mitsuba loads only when it renders or casts
    import mitsuba as mi

    m = mi.Mesh(mesh.name, len(mesh.vertices), len(mesh.faces), has_vertex_normals=False,
                has_vertex_texcoords=False)
    params = mi.traverse(m)
    params["vertex_positions"] = mi.Float(mesh.vertices.ravel())
    params["faces"] = mi.UInt32(mesh.faces.ravel().astype(np.uint32))
    params.update()
    return m


class MitsubaCaster(LayeredCaster):
    """RayCaster on Mitsuba 3. Distances are float32; geometry ids come from mapping the hit
    shape's Dr.Jit registry index to the mesh (vectorised, no per-ray Python)."""

    backend = "mitsuba"

    def __init__(self) -> None:
        super().__init__()
        self.variant = choose_variant()

    def _build_layer(self, meshes: list[Mesh]) -> MitsubaLayer:
        # lazy: Mitsuba loads only when it renders or casts
        import drjit as dr
        import mitsuba as mi

        shapes = [_mitsuba_mesh(m) for m in meshes]
        scene = mi.load_dict({"type": "scene", **{f"m{i}": s for i, s in enumerate(shapes)}})
        registry = np.array([dr.reinterpret_array(mi.UInt32, mi.ShapePtr(s))[0] for s in shapes])
        lookup = np.full(registry.max() + 1, -1, np.int32)
        lookup[registry] = np.arange(len(shapes), dtype=np.int32)
        return MitsubaLayer(scene, mi.traverse(scene), lookup)

    def _update_layer(self, handle: MitsubaLayer, mesh: Mesh) -> MitsubaLayer:
        # lazy: Mitsuba loads only when it renders or casts
        import mitsuba as mi

        handle.params["m0.vertex_positions"] = mi.Float(mesh.vertices.ravel())
        handle.params.update()
        return handle

    def _cast_layer(self, handle: MitsubaLayer, origins, directions, t_far):
        # lazy: Mitsuba loads only when it renders or casts
        import drjit as dr
        import mitsuba as mi

        ray = mi.Ray3f(mi.Point3f(*(mi.Float(np.ascontiguousarray(c)) for c in origins.T)),
                       mi.Vector3f(*(mi.Float(np.ascontiguousarray(c)) for c in directions.T)))
        ray.maxt = mi.Float(t_far)
        pi = handle.scene.ray_intersect_preliminary(ray, coherent=True)  # packets: 3x faster on a sweep, same hits
        reg = dr.reinterpret_array(mi.UInt32, pi.shape)
        dr.eval(pi.t, pi.prim_index, reg)
        local = handle.shape_lookup[reg.numpy()]  # a miss has the null shape, index 0 -> -1
        return pi.t.numpy(), local, pi.prim_index.numpy().view(np.int32)
