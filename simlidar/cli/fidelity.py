"""``simlidar fidelity``: real people against their matched simulation (``simlidar.fidelity``)."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "fidelity",
        help="compare the sensor model with real scans of annotated people (fidelity.md/.png/.json)",
        description="Every annotated person of REAL (a KITTI object folder, a point file or recording with --boxes, a "
        "nuScenes .pcd.bin with its info .pkl) simulated where it stood (same sensor, mount height, range, azimuth, "
        "heading, body height; DRAWS bodies, outfits and poses), cropped the same way, and compared: counts, "
        "rings, points per ring, intensity, range spread; the geometric-mean ratio and fall-off exponents with "
        "bootstrap intervals. docs/VALIDATION.md, 'Against real scans'.",
    )
    add_real_people_options(p, draws=16)
    p.add_argument("--out", required=True, help="folder for fidelity.md, fidelity.png, fidelity.json")
    p.add_argument("--carried-probability", type=float, default=0.0, help="chance a draw carries a bag (default 0)")
    p.set_defaults(func=run)


def add_real_people_options(p: argparse.ArgumentParser, draws: int, sensor_required: bool = True) -> None:
    """The real scan and how its people are matched: shared by ``fidelity``, ``calibrate`` and
    ``lidarcap eval-real`` (whose sensor defaults to the one the scan names, KITTI's hdl-64e)."""
    p.add_argument("real", help="real scan: KITTI root or velodyne .bin, point file, .mcap or rosbag2 folder")
    p.add_argument("--sensor", required=sensor_required,
                   help="preset name or sensor .yaml of the real device (e.g. hdl-64e)" + ("" if sensor_required else
                        "; default: the device the scan names (KITTI: hdl-64e)"))
    p.add_argument("--boxes", help="box file (JSON/CSV, or an mmdetection3d info .pkl) for a point file or recording")
    p.add_argument("--draws", type=int, default=draws, help=f"simulated sweeps per real person (default {draws})")
    p.add_argument("--population", default="realistic", help="body builds and outfits (default realistic)")
    p.add_argument("--motions", default="walking,standing", help="comma-separated library actions (default walking,standing)")
    p.add_argument("--min-points", type=int, default=5, help="leave out real people with fewer points (default 5)")
    p.add_argument("--max-occlusion", type=int, default=0, help="KITTI occluded at most this (default 0: fully visible)")
    p.add_argument("--seed", type=int, default=0)


def match_setup(args: argparse.Namespace, where: str, **more):
    """The validated ``MatchSetup`` of the shared options (and ``more`` fields)."""
    # lazy: loads when the command runs (--help imports only numpy)
    from simlidar.fidelity.match import MatchSetup
    from simlidar.schema import validate

    return validate(MatchSetup, {
        "draws": args.draws, "population": args.population, "motions": [m for m in args.motions.split(",") if m],
        "min_points": args.min_points, "max_occlusion": args.max_occlusion, "seed": args.seed, **more}, where)  # fmt: skip


def run(args: argparse.Namespace) -> int:
    # lazy: loads when the command runs (--help imports only numpy)
    from simlidar.fidelity.report import figure_text
    from simlidar.fidelity.run import run_fidelity

    setup = match_setup(args, "simlidar fidelity", carried_probability=args.carried_probability)
    report = run_fidelity(args.real, args.sensor, args.out, setup, boxes=args.boxes)
    a = report["aggregate"]

    def fig(key):
        return figure_text(a[key], 2)

    print(f"{a['people']} people: geomean real/sim {fig('geomean_real_over_sim')}, fall-off real {fig('falloff_real')} "
          f"sim {fig('falloff_sim')}, points per ring real/sim {fig('points_per_ring_real_over_sim')}, "
          f"intensity KS {a['intensity_ks'] if a['intensity_ks'] is None else round(a['intensity_ks'], 3)} -> {args.out}")
    return 0
