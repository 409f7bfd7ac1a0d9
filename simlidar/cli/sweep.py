"""``simlidar sweep distance|density``: points on a person per distance and sensor setting."""

from __future__ import annotations

import argparse

from simlidar.errors import fail


def parse_numbers(text: str, option: str, integer: bool = False) -> list[float]:
    """'12:28:2' (start:stop:step, stop included), '12,16,20' or '17' -> list of numbers."""
    kind = "integers" if integer else "numbers"
    try:
        if ":" in text:
            parts = [float(p) for p in text.split(":")]
            if len(parts) != 3 or parts[2] <= 0 or parts[1] < parts[0]:
                raise ValueError
            n = int(round((parts[1] - parts[0]) / parts[2]))
            values = [parts[0] + i * parts[2] for i in range(n + 1)]
        else:
            values = [float(p) for p in text.split(",") if p.strip()]
    except ValueError:
        raise fail("sweep", option, f"{kind} as start:stop:step (stop >= start, step > 0) or a comma list, got {text!r}") from None
    if not values:
        raise fail("sweep", option, f"at least one of the {kind}, got {text!r}")
    if integer:
        if any(v != int(v) or v < 1 for v in values):
            raise fail("sweep", option, f"positive integers, got {text!r}")
        return [int(v) for v in values]
    return [round(v, 9) for v in values]


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--motion", help="library action, played on the spot (default: the population's actions in turn; "
                                    "mean: standing)")
    p.add_argument("--bodies", type=int, help="body shapes (default: the population's; mean: 1 = the mean shape, "
                                              "more = betas ~ N(0,1); paper: 13; realistic: 20)")
    p.add_argument("--population", help="who stands there: realistic (NHANES 2015-2018 adults, half men, half women, "
                                        "clothed), paper (LiDARHuman26M's volunteers, clothed) or mean (unclothed shapes, "
                                        "for analytic checks); distance: default the sensor's dataset population "
                                        "(lidarhuman26m: paper), else realistic; density: default mean")
    p.add_argument("--clothing", help="'none' or a comma list of outfits/garments drawn per body (default: the population's)")
    p.add_argument("--orientations", type=int, default=4, help="facings, evenly spaced over 360 deg (default 4)")
    p.add_argument("--frames", type=int, default=10, help="consecutive sweeps per body and orientation (default 10)")
    p.add_argument("--scene", default="open-field", help="scene without occluders near the person (default open-field)")
    p.add_argument("--mount-height", type=float, default=5.0, help="sensor height above the ground, m (default 5, the paper's scene 1)")
    p.add_argument("--pitch-deg", type=float, default=12.0, help="sensor tilted down by this many degrees (default 12)")
    p.add_argument("--noiseless", action="store_true", help="switch range noise and ray drop off")
    p.add_argument("--beam", choices=["default", "thin", "edge", "both"], default="default",
                   help="beam model: the sensor's own (default; the presets': edge), thin, edge, or both the sensor's "
                        "own and thin, side by side")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--out", required=True, help="output folder (sweep.csv, sweep.png)")


def register(sub) -> None:
    p = sub.add_parser("sweep", help="distance and density sweeps: points on a person per setting")
    add_sweep_kinds(p)


def add_sweep_kinds(p: argparse.ArgumentParser, wrap=None) -> list[argparse.ArgumentParser]:
    """Add the ``distance`` and ``density`` kinds to ``p``; returns their parsers. ``wrap(args, run)``,
    when given, runs instead of the kind and calls ``run(args, capture_factory)`` itself: how
    ``lidarcap sweep ... --ckpt`` adds its scores without simlidar importing lidarcap."""
    s = p.add_subparsers(dest="sweep_kind", required=True)
    d = s.add_parser("distance", help="one sensor, points on the person against distance")
    d.add_argument("--sensor", required=True, help="preset name or sensor YAML")
    d.add_argument("--distances", default="12:28:2", help="metres, start:stop:step or a comma list (default 12:28:2)")
    d.add_argument("--columns", type=int, help="override the sensor's columns per revolution")
    _common(d)
    d.set_defaults(func=_distance if wrap is None else (lambda args: wrap(args, _distance)))
    q = s.add_parser("density", help="sensors x columns x noise at one (or more) distances")
    q.add_argument("--sensors", required=True, help="comma list of presets or sensor YAMLs")
    q.add_argument("--columns", help="comma list of columns per revolution (default: each sensor's own)")
    q.add_argument("--noise", help="comma list of range-noise sigmas, m (default: each sensor's own)")
    q.add_argument("--distance", required=True, help="metres: one value, a comma list or start:stop:step")
    _common(q)
    q.set_defaults(func=_density if wrap is None else (lambda args: wrap(args, _density)))
    return [d, q]


def _setup(args, population: str):
    """The sweep's setup from the options; ``population`` when ``--population`` is not given."""
    # lazy: loads when the command runs (--help imports only numpy)
    from simlidar.schema import validate
    from simlidar.studies import SweepSetup

    values = {"motion": args.motion, "bodies": args.bodies, "orientations": args.orientations, "frames": args.frames,
              "scene": args.scene, "mount_height_m": args.mount_height, "pitch_deg": args.pitch_deg, "seed": args.seed,
              "population": args.population or population}
    if args.clothing is not None:
        values["clothing"] = [] if args.clothing == "none" else [c.strip() for c in args.clothing.split(",") if c.strip()]
    return validate(SweepSetup, values, "simlidar sweep")


def _beams(args) -> tuple[str | None, ...]:
    """``--beam`` as the beam models to run (None: the sensor's own)."""
    return {"default": (None,), "both": (None, "thin")}.get(args.beam, (args.beam,))


def _print(results, out: str) -> None:
    # lazy: loads when the command runs (--help imports only numpy)
    from simlidar.studies.report import exponents

    print(f"{'sensor':>16} {'cols':>5} {'noise':>6} {'dist':>6} {'mean':>8} {'min':>5} {'max':>5} {'analytic':>9} {'parts':>6}")
    for r in results:
        row = r.row()
        print(f"{row['sensor']:>16} {row['columns']:>5} {row['noise_m']:>6.3g} {row['distance_m']:>6.3g} "
              f"{row['points_mean']:>8.1f} {row['points_min']:>5} {row['points_max']:>5} "
              f"{row['points_analytic']:>9.1f} {row['parts_visible_mean']:>6.2f}")
    for key, (k_sim, k_ana) in exponents([r.row() for r in results]).items():
        if k_sim == k_sim:
            print(f"{key[0]} {key[1]} col: points ~ d^-{k_sim:.2f} (analytic d^-{k_ana:.2f})")
    print(f"wrote {out}/sweep.csv and {out}/sweep.png")


def _distance(args, capture_factory=None) -> int:
    # lazy: loads when the command runs (--help imports only numpy)
    from simlidar.studies import distance_sweep
    from simlidar.body.population import dataset_population

    distances = parse_numbers(args.distances, "--distances")
    results = distance_sweep(args.sensor, distances, _setup(args, dataset_population(args.sensor)), args.out, columns=args.columns,
                             noiseless=args.noiseless, capture_factory=capture_factory, progress=not args.no_progress,
                             beams=_beams(args))
    _print(results, args.out)
    return 0


def _density(args, capture_factory=None) -> int:
    # lazy: loads when the command runs (--help imports only numpy)
    from simlidar.studies import density_sweep

    sensors = [s.strip() for s in args.sensors.split(",") if s.strip()]
    columns = parse_numbers(args.columns, "--columns", integer=True) if args.columns else None
    noise = parse_numbers(args.noise, "--noise") if args.noise else None
    distances = parse_numbers(args.distance, "--distance")
    results = density_sweep(sensors, columns, noise, distances, _setup(args, "mean"), args.out, noiseless=args.noiseless,
                            capture_factory=capture_factory, progress=not args.no_progress, beams=_beams(args))
    _print(results, args.out)
    return 0
