"""``simlidar scan``: one sweep of a sensor in a scene, written as .h5, .ply, .pcd or KITTI .bin;
with ``--camera`` also a camera frame at the sweep's mid time with the points drawn on it
(``simlidar.camera.scan``)."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from simlidar.errors import fail


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("scan", help="simulate one sweep of a sensor in a scene and write it to a point file")
    p.add_argument("--sensor", default="lidarhuman26m", help="preset name or sensor YAML path (default: lidarhuman26m; risley-mid40 and mems-raster: non-rotating patterns)")
    p.add_argument("--scene", default="patio", help="scene name or scene YAML path (default: patio)")
    p.add_argument("--out", required=True, help="output file: .h5 (everything), .ply, .pcd or .bin (KITTI)")
    p.add_argument("--person-distance", type=float, default=None, metavar="M",
                   help="put the open body, standing, this many metres in front of the sensor")
    p.add_argument("--population", default="realistic", choices=("realistic", "paper", "mean"),
                   help="who that person is: one body drawn with --seed from realistic (NHANES 2015-2018 adults, "
                        "clothed; the default), paper (LiDARHuman26M's volunteers, clothed), or mean (the mean "
                        "shape, unclothed; docs/BODY.md, Populations)")
    p.add_argument("--backend", default="default", help="static-scene ray-casting backend: embree, mitsuba or default (bodies use the angular caster)")
    p.add_argument("--seed", type=int, default=0, help="seed for noise and ray drop")
    p.add_argument("--no-noise", action="store_true", help="turn range noise and ray drop off")
    p.add_argument("--platform", default=None, metavar="YAML",
                   help="what carries the sensor, as in a generation config's sensor entry: '{type: linear, speed_mps: 10}', "
                        "'{type: trajectory, file: path.csv}' (default: static on the scene's mount)")
    p.add_argument("--block-columns", type=int, default=1, metavar="N",
                   help="columns (rosette: shots) sharing one body pose (default 1; a rosette wants ~100)")
    p.add_argument("--camera", default=None, metavar="PRESET_OR_FILE",
                   help="also render this camera (a preset: kitti-cam2, tum-fr1-rgb; or an OpenCV/ROS calibration "
                        ".yaml/.json) at the sweep's mid time, on the LiDAR through its camera_from_lidar: writes "
                        "<out stem>_<camera>.png, <out stem>_<camera>_points.png (every point drawn, by depth; people "
                        "magenta) and <out stem>_<camera>/ (depth EXR, instance, part, labels JSON; docs/CAMERA.md). "
                        "Needs libLLVM >= 16")
    p.add_argument("--camera-spp", type=int, default=None, metavar="N",
                   help="samples per pixel of the camera render (default 16; with --camera)")
    p.set_defaults(func=run)


def parse_platform(text: str | None):
    """``--platform`` (a YAML mapping) validated by the generation schema's platform entry: the
    kind's section (None when not given)."""
    if text is None:
        return None
    # lazy: loads when the command runs (--help imports only numpy)
    import yaml

    from simlidar.generate.schema import SensorEntry
    from simlidar.limits import BoundedLoader
    from simlidar.schema import validate

    try:
        data = yaml.load(text, Loader=BoundedLoader)  # noqa: S506 (a SafeLoader subclass)
    except yaml.YAMLError:
        raise fail("--platform", None, f"a YAML mapping such as '{{type: linear, speed_mps: 10}}', found {text!r}") from None
    entry = validate(SensorEntry, {"preset": "-", "platform": data}, "--platform", base_dir=".")
    return entry.platform


def scan_person(scene, distance_m: float, population: str, seed: int):
    """The ``BodyInstance`` of one body of ``population`` (``simlidar.body.population``, drawn
    with ``seed``; ``mean``: the mean shape, unclothed) standing still ``distance_m`` metres in
    front of the scene's sensor, facing it."""
    # lazy: loads when the command runs (--help imports only numpy)
    from simlidar.body import load_body
    from simlidar.body.clothing import dress
    from simlidar.motion import make_action, place_motion
    from simlidar.simulate.people import Person, standing_person
    from simlidar.body.population import POPULATIONS, draw_bodies

    if population == "mean":
        return standing_person(scene, distance_m)
    body = load_body("open")
    ((betas, outfit),) = draw_bodies(POPULATIONS[population], body, 1, seed, np.random.default_rng(seed))
    placed = place_motion(make_action("standing", duration_s=2.0, fps=10.0),
                          {"type": "standing", "distance": float(distance_m), "azimuth_deg": 0.0, "facing_deg": 0.0},
                          sensor_xy=scene.sensor_mount[:2], ground_z=scene.ground_z)
    return Person(body, placed, betas, clothing=dress(body, betas, outfit) if outfit else None).instance()


def run(args: argparse.Namespace) -> int:
    # lazy: loads when the command runs (--help imports only numpy)
    from simlidar.formats.points import FORMATS, write_points
    from simlidar.scene import CLASS_NAMES, load_scene
    from simlidar.sensor import load_sensor
    from simlidar.simulate.simulator import Simulator

    out = Path(args.out)
    if out.suffix.lower() not in FORMATS:
        raise fail("--out", str(out), f"expected a file ending in {', '.join(FORMATS)}")
    sensor = load_sensor(args.sensor)
    if args.block_columns < 1:
        raise fail("--block-columns", str(args.block_columns), "a positive integer")
    if args.no_noise:
        sensor = sensor.noiseless()
    if args.camera is None and args.camera_spp is not None:
        raise fail("--camera-spp", str(args.camera_spp), "only with --camera")
    spp = 16 if args.camera_spp is None else args.camera_spp
    if spp < 1:
        raise fail("--camera-spp", str(spp), "a positive integer (samples per pixel)")
    camera = None
    if args.camera is not None:
        # lazy: loads when the command runs (--help imports only numpy)
        from simlidar.camera.presets import load_camera

        camera = load_camera(args.camera)  # a bad preset or file fails before anything is simulated
    scene = load_scene(args.scene)
    renderer = None
    if camera is not None:
        # lazy: loads when the command runs (--help imports only numpy)
        from simlidar.camera.render import CameraRenderer

        renderer = CameraRenderer(camera, scene.meshes)  # refuses an LLVM < 16 with one line
    bodies = []
    if args.person_distance is not None:
        bodies.append(scan_person(scene, args.person_distance, args.population, args.seed))
    section = parse_platform(args.platform)
    attrs = {"sensor": sensor.name, "scene": scene.name, "seed": args.seed}
    platform = None
    # lazy: loads when the command runs (--help imports only numpy)
    from simlidar.platform import PLATFORMS, make_platform

    if section is not None and PLATFORMS[section.type].moves:  # every ray posed at its own firing time; points in the sensor frame of that instant
        # lazy: loads when the command runs (--help imports only numpy)
        from simlidar.sensor import world_from_sensor

        platform = make_platform(section, world_from_sensor(scene.sensor_mount))
    sim = Simulator(sensor, scene, platform, backend=args.backend)
    static = sim.scan(0.0)
    if platform is None:
        attrs["world_from_sensor"] = static.world_from_sensor.tolist()
    else:
        ends = platform.world_from_sensor(np.array([0.0, sensor.sweep_period_s]))
        sweep = platform.window(0.0, sensor.sweep_period_s) if hasattr(platform, "window") else platform  # a path: this sweep's rows
        attrs.update(world_from_sensor=ends[0].tolist(), world_from_sensor_end=ends[1].tolist(), platform=sweep.record())
    pts = sim.sweep(bodies, 0.0, np.random.default_rng(args.seed), scan=static, block_columns=args.block_columns)
    attrs["frame"] = "sensor (x forward, y left, z up), metres" + (", at each point's firing time" if static.moving else "")
    write_points(out, pts.fields, attrs)
    labels, counts = np.unique(pts["label"], return_counts=True)
    per = ", ".join(f"{CLASS_NAMES.get(int(l), l)} {c}" for l, c in zip(labels, counts))
    print(f"{out}: {len(pts)} points from {sensor.name} in {scene.name} ({per})")
    if renderer is not None:
        # lazy: loads when the command runs (--help imports only numpy)
        from simlidar.camera.scan import write_camera_scan

        # the sweep starts at t = 0: a point's time is its absolute firing time
        pose_at = static.world_from_sensor if platform is None else platform.world_from_sensor
        shot = write_camera_scan(renderer, out, bodies, pts.xyz, pts["time"].astype(np.float64),
                                 pts["instance"], pose_at, 0.5 * sensor.sweep_period_s, spp=spp, seed=args.seed)
        print(shot.summary())
    return 0
