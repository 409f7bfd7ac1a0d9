"""The matched simulation: each real person (a ``simlidar.realscan.PersonCrop``) simulated where it
stood, ``draws`` times, and cropped exactly as the real one was.

Per real person, in the real sensor's frame (x forward, y left, z up; metres, radians):
- the sensor: the given preset or sensor file, static, level, at the height above the ground under
  the person (the crop's fitted ground plane at the box centre; the frame's calibrated mount
  height, e.g. KITTI's 1.73 m, where no plane was fitted), in ``open-field`` (flat ground only);
- the person: standing at the box centre's horizontal distance and azimuth, facing along the
  box's yaw, the body's rest height set to the box's height (``betas_for_heights``);
- each draw: a body build, an outfit and (with ``carried_probability``) a carried thing from the
  population, an action from ``motions`` played on the spot at a random phase;
- the simulated sweep becomes a ``RealFrame`` with the real box and goes through the same
  ``crop_box`` (margin, ground removal, rings): the counts compare like with like.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydantic import Field, field_validator
from tqdm import tqdm

from simlidar.body import load_body
from simlidar.body.clothing import CARRIED, dress, draw_outfit
from simlidar.body.population import POPULATIONS, betas_for_heights, check_population, draw_betas
from simlidar.motion import list_actions, make_action, place_motion
from simlidar.realscan.crop import PersonCrop, crop_box, crop_people
from simlidar.realscan.frame import RealFrame
from simlidar.scene import load_scene
from simlidar.schema import Schema
from simlidar.simulate.people import Person
from simlidar.simulate.simulator import Simulator
from simlidar.studies.counts import on_the_spot

SCENE = "open-field"
STREET_MOTIONS = ("walking", "standing")


class MatchSetup(Schema):
    """How real people are chosen and simulated (validated once, from the command line).

    ``draws``: simulated sweeps per real person; ``population``: ``simlidar.body.population``'s
    builds and outfits (heights come from the boxes); ``motions``: library actions, drawn per
    sweep; ``carried_probability``: chance a draw carries a backpack or shoulder bag;
    ``margin_m``, ``ground_clearance_m``: the crop (``simlidar.realscan.crop``); ``min_points``:
    real people with fewer points after the crop are left out; ``max_occlusion``: KITTI's
    ``occluded`` at most this (0: fully visible only; people without the field are kept);
    ``seed``: every draw follows from it.
    """

    draws: int = Field(16, ge=1, le=1000)
    population: str = "realistic"
    motions: list[str] = Field(list(STREET_MOTIONS), min_length=1)
    carried_probability: float = Field(0.0, ge=0.0, le=1.0)
    margin_m: float = Field(0.2, ge=0.0, le=2.0)
    ground_clearance_m: float = Field(0.12, ge=0.0, le=1.0)
    min_points: int = Field(5, ge=1)
    max_occlusion: int = Field(0, ge=0, le=3)
    seed: int = Field(0, ge=0)

    @field_validator("population")
    @classmethod
    def _known_population(cls, v: str) -> str:
        return check_population(v)

    @field_validator("motions")
    @classmethod
    def _known_motions(cls, v: list[str]) -> list[str]:
        unknown = [m for m in v if m not in list_actions()]
        if unknown:
            raise ValueError(f"library actions ({', '.join(list_actions())}); unknown: {', '.join(unknown)}")
        return v


@dataclass
class MatchedPerson:
    """One real person and its simulated draws. ``real``: the real crop; ``sims``: one crop of the
    simulated sweep per draw (the same box, margin and ground removal); ``on_person``: per draw,
    the simulated points on the person alone (labelled as the person, not a mixed return: before
    the crop), how many of them lie inside the box grown by the margin, and the mixed returns
    labelled as the person (their range blends the person's with what lies behind); ``mount_height_m``: the simulated sensor's height above the
    ground; ``frame``: the real frame's id."""

    frame: str
    real: PersonCrop
    sims: list[PersonCrop]
    on_person: np.ndarray  # (draws, 3) int: unmixed person points, of which inside box + margin; mixed ones
    mount_height_m: float
    height_from: str


def real_people(frames: list[RealFrame], sensor, setup: MatchSetup) -> list[tuple[RealFrame, PersonCrop]]:
    """Every annotated person of ``frames`` that the comparison uses: visible enough
    (``max_occlusion``) and with at least ``min_points`` points after the crop."""
    out = []
    for frame in frames:
        for crop in crop_people(frame, margin_m=setup.margin_m, sensor=sensor, min_points=setup.min_points,
                                ground_clearance_m=setup.ground_clearance_m):
            occ = crop.occluded
            if occ is None or occ <= setup.max_occlusion:
                out.append((frame, crop))
    return out


def mount_height(frame: RealFrame, crop: PersonCrop) -> tuple[float, str]:
    """The sensor's height above the ground under the person, m, and where it came from."""
    a, b, c = crop.ground
    if crop.ground_fit == "fit":
        x, y = crop.box.centre[0], crop.box.centre[1]
        return float(-(a * x + b * y + c)), "ground fit"
    if frame.mount_height_m is not None:
        return float(frame.mount_height_m), "calibration"
    return float(-crop.box.bottom_z), "box bottom"


def match_people(people: list[tuple[RealFrame, PersonCrop]], sensor, setup: MatchSetup, progress: bool = False
                 ) -> list[MatchedPerson]:
    """The matched simulation of every real person (module docstring), deterministic from ``setup.seed``."""
    body = load_body("open")
    scene = load_scene(SCENE)
    out = []
    with tqdm(total=len(people) * setup.draws, desc="matched sweeps", unit="sweep", disable=not progress) as bar:
        for k, (frame, crop) in enumerate(people):
            out.append(_match_one(frame, crop, k, sensor, scene, body, setup, bar))
    return out


def _draw_people(crop: PersonCrop, k: int, body, setup: MatchSetup) -> list[tuple[np.ndarray, dict | None]]:
    """The draws' bodies for real person ``k``: the population's builds and outfits, every rest
    height the box's."""
    population = POPULATIONS[setup.population]
    seed = setup.seed * 100_003 + k
    betas = draw_betas(population, body, setup.draws, seed, np.random.default_rng([seed, 1]))
    betas = betas_for_heights(body, np.full(setup.draws, crop.height_m), betas)
    carried = (tuple(CARRIED), setup.carried_probability) if setup.carried_probability > 0 else None
    entries = population.clothing
    return [(b, draw_outfit(entries, (seed, i), carried=carried) if entries else None) for i, b in enumerate(betas)]


def _match_one(frame: RealFrame, crop: PersonCrop, k: int, sensor, scene, body, setup: MatchSetup, bar) -> MatchedPerson:
    height, height_from = mount_height(frame, crop)
    mount = (0.0, 0.0, scene.ground_z + height, 0.0, 0.0, 0.0)
    sim = Simulator(sensor, scene, mount=mount)
    static = sim.scan(0.0)
    rng = np.random.default_rng([setup.seed, k, 0x5EED])
    x, y = crop.box.centre[0], crop.box.centre[1]
    azimuth = float(np.arctan2(y, x))
    facing = np.degrees(crop.heading_rad - (azimuth + np.pi))  # place_motion: relative to facing the sensor
    path = {"type": "standing", "distance": float(np.hypot(x, y)), "azimuth_deg": float(np.degrees(azimuth)),
            "facing_deg": float((facing + 180.0) % 360.0 - 180.0)}
    period = 1.0 / sensor.rate_hz
    sims, on_person = [], []
    for i, (betas, outfit) in enumerate(_draw_people(crop, k, body, setup)):
        name = setup.motions[int(rng.integers(len(setup.motions)))]
        motion = on_the_spot(make_action(name, duration_s=3.0, fps=30.0, seed=setup.seed + 7919 * k + i))
        placed = place_motion(motion, path, sensor_xy=mount[:2], ground_z=scene.ground_z)
        person = Person(body, placed, betas, clothing=None if outfit is None else dress(body, betas, outfit))
        t0 = float(rng.integers(0, 20)) * period  # a random phase of the action
        pts = sim.sweep([person.instance()], t0, rng, scan=static)
        xyz = np.asarray(pts.xyz, dtype=np.float32)
        # rings as the real crop got them: the simulation's own where the file had them, else the
        # same beam-table assignment (its biases, e.g. a device's per-laser offsets, on both sides)
        ring = np.asarray(pts["ring"]).astype(np.int16) if crop.ring_source == "file" else None
        simulated = RealFrame(frame_id=f"{frame.frame_id}/sim{i}", index=i, source="simulation", points=xyz,
                              intensity=np.asarray(pts["intensity"], dtype=np.float32), ring=ring, boxes=[crop.box])
        sims.append(crop_box(simulated, 0, margin_m=setup.margin_m, sensor=sensor,
                             ground_clearance_m=setup.ground_clearance_m))
        on = np.asarray(pts["instance"]) == 1
        pure = on & (np.asarray(pts["mixed"]) == 0) if "mixed" in pts.fields else on  # mixed returns lie off the surface
        on_person.append((int(pure.sum()), int(crop.box.contains(xyz[pure], setup.margin_m).sum()), int((on & ~pure).sum())))
        bar.update(1)
    return MatchedPerson(frame.frame_id, crop, sims, np.array(on_person, dtype=np.int64), height, height_from)
