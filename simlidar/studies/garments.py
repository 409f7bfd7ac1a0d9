"""What each garment of the clothing catalogue adds to a person (``simlidar body clothing``,
docs/BODY.md): how far it stands off the body, the silhouette area it adds and the points it adds
on a sensor. The person is the mean open body standing (the first frame of the ``standing``
action); silhouettes are orthographic (``simlidar.studies.analytic.silhouette``), seen from the
front and from the left side; points come from the distance sweep (``CountSweep``), the body
facing 4 ways, without noise or drop (the geometric effect; what a dark fabric's weak returns take
away is the return model's, docs/VALIDATION.md)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from simlidar.body.clothing import draw_outfit, dress
from simlidar.motion import make_action, place_motion
from simlidar.simulate.people import Person
from simlidar.studies.analytic import silhouette
from simlidar.studies.counts import CountSweep, SweepSetup


@dataclass(frozen=True)
class GarmentEffect:
    """One catalogue entry (``none``: the unclothed body) on the mean body: ``off_body_m`` the
    farthest any vertex of the dressed surface lies from the unclothed body's vertices (m),
    orthographic silhouette areas (m^2) from the front and the side, and the mean points per sweep
    at each distance of the sweep (m -> points; empty without a sensor)."""

    name: str
    off_body_m: float
    area_front_m2: float
    area_side_m2: float
    points: dict[float, float] = field(default_factory=dict)


def garment_effect(body, name: str, sensor=None, distances_m: tuple[float, ...] = (), frames: int = 2,
                   seed: int = 0) -> GarmentEffect:
    """The effect of catalogue entry ``name`` (an outfit, a garment, or ``none``) on the mean body."""
    betas = np.zeros(body.num_betas)
    clothing = None if name == "none" else dress(body, betas, draw_outfit([name], seed))
    # standing 10 m along +x from a viewer at the origin, facing it: seen along +x from the front, +y from the side
    motion = place_motion(make_action("standing", duration_s=1.0, fps=30.0, seed=seed),
                          {"type": "standing", "distance": 10.0, "azimuth_deg": 0.0, "facing_deg": 0.0},
                          sensor_xy=(0.0, 0.0), ground_z=0.0)
    person = Person(body, motion, betas, clothing=clothing)
    verts = person.surface(np.zeros(1))[0]
    off = float(cKDTree(person.posed(np.zeros(1))[0][0]).query(verts)[0].max())
    faces = person.instance().faces
    areas = [silhouette(verts, faces, np.array(view)).area_m2 for view in ((1.0, 0.0), (0.0, 1.0))]
    points: dict[float, float] = {}
    if sensor is not None and distances_m:
        setup = SweepSetup(frames=frames, orientations=4, seed=seed, clothing=[] if name == "none" else [name])
        results = CountSweep(sensor.noiseless(), setup, body=body).run(list(distances_m), np.random.default_rng(seed))
        points = {r.distance_m: float(r.points.mean()) for r in results}
    return GarmentEffect(name, off, areas[0], areas[1], points)


def effects_table(effects: list[GarmentEffect]) -> str:
    """A markdown table of ``effects``, each relative to the first (the unclothed body)."""
    base = effects[0]
    dists = list(base.points)
    head = ["entry", "off body (cm)", "front area (m^2)", "side area (m^2)"] + [f"points at {d:g} m" for d in dists]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]

    for i, e in enumerate(effects):
        def rel(v: float, b: float, fmt: str) -> str:
            return f"{v:{fmt}}" + ("" if i == 0 else f" ({100.0 * (v / b - 1.0):+.1f} %)")

        cells = [f"`{e.name}`", f"{100.0 * e.off_body_m:.1f}", rel(e.area_front_m2, base.area_front_m2, ".3f"),
                 rel(e.area_side_m2, base.area_side_m2, ".3f")]
        cells += [rel(e.points[d], base.points[d], ".1f") for d in dists]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)
