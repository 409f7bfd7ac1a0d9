"""``lidarcap eval-real``: a model on real people against what their boxes say, beside the same
model on their matched simulation (``simlidar.fidelity.match``): the sim-to-real gap.

Per real person (a frame's annotated box, cropped and predicted as ``lidarcap.real`` says):
- ``heading_error_deg``: the predicted facing against the box's yaw (KITTI's camera-frame
  ``rotation_y`` taken into the LiDAR frame by ``simlidar.realscan.kitti``), wrapped to 0-180;
- ``height_error_m``: the predicted standing height minus the box's ``h``;
- ``pelvis_distance_m``: the predicted pelvis to the box centre (3-D, m).

The same figures on the matched simulation: every real person simulated ``draws`` times where it
stood (same sensor, mount height, range, azimuth, heading and body height), cropped and predicted
the same way, scored against the same box; per person the median over the draws. Chance: a
heading error of 90 degrees (the median of a uniform guess); height: a constant guess, the default
population's mean stature (``CONSTANT_HEIGHT_M``). Every figure is a median over people with a
bootstrap interval over people (``simlidar.fidelity.compare.bootstrap``); beside them the share of
people whose front and back the model confused (heading error above 135 degrees; chance 0.25).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from simlidar.atomic import write_figure_atomic, write_text_atomic
from simlidar.body import load_body
from simlidar.body.population import NHANES_HEIGHTS_M
from simlidar.errors import fail
from simlidar.fidelity.compare import bootstrap
from simlidar.fidelity.match import MatchSetup, match_people
from simlidar.fidelity.report import figure_text
from simlidar.realscan import read_frames
from simlidar.sensor import load_sensor
from lidarcap.checkpoint import load_checkpoint, model_from_checkpoint
from lidarcap.real import RealTrack, angle_error_deg, crown_offset_m, is_recording, person_crops, predict_tracks, track_people

CHANCE_HEADING_DEG = 90.0
CONSTANT_HEIGHT_M = float(sum(w * mu for w, mu, _ in NHANES_HEIGHTS_M))  # the realistic population's mean stature
METRICS = ("heading_error_deg", "height_error_m", "pelvis_distance_m")


def _errors(pred, box) -> dict:
    """The three errors of one predicted frame against ``box``."""
    return {"heading_error_deg": float(angle_error_deg(pred[0], box.yaw)), "height_error_m": float(pred[1] - box.size[2]),
            "pelvis_distance_m": float(np.linalg.norm(np.asarray(pred[2]) - np.asarray(box.centre)))}  # fmt: skip


def _frame_outputs(predictions) -> list[tuple]:
    """(crop, (facing, height, pelvis), repeated) for every predicted frame."""
    return [(c, (p.facing_rad[i], p.height_m[i], p.pelvis[i]), p.repeated) for p in predictions for i, c in enumerate(p.track.crops)]


def evaluate_real(model, frames: list, sensor, setup: MatchSetup, body_name: str, convention: str, recording: bool,
                  batch_size: int = 8, device: str = "cpu", progress: bool = False) -> dict:
    """The report (module docstring) as a dict: ``people`` (one record per real person-frame),
    ``aggregate``, ``skipped`` (one line per box left out), ``notes``."""
    crown = crown_offset_m(load_body(body_name), convention)
    per_frame, skipped = person_crops(frames, sensor=sensor, margin_m=setup.margin_m, ground_clearance_m=setup.ground_clearance_m,
                                      min_points=setup.min_points)  # fmt: skip
    for crops in per_frame:  # the occlusion filter of the fidelity comparison
        for c in list(crops):
            if c.occluded is not None and c.occluded > setup.max_occlusion:
                crops.remove(c)
                skipped.append(f"frame {c.frame_id} box {c.box_index}: occluded {c.occluded} > {setup.max_occlusion}; left out")
    tracks = track_people(per_frame, recording)
    if not tracks:
        raise fail("eval-real", "boxes", f"at least one person box with {setup.min_points}+ points after the crop "
                   f"(found none in {len(frames)} frame(s))")  # fmt: skip
    real = _frame_outputs(predict_tracks(model, tracks, crown, batch_size, device, setup.seed))
    by_id = {f.frame_id: f for f in frames}
    matched = match_people([(by_id[c.frame_id], c) for c, _, _ in real], sensor, setup, progress=progress)
    # a draw the sensor misses (no point in the box) is scored by no metric, and counted
    owner = [k for k, m in enumerate(matched) for s in m.sims if s.num_points > 0]
    sim_tracks = [RealTrack([s]) for m in matched for s in m.sims if s.num_points > 0]
    sim_out = _frame_outputs(predict_tracks(model, sim_tracks, crown, batch_size, device, setup.seed + 1))
    records = []
    for k, ((crop, pred, repeated), m) in enumerate(zip(real, matched)):
        errs = [_errors(p, crop.box) for (_, p, _), o in zip(sim_out, owner) if o == k]
        rec = {"frame": crop.frame_id, "index": crop.box_index, "distance_m": crop.distance_xy_m, "real_points": crop.num_points,
               "box_height_m": float(crop.box.size[2]), "box_yaw_deg": float(np.degrees(crop.box.yaw)),
               "predicted_facing_deg": float(np.degrees(pred[0])), "predicted_height_m": float(pred[1]),
               "repeated": bool(repeated), **_errors(pred, crop.box)}  # fmt: skip
        for key in METRICS:
            rec[f"sim_{key}_median"] = float(np.median([e[key] for e in errs])) if errs else float("nan")
        rec["sim_points_median"] = float(np.median([s.num_points for s in m.sims]))
        rec["sim_draws_without_points"] = len(m.sims) - len(errs)
        records.append(rec)
    notes = []
    missed = sum(r["sim_draws_without_points"] for r in records)
    if missed:
        notes.append(f"{missed} of {len(records) * setup.draws} simulated draws have no point in the box and are scored by no metric")
    n_rep = sum(r["repeated"] for r in records)
    if n_rep:
        notes.append(f"{n_rep} of {len(records)} person-frames come from fewer than 16 frames: each window repeats "
                     "its last frame (a single frame is that frame 16 times), the simulated people likewise")
    return {"people": records, "aggregate": aggregate(records, setup.seed), "skipped": skipped, "notes": notes}


def aggregate(records: list[dict], seed: int = 0) -> dict:
    """Medians over people with bootstrap intervals (module docstring)."""
    col = {k: np.array([r[k] for r in records], dtype=np.float64) for k in records[0] if k.endswith(("_deg", "_m", "_median"))}
    box_h = col["box_height_m"]

    def med(x):
        return lambda i: float(np.nanmedian(x[i])) if np.isfinite(x[i]).any() else float("nan")

    stats = {
        "heading_error_deg_median": med(col["heading_error_deg"]),
        "heading_error_deg_median_sim": med(col["sim_heading_error_deg_median"]),
        "heading_real_over_sim": lambda i: float(np.median(col["heading_error_deg"][i]) / max(np.nanmedian(col["sim_heading_error_deg_median"][i]), 1e-9)),
        # front and back confused: the facing within 45 deg of the box's opposite
        "heading_flipped_share": lambda i: float(np.mean(col["heading_error_deg"][i] > 135.0)),
        "heading_flipped_share_sim": lambda i: float(np.nanmean(col["sim_heading_error_deg_median"][i] > 135.0)),
        "height_error_m_median": med(np.abs(col["height_error_m"])),
        "height_error_m_median_sim": med(np.abs(col["sim_height_error_m_median"])),
        "height_bias_m_median": med(col["height_error_m"]),
        "height_error_m_constant": med(np.abs(box_h - CONSTANT_HEIGHT_M)),
        "pelvis_distance_m_median": med(col["pelvis_distance_m"]),
        "pelvis_distance_m_median_sim": med(col["sim_pelvis_distance_m_median"]),
    }  # fmt: skip
    d = col["distance_m"]
    return {"people": len(records), "frames": len({r["frame"] for r in records}), "distance_m": [float(d.min()), float(d.max())],
            "heading_chance_deg": CHANCE_HEADING_DEG, "height_constant_m": CONSTANT_HEIGHT_M,
            **bootstrap(stats, len(records), seed)}  # fmt: skip


def markdown(report: dict) -> str:
    a = report["aggregate"]
    lines = [f"# LiDARCap on real scans: {report['real']}", "",
             f"Checkpoint `{report['ckpt']}`, sensor `{report['sensor']}`; {a['people']} people in {a['frames']} frame(s), "
             f"{a['distance_m'][0]:.1f}-{a['distance_m'][1]:.1f} m; {report['setup']['draws']} matched simulations each. "
             "Medians over people, [68 % bootstrap interval].", "",
             "| figure | real | simulated | chance / constant |", "|---|---|---|---|",
             f"| heading error, deg | {figure_text(a['heading_error_deg_median'], 1)} | {figure_text(a['heading_error_deg_median_sim'], 1)} | {a['heading_chance_deg']:.0f} |",
             f"| height error, m | {figure_text(a['height_error_m_median'], 3)} | {figure_text(a['height_error_m_median_sim'], 3)} | "
             f"{figure_text(a['height_error_m_constant'], 3)} (always {a['height_constant_m']:.3f} m) |",
             f"| pelvis to box centre, m | {figure_text(a['pelvis_distance_m_median'], 3)} | {figure_text(a['pelvis_distance_m_median_sim'], 3)} | |",
             f"| front and back confused (heading error > 135 deg), share | {figure_text(a['heading_flipped_share'], 2)} | "
             f"{figure_text(a['heading_flipped_share_sim'], 2)} | 0.25 |",
             "", f"Heading error real / simulated: {figure_text(a['heading_real_over_sim'], 2)}; height bias (predicted - box, real): "
             f"{figure_text(a['height_bias_m_median'], 3)} m.", ""]  # fmt: skip
    lines += [f"- {n}" for n in report["notes"] + report["skipped"]]
    lines += ["", "| frame | box | distance m | points | heading err deg (sim) | height err m (sim) | pelvis m (sim) |",
              "|---|---|---|---|---|---|---|"]
    for r in report["people"]:
        lines.append(f"| {r['frame']} | {r['index']} | {r['distance_m']:.1f} | {r['real_points']} | {r['heading_error_deg']:.1f} "
                     f"({r['sim_heading_error_deg_median']:.1f}) | {r['height_error_m']:+.3f} ({r['sim_height_error_m_median']:+.3f}) | "
                     f"{r['pelvis_distance_m']:.3f} ({r['sim_pelvis_distance_m_median']:.3f}) |")  # fmt: skip
    return "\n".join(lines) + "\n"


def figure(report: dict, path: Path) -> None:
    # lazy: matplotlib draws figures only
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    people, a = report["people"], report["aggregate"]
    d = np.array([r["distance_m"] for r in people])
    fig, axes = plt.subplots(1, 3, figsize=(14, 4.2))
    panels = (("heading_error_deg", "heading error, deg", a["heading_chance_deg"], "chance"),
              ("height_error_m", "height error (predicted - box), m", None, None),
              ("pelvis_distance_m", "pelvis to box centre, m", None, None))  # fmt: skip
    for ax, (key, label, ref, ref_name) in zip(axes, panels):
        ax.scatter(d, [r[key] for r in people], s=22, label="real", color="C3")
        ax.scatter(d, [r[f"sim_{key}_median"] for r in people], s=22, marker="x", label="matched simulation (median)", color="C0")
        if ref is not None:
            ax.axhline(ref, color="grey", ls="--", lw=1, label=ref_name)
        if key == "height_error_m":
            ax.scatter(d, [a["height_constant_m"] - r["box_height_m"] for r in people], s=12, marker=".", color="grey",
                       label=f"constant {a['height_constant_m']:.2f} m")  # fmt: skip
            ax.axhline(0, color="k", lw=0.5)
        ax.set_xlabel("distance, m")
        ax.set_ylabel(label)
        ax.legend(fontsize=7)
    fig.suptitle(f"{Path(report['ckpt']).name} on {report['real']} ({a['people']} people)")
    fig.tight_layout()
    write_figure_atomic(fig, path, dpi=110)


def run_eval_real(real: str | Path, ckpt: str | Path, out: str | Path, setup: MatchSetup, sensor_spec: str | None = None,
                  boxes: str | None = None, topic: str | None = None, batch_size: int = 8, device: str = "cpu",
                  progress: bool = True) -> dict:
    """Read ``real`` and ``ckpt``, evaluate, write eval_real.{json,md,png} to ``out``; returns the report."""
    state = load_checkpoint(ckpt)
    model = model_from_checkpoint(state, device)
    frames = read_frames(real, boxes=boxes, topic=topic)
    spec = sensor_spec or frames[0].sensor
    if spec is None:
        raise fail("--sensor", None, f"the real device's preset or sensor file ({real} does not name its sensor)")
    sensor = load_sensor(spec)
    report = evaluate_real(model, frames, sensor, setup, state["config"].get("body") or "open", state["config"].get("joints", "regressed"),
                           is_recording(real), batch_size, device, progress)  # fmt: skip
    report = {"real": str(real), "ckpt": str(ckpt), "sensor": sensor.name, "setup": setup.model_dump(mode="json"), **report}
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out / "eval_real.json", json.dumps(report, indent=1, default=float) + "\n")
    write_text_atomic(out / "eval_real.md", markdown(report))
    figure(report, out / "eval_real.png")
    return report
