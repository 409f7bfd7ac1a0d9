"""``simlidar realscan info``: the annotated people of real scans (KITTI, point files with a box
file, nuScenes with its info pickle, ROS 2 recordings): distance, points, rings, points per ring,
intensity; optionally every crop written to ``.npz`` or ``.json`` (``simlidar.realscan``)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from simlidar.atomic import atomic_path
from simlidar.errors import fail


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("realscan", help="inspect real scans with annotated people (KITTI, point files, nuScenes, MCAP / rosbag2)",
                       description="Read real sweeps and their person boxes (docs/REALSCANS.md) and crop each person.")
    verbs = p.add_subparsers(dest="verb", required=True)
    info = verbs.add_parser("info", help="per frame, each annotated person: distance, points, rings, points per ring, intensity")
    info.add_argument("path", help="a KITTI root (velodyne/ label_2/ calib/) or one of its velodyne .bin; a point file "
                                   "(.bin .pcd .ply .npy .h5); a .mcap or a rosbag2 folder")
    info.add_argument("--boxes", default=None, metavar="FILE",
                      help="box file for a point file or a recording: JSON or CSV (docs/REALSCANS.md), or an "
                           "mmdetection3d info .pkl for a nuScenes .pcd.bin (read with a restricted unpickler)")
    info.add_argument("--sensor", default=None, metavar="PRESET",
                      help="sensor preset or YAML whose beam table assigns rings when the file has none "
                           "(default: the layout's sensor, KITTI: hdl-64e)")
    info.add_argument("--margin", type=float, default=0.2, metavar="M", help="keep points this far outside each box (default 0.2)")
    info.add_argument("--bin-columns", type=int, default=None, choices=(4, 5), help="floats a point in a raw .bin (default: from its size)")
    info.add_argument("--topic", default=None, help="PointCloud2 topic of a recording (default: /points or the only one)")
    info.add_argument("--out", default=None, metavar="FILE", help="also write every crop: .npz (arrays) or .json (figures)")
    info.set_defaults(func=run_info)


def _crop_summary(crop) -> dict:
    rings, counts = crop.ring_counts()
    return {
        "frame": crop.frame_id, "box": crop.box_index, "class": crop.box.label, "distance_xy_m": round(crop.distance_xy_m, 3),
        "distance_m": round(crop.distance_m, 3), "azimuth_deg": round(float(np.degrees(crop.azimuth_rad)), 2),
        "heading_deg": round(float(np.degrees(crop.heading_rad)), 2), "height_m": round(crop.height_m, 3),
        "points": crop.num_points, "points_in_box": crop.points_in_box, "ground_removed": crop.ground_removed,
        "ground_fit": crop.ground_fit, "ring_source": crop.ring_source, "rings": crop.rings_hit,
        "points_per_ring": {str(int(r)): int(c) for r, c in zip(rings, counts)},
        "intensity_median": None if crop.intensity is None or not crop.num_points else float(np.median(crop.intensity)),
        "truncated": crop.truncated, "occluded": crop.occluded, "meta": {k: v for k, v in crop.box.meta.items() if k != "bbox_2d"},
    }  # fmt: skip


def _write(out, crops, summaries) -> None:
    out = Path(out)
    if out.suffix.lower() not in (".npz", ".json"):
        raise fail("--out", str(out), "a file ending in .npz or .json")
    if out.suffix.lower() == ".json":
        with atomic_path(out) as tmp:
            tmp.write_text(json.dumps(summaries, indent=1) + "\n")
        return
    # .npz: per crop k, crop{k}_points (M,3), crop{k}_range, crop{k}_intensity, crop{k}_ring; summary: the JSON
    arrays = {"summary": np.array(json.dumps(summaries))}
    for k, c in enumerate(crops):
        arrays[f"crop{k}_points"] = c.points
        arrays[f"crop{k}_range"] = c.range_m
        if c.intensity is not None:
            arrays[f"crop{k}_intensity"] = c.intensity
        if c.ring is not None:
            arrays[f"crop{k}_ring"] = c.ring
    with atomic_path(out) as tmp, open(tmp, "wb") as fh:
        np.savez_compressed(fh, **arrays)


def run_info(args: argparse.Namespace) -> int:
    # lazy: loads when the command runs (--help imports only numpy)
    from simlidar.realscan import crop_people, read_frames
    from simlidar.sensor import load_sensor

    if args.margin < 0:
        raise fail("--margin", str(args.margin), "a distance of 0 or more, m")
    frames = read_frames(args.path, boxes=args.boxes, bin_columns=args.bin_columns, topic=args.topic)
    sensors: dict[str, object] = {}
    crops, summaries = [], []
    for frame in frames:
        name = args.sensor or frame.sensor
        if frame.ring is None and name is not None and name not in sensors:
            sensors[name] = load_sensor(name)
        people = crop_people(frame, margin_m=args.margin, sensor=sensors.get(name), min_points=0)
        print(f"{frame.frame_id}: {len(frame):,} points, {len(people)} of {len(frame.boxes)} boxes people"
              + ("" if frame.ring is not None else f" (rings from {name}'s beam table)" if name else " (no rings)"))
        for c in people:
            s = _crop_summary(c)
            per_ring = " ".join(f"{r}:{n}" for r, n in s["points_per_ring"].items()) or "-"
            inten = "-" if s["intensity_median"] is None else f"{s['intensity_median']:.3g}"
            occ = "" if c.occluded is None else f" occluded {c.occluded}"
            print(f"  box {c.box_index} {c.box.label}{occ}: {c.distance_xy_m:.1f} m, {c.num_points} points "
                  f"({c.points_in_box} in the box), {c.rings_hit} rings [{per_ring}], intensity median {inten}")
            crops.append(c)
            summaries.append(s)
    if args.out:
        _write(args.out, crops, summaries)
        print(f"wrote {args.out} ({len(crops)} crops)")
    return 0
