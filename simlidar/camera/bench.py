"""Images per second of the camera renderer: ``python -m simlidar.camera.bench [--spp 16] [--camera tum-fr1-rgb]``.

A ground and a wall (built once), two open bodies in the T-pose walking towards / away from the
camera (their vertices updated every frame through ``mi.traverse``), the camera 1.2 m above
the ground on a LiDAR looking along +x. One warm-up frame (Dr.Jit compiles its kernels), then the
mean over ``--frames`` frames of ``CameraRenderer.render`` (RGB render and resampling, labels,
joints, boxes; no file writing).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch
from scipy.spatial.transform import Rotation

from simlidar.body import load_body
from simlidar.camera.model import world_from_camera
from simlidar.camera.presets import load_camera
from simlidar.camera.render import CameraRenderer, PosedPerson
from simlidar.scene.model import SceneMesh


def measure(camera_name: str = "tum-fr1-rgb", spp: int = 16, frames: int = 10) -> float:
    """Seconds per frame (mean over ``frames`` after one warm-up)."""
    body = load_body("open")
    pose = np.zeros(72)
    pose[:3] = (Rotation.from_euler("z", -90, degrees=True) * Rotation.from_euler("x", 90, degrees=True)).as_rotvec()
    with torch.no_grad():
        out = body(pose[None])
    v0, j0 = out.vertices[0].double().numpy(), out.joints[0].double().numpy()
    parts = body.vertex_parts.numpy()

    def person(x: float, y: float, k: int) -> PosedPerson:
        off = np.array([x - j0[0, 0], y - j0[0, 1], -v0[:, 2].min()])
        return PosedPerson(v0 + off, body.faces_np, j0 + off, k, vertex_parts=parts, albedo=0.6)

    sq = np.array([[0, 1, 2], [0, 2, 3]])
    static = [SceneMesh("ground", np.array([[-50, -50, 0], [50, -50, 0], [50, 50, 0], [-50, 50, 0.0]]), sq, "ground", 0, 0.3),
              SceneMesh("wall", np.array([[15, -10, 0], [15, 10, 0], [15, 10, 6], [15, -10, 6.0]]), sq, "building", 1, 0.5)]
    cam = load_camera(camera_name)
    wfs = np.eye(4)
    wfs[2, 3] = 1.2
    T = world_from_camera(cam, wfs)
    renderer = CameraRenderer(cam, static)
    renderer.render(T, [person(5, 0.5, 0), person(9, -1, 1)], spp=spp, seed=0)
    t = time.perf_counter()
    for i in range(frames):
        renderer.render(T, [person(5 + 0.05 * i, 0.5, 0), person(9 - 0.05 * i, -1, 1)], spp=spp, seed=i)
    return (time.perf_counter() - t) / frames


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--camera", default="tum-fr1-rgb", help="a preset or calibration file (default tum-fr1-rgb, 640x480)")
    ap.add_argument("--spp", type=int, default=16, help="samples per pixel (default 16)")
    ap.add_argument("--frames", type=int, default=10, help="frames timed after the warm-up (default 10)")
    args = ap.parse_args(argv)

    cam = load_camera(args.camera)
    dt = measure(args.camera, args.spp, args.frames)
    print(f"{cam.name} {cam.width}x{cam.height} spp={args.spp}: {dt * 1000:.0f} ms/frame, {1 / dt:.2f} images/s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
