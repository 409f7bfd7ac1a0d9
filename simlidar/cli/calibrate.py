"""``simlidar calibrate``: fit a sensor's free parameters to real people (``simlidar.fidelity.calibrate``)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from simlidar.atomic import write_text_atomic
from simlidar.cli.fidelity import add_real_people_options, match_setup
from simlidar.errors import fail


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "calibrate",
        help="fit beam divergence, weak-return threshold, range noise and intensity scale to real people",
        description="The matched simulation of REAL's annotated people (as simlidar fidelity) at factors on PRESET's "
        "divergence (per axis), weak-return threshold and range noise, searched coordinate by coordinate; the "
        "intensity scale in closed form; validated leaving one frame out. Writes OUT (a sensor file: base: PRESET "
        "plus the fitted values) and OUT with .json (the fit, the held-out losses per frame).",
    )
    add_real_people_options(p, draws=6)
    p.add_argument("--out", required=True, help="the fitted sensor file to write (.yaml)")
    p.add_argument("--free", default="all",
                   help="comma list of the parameters to fit (divergence_h, divergence_v, weak_drop_intensity, "
                        "noise_sigma_a_m), 'all' (the default) or 'none' (only the intensity response: one matched "
                        "simulation, minutes)")
    p.add_argument("--threshold-from", choices=("counts", "energy"), default="counts",
                   help="what tells the weak-return threshold: the counts (default) or also the weakest returns' "
                        "energy read back through the preset's intensity response (pins a simulated threshold to "
                        "10 %%; biased where that response is off the real one: docs/VALIDATION.md)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    # lazy: loads when the command runs (--help imports only numpy)
    from simlidar.fidelity.calibrate import PARAMETERS, calibrate, sensor_yaml
    from simlidar.fidelity.match import real_people
    from simlidar.realscan import read_frames
    from simlidar.sensor import load_sensor

    out = Path(args.out)
    if out.suffix.lower() not in (".yaml", ".yml"):
        raise fail("--out", str(out), "a sensor file name ending in .yaml")
    free = PARAMETERS if args.free == "all" else () if args.free == "none" else tuple(f for f in args.free.split(",") if f)
    unknown = [f for f in free if f not in PARAMETERS]
    if unknown:
        raise fail("--free", unknown[0], f"'all', 'none' or a comma list of {', '.join(PARAMETERS)}")
    setup = match_setup(args, "simlidar calibrate")
    sensor = load_sensor(args.sensor)
    people = real_people(read_frames(args.real, boxes=args.boxes), sensor, setup)
    if len(people) < 2:
        raise fail(str(args.real), "boxes", f"at least two usable person boxes to calibrate on (found {len(people)})")
    result = calibrate(people, sensor, setup, progress=True, free=free, threshold_from=args.threshold_from)
    out.parent.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out, sensor_yaml(result, args.sensor, str(args.real)))
    write_text_atomic(out.with_suffix(".json"), json.dumps(result, indent=1, default=float) + "\n")
    h = result["held_out"]
    print(f"{result['people']} people, {len(result['frames'])} frames: factors "
          + ", ".join(f"{k} x{v:.2f}" for k, v in result["factors"].items())
          + f"; held-out loss {h['loss_default']} -> {h['loss_fitted']}; intensity KS held out (frames' mean)"
          f" {h['intensity_ks_default']} -> {h['intensity_ks_fitted']}, pooled {h['intensity_ks_pooled_default']}"
          f" -> {h['intensity_ks_pooled_fitted']} -> {out}")
    return 0
