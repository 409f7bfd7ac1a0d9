"""``simlidar sensors``: list the sensor presets, or print one sensor's resolved YAML."""

from __future__ import annotations

import argparse

import numpy as np


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "sensors",
        help="list sensor presets, or print the resolved YAML of a preset or sensor file",
        description="Without an argument: a table of the presets. With NAME_OR_PATH: the resolved sensor YAML "
        "(degrees), which load_sensor / --sensor accept again.",
    )
    p.add_argument("name_or_path", nargs="?", help="preset name (e.g. os1-128) or path to a sensor .yaml")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    # lazy: loads when the command runs (--help imports only numpy)
    from simlidar.sensor import list_presets, load_sensor, sensor_to_yaml

    if args.name_or_path:
        print(sensor_to_yaml(load_sensor(args.name_or_path)), end="")
        return 0
    rows = [("name", "beams", "vfov_deg", "elev_min..max_deg", "columns", "rate_hz", "points/s")]
    for name in list_presets():
        s = load_sensor(name)
        lo, hi = np.degrees([s.elevation_rad.min(), s.elevation_rad.max()])
        rows.append((name, str(s.num_beams), f"{s.vertical_fov_deg:.2f}", f"{lo:+.2f}..{hi:+.2f}", str(s.columns),
                     f"{s.rate_hz:g}", f"{s.points_per_second:,.0f}"))
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    for r in rows:
        print("  ".join(c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in enumerate(zip(r, widths))).rstrip())
    return 0
