"""Ray-casting speed: a full sweep against ~80k triangles, per backend, as a ratio table.

Also times the generation pipeline's inner loop: a caster holding one dynamic body-sized mesh
(~14k vertices, ~27k triangles), ``set_vertices`` then ``cast`` of a few thousand rays.
"""

from __future__ import annotations

import argparse
import importlib.util
import time

import numpy as np

from simlidar.errors import fail

OS1_128_RAYS_PER_S = 128 * 2048 * 10  # real time for an OS1-128 at 2048 x 10 Hz


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--rays-cols", type=int, default=2048, help="columns per sweep (default 2048)")
    parser.add_argument("--beams", type=int, default=128, help="beams, evenly over -22.5..+22.5 deg")
    parser.add_argument("--triangles", type=int, default=80000, help="approximate scene triangles")
    parser.add_argument("--repeat", type=int, default=3, help="timed repeats; the best is reported")
    parser.add_argument("--body-rays", type=int, default=5000, help="rays per dynamic-body call")


def sweep_rays(beams: int, cols: int) -> np.ndarray:
    """(beams*cols, 3) unit directions, sensor frame: elevations -22.5..+22.5 deg, full azimuth."""
    el = np.radians(np.linspace(-22.5, 22.5, beams))
    az = np.arange(cols) * (2 * np.pi / cols)
    el, az = np.meshgrid(el, az, indexing="ij")
    return np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)], -1).reshape(-1, 3)


def benchmark_scene(triangles: int, seed: int = 0) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """A ground grid (~35 % of the triangles) and icospheres 4..40 m around the origin (z-up, metres)."""
    # lazy: loads when the command runs (--help imports only numpy)
    import trimesh

    rng = np.random.default_rng(seed)
    cells = max(1, int(np.sqrt(0.35 * triangles / 2)))
    x = np.linspace(-60.0, 60.0, cells + 1)
    gx, gy = np.meshgrid(x, x, indexing="ij")
    ground_v = np.stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)], -1)
    i = (np.arange(cells)[:, None] * (cells + 1) + np.arange(cells)[None, :]).ravel()
    ground_f = np.concatenate([np.stack([i, i + cells + 1, i + 1], -1), np.stack([i + 1, i + cells + 1, i + cells + 2], -1)])
    meshes = [("ground", ground_v, ground_f)]
    sphere = trimesh.creation.icosphere(subdivisions=3)
    for k in range(max(1, round((triangles - len(ground_f)) / len(sphere.faces)))):
        r, az = rng.uniform(4, 40), rng.uniform(0, 2 * np.pi)
        radius = rng.uniform(0.5, 2.0)
        centre = np.array([r * np.cos(az), r * np.sin(az), radius * rng.uniform(0.5, 2.0)])
        meshes.append((f"sphere{k}", sphere.vertices * radius + centre, sphere.faces))
    return meshes


def body_like_mesh() -> tuple[np.ndarray, np.ndarray]:
    """~13.5k vertices / ~27k triangles of ellipsoids shaped like a standing person at the origin."""
    # lazy: loads when the command runs (--help imports only numpy)
    import trimesh

    parts = [((0, 0, 1.25), (0.18, 0.12, 0.32), 4), ((0, 0, 1.72), (0.1, 0.1, 0.12), 4),
             ((0.1, 0, 0.45), (0.08, 0.08, 0.45), 4), ((-0.1, 0, 0.45), (0.08, 0.08, 0.45), 4),
             ((0.28, 0, 1.2), (0.05, 0.05, 0.33), 4), ((-0.28, 0, 1.2), (0.05, 0.05, 0.33), 3)]
    vs, fs, n = [], [], 0
    for centre, scale, sub in parts:
        s = trimesh.creation.icosphere(subdivisions=sub)
        vs.append(s.vertices * scale + centre)
        fs.append(s.faces + n)
        n += len(s.vertices)
    return np.concatenate(vs), np.concatenate(fs)


def open3d_status() -> str | None:
    """None when Open3D imports, else why not: not installed, or its wheel cannot load a system
    library (on a fresh Debian/Ubuntu machine: libusb-1.0-0)."""
    if importlib.util.find_spec("open3d") is None:
        return "not installed (pip install -e '.[bench]')"
    try:
        # lazy: open3d is optional (the bench extra)
        import open3d  # noqa: F401
    except (ImportError, OSError) as e:
        hint = " (apt-get install libusb-1.0-0)" if "libusb" in str(e) else ""
        return f"installed but cannot load: {e}{hint}"
    return None


def run(args: argparse.Namespace) -> int:
    # lazy: loads when the command runs (--help imports only numpy)
    from simlidar.raycast import DEFAULT_BACKEND, available_backends, make_raycaster

    for field in ("rays_cols", "beams", "triangles", "repeat", "body_rays"):
        if getattr(args, field) < 1:
            raise fail("bench raycast", f"--{field.replace('_', '-')}", f"a positive integer, got {getattr(args, field)}")
    directions = sweep_rays(args.beams, args.rays_cols).astype(np.float32)
    origin = np.array([0.0, 0.0, 2.0], np.float32)
    meshes = benchmark_scene(args.triangles)
    n_tri = sum(len(f) for _, _, f in meshes)
    print(f"sweep {args.beams} x {args.rays_cols} = {len(directions)} rays, scene {n_tri} triangles "
          f"in {len(meshes)} meshes, best of {args.repeat}")

    casters = {}
    for name in available_backends():
        caster = make_raycaster(name)
        for mesh_name, v, f in meshes:
            caster.add_mesh(mesh_name, v, f)
        caster.cast(origin, directions)  # warm-up (Dr.Jit compiles its kernel)
        casters[name] = caster
    best = {name: np.inf for name in casters}
    for _ in range(args.repeat):  # the backends' casts alternate: each round sees the same machine
        for name, caster in casters.items():
            t0 = time.perf_counter()
            caster.cast(origin, directions)
            best[name] = min(best[name], time.perf_counter() - t0)
    rates = {name: len(directions) / t for name, t in best.items()}
    fastest = max(rates.values())
    print(f"{'backend':<10}{'M rays/s':>10}{'x OS1-128 real time':>22}{'x fastest':>11}")
    for name, rate in rates.items():
        mark = "  (default)" if name == DEFAULT_BACKEND else ""
        print(f"{name:<10}{rate / 1e6:>10.2f}{rate / OS1_128_RAYS_PER_S:>22.2f}{rate / fastest:>11.2f}{mark}")
    if "open3d" not in rates:
        print(f"open3d: {open3d_status()}")

    body_v, body_f = body_like_mesh()
    rng = np.random.default_rng(1)
    target = np.array([20.0, 0.0, 1.0])
    aim = target + rng.uniform([-0.5, -0.5, -1.0], [0.5, 0.5, 0.9], (args.body_rays, 3)) - origin
    aim /= np.linalg.norm(aim, axis=1, keepdims=True)
    offsets = [np.array([20.0, 0.02 * k, 0.0]) for k in range(4)]
    print(f"\ndynamic body: {len(body_v)} vertices, {len(body_f)} triangles, {args.body_rays} rays per call")
    per_call: dict[str, tuple[float, float]] = {}
    for name in casters:
        caster = make_raycaster(name)
        caster.add_mesh("body", body_v + offsets[0], body_f, dynamic=True)
        caster.cast(origin, aim)  # warm-up
        best = (np.inf, np.inf)
        for _ in range(args.repeat):
            t_set = t_cast = 0.0
            for k in range(10):
                t0 = time.perf_counter()
                caster.set_vertices("body", body_v + offsets[k % 4])
                t1 = time.perf_counter()
                caster.cast(origin, aim)
                t_set, t_cast = t_set + t1 - t0, t_cast + time.perf_counter() - t1
            if t_set + t_cast < sum(best):
                best = (t_set / 10, t_cast / 10)
        per_call[name] = (sum(best), best[0])
    quickest = min(t for t, _ in per_call.values())
    print(f"{'backend':<10}{'ms/call':>9}{'of which set_vertices':>23}{'x fastest':>11}")
    for name, (t, set_only) in per_call.items():
        print(f"{name:<10}{t * 1e3:>9.2f}{set_only / t:>22.0%} {quickest / t:>10.2f}")
    return 0
