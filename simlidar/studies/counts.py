"""Simulated points on a person, setting by setting: one sensor (columns, noise) and one distance.

The person is the only moving thing: the static scene is cast once per sensor and mount
(``simlidar.simulate.simulator.Simulator``) and reused for every distance, pose, orientation and body. A sample is one
sweep of one person; a track is one (body, orientation) pair followed for ``frames``
consecutive sweeps at the sensor's rate. Distances are horizontal, from the sensor's foot to the
person's pelvis (what ``place_motion``'s ``standing`` path places), metres. World z-up.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
from pydantic import Field, field_validator

from simlidar.body import load_body
from simlidar.body.clothing import check_clothing_name, dress
from simlidar.body.population import POPULATIONS, check_population, draw_bodies
from simlidar.errors import fail
from simlidar.motion import list_actions, make_action, place_motion
from simlidar.scene import load_scene
from simlidar.schema import Schema
from simlidar.sensor import Sensor, world_from_sensor
from simlidar.simulate.people import Person
from simlidar.simulate.simulator import Simulator
from simlidar.studies.analytic import Silhouette, beams_on_body, expected_points, silhouette

NUM_PARTS = 24


class SweepSetup(Schema):
    """What stays fixed across a sweep's settings (validated like every config: ``simlidar.schema``).

    The default mount is the paper's scene 1 (5 m above the ground, tilted 12 deg down, as the
    ``patio`` scene) placed in ``open-field`` (no occluders), so a person 11-28 m away is seen
    head to foot. ``motion`` is a library action for every track (None: the population's
    actions, one per track in turn; ``mean``: standing); travelling actions are played on the spot
    (their travel removed, a treadmill) so the distance stays fixed. The bodies are drawn from
    ``population`` (``simlidar.body.population``: ``mean`` = body 1 the mean shape, bodies 2..K
    betas ~ N(0, 1), unclothed; ``paper`` = LiDARHuman26M's volunteers, clothed; ``realistic`` =
    NHANES 2015-2018 adults, half men, half women, in outfits of the catalogue) from ``seed``;
    ``bodies`` None is the population's own count; ``clothing`` (outfit or garment names, [] =
    unclothed) overrides the population's. Orientation j faces the sensor turned by
    360 j / orientations degrees.
    """

    motion: str | None = None
    bodies: int | None = Field(None, ge=1, le=1000)
    orientations: int = Field(4, ge=1, le=360)
    frames: int = Field(10, ge=1, le=100_000)
    scene: str = "open-field"
    mount_height_m: float = Field(5.0, gt=0.0, lt=100.0)
    pitch_deg: float = Field(12.0, ge=-60.0, le=60.0)
    body: str = "open"
    seed: int = Field(0, ge=0)
    block_columns: int = Field(1, ge=1, le=65536)
    population: str = "mean"
    clothing: list[str] | None = None

    @field_validator("population")
    @classmethod
    def _known_population(cls, v: str) -> str:
        return check_population(v)

    @field_validator("clothing")
    @classmethod
    def _known_clothing(cls, v: list[str] | None) -> list[str] | None:
        return v if v is None else [check_clothing_name(c) for c in v]

    @property
    def motions(self) -> tuple[str, ...]:
        """The tracks' actions, given in turn: ``motion``, or the population's (standing if none)."""
        return (self.motion,) if self.motion is not None else (POPULATIONS[self.population].motions or ("standing",))

    @property
    def body_count(self) -> int:
        """Bodies per setting: ``bodies``, or the population's own count."""
        return self.bodies if self.bodies is not None else POPULATIONS[self.population].bodies

    @property
    def clothing_label(self) -> str:
        """The clothing drawn per body, as the CSV records it: comma-joined names or ``none``."""
        c = POPULATIONS[self.population].clothing if self.clothing is None else self.clothing
        return ",".join(c) if c else "none"


@dataclass
class SettingResult:
    """Per-sample results of one setting (S samples = tracks x frames)."""

    sensor: str
    columns: int
    noise_m: float
    distance_m: float
    points: np.ndarray            # (S,) points on the person
    parts_visible: np.ndarray     # (S,) fraction of the 24 SMPL parts with >= 1 point
    analytic: np.ndarray          # (S,) expected_points for each sample's silhouette
    beam_count: np.ndarray        # (S,) beams inside the body's elevation interval (analytic)
    metrics: dict[str, float] = field(default_factory=dict)
    population: str = "mean"      # the setup's population and clothing (SweepSetup.clothing_label)
    clothing: str = "none"
    unmixed: np.ndarray | None = None  # (S,) points on the person from it alone (not mixed with another surface)

    def row(self) -> dict[str, float | int | str]:
        p = self.points
        return {
            "sensor": self.sensor, "columns": self.columns, "noise_m": self.noise_m, "distance_m": self.distance_m,
            "samples": len(p), "points_mean": float(p.mean()), "points_min": int(p.min()), "points_max": int(p.max()),
            "points_std": float(p.std()), "points_analytic": float(self.analytic.mean()),
            "sim_over_analytic": float(p.mean() / self.analytic.mean()) if self.analytic.mean() > 0 else float("nan"),
            "beams_on_body": float(self.beam_count.mean()), "parts_visible_mean": float(self.parts_visible.mean()),
            "parts_visible_min": float(self.parts_visible.min()), "population": self.population,
            "clothing": self.clothing,
            "points_unmixed_mean": float((p if self.unmixed is None else self.unmixed).mean()), **self.metrics,
        }


def sweep_mount(setup: SweepSetup, ground_z: float) -> tuple[float, float, float, float, float, float]:
    """The sensor mount (x, y, z, roll, pitch, yaw), metres and radians."""
    return (0.0, 0.0, ground_z + setup.mount_height_m, 0.0, float(np.radians(setup.pitch_deg)), 0.0)


def on_the_spot(motion):
    """A motion with its horizontal travel removed (least-squares linear drift of the root), so a
    walk becomes a walk on a treadmill; on-the-spot motions are unchanged up to their drift."""
    t = motion.times
    xy = motion.trans[:, :2]
    if len(t) < 2:
        return replace(motion, loop=False)
    coef = np.polyfit(t, xy, 1)  # (2, 2): slope, intercept per axis
    trans = motion.trans.copy()
    trans[:, :2] = xy - np.outer(t, coef[0])
    return replace(motion, trans=trans, loop=False)


@dataclass
class Track:
    """One (body, orientation): its on-the-spot motion, betas, facing and azimuth, degrees, and
    the body's clothing (``simlidar.body.clothing.ClothedBody``, None: unclothed)."""

    motion: object
    betas: np.ndarray
    facing_deg: float
    azimuth_deg: float = 0.0
    clothing: object | None = None

    @property
    def direction(self) -> np.ndarray:
        """(3,) horizontal unit vector from the sensor towards the person, world frame."""
        a = np.radians(self.azimuth_deg)
        return np.array([np.cos(a), np.sin(a), 0.0])


def make_tracks(setup: SweepSetup, body, duration_s: float, column_step_deg: float) -> list[Track]:
    """The (body, orientation) tracks of a setup, deterministic from ``setup.seed``; ``body`` is
    the ``simlidar.body.BodyModel`` the population's shapes and clothing are drawn for.

    Each track stands at a small azimuth, stratified over one column step around 0
    (track j of n in [(j/n - 1/2), ((j+1)/n - 1/2)) x step), so the columns' phase on the body
    is sampled instead of fixed: a person narrower than a column step would otherwise get
    all or nothing in every sweep. The analytic count is the mean over that phase.
    """
    for m in setup.motions:
        if m not in list_actions():
            raise fail("sweep", "--motion", f"one of {', '.join(list_actions())}, got {m!r}")
    rng = np.random.default_rng(setup.seed)
    clothing = None if setup.clothing is None else tuple(setup.clothing)
    people = draw_bodies(POPULATIONS[setup.population], body, setup.body_count, setup.seed, rng, clothing)
    tracks = []
    n = len(people) * setup.orientations
    phase = (np.arange(n) + rng.uniform(0.0, 1.0, n)) / n - 0.5
    phase = phase[rng.permutation(n)]
    motions: dict[tuple[str, int], object] = {}
    for k, (b, outfit) in enumerate(people):
        clothed = None if outfit is None else dress(body, b, outfit)
        for j in range(setup.orientations):
            name = setup.motions[len(tracks) % len(setup.motions)]
            if (name, k) not in motions:
                motions[name, k] = on_the_spot(make_action(name, duration_s=duration_s + 1.0, fps=30.0, seed=setup.seed + k))
            az = float(phase[len(tracks)] * column_step_deg)
            tracks.append(Track(motions[name, k], b, 360.0 * j / setup.orientations, az, clothed))
    return tracks


class CountSweep:
    """Simulates settings for one sensor (fixed rays): cast the static scene once, then any
    distance. ``sensor`` carries the columns and the return model (noise, drop) to use."""

    def __init__(self, sensor: Sensor, setup: SweepSetup, body=None, scene=None):
        self.sensor = sensor
        self.setup = setup
        self.scene = scene if scene is not None else load_scene(setup.scene)
        self.body = body if body is not None else load_body(setup.body)
        self.mount = sweep_mount(setup, self.scene.ground_z)
        self.T = world_from_sensor(self.mount)
        self.sim = Simulator(sensor, self.scene, mount=self.mount)
        self.static = self.sim.scan(0.0)
        self.tracks = make_tracks(setup, self.body, setup.frames / sensor.rate_hz, 360.0 / sensor.columns)
        self._silhouettes: dict[tuple[int, int], Silhouette] = {}

    def with_returns(self, sensor: Sensor) -> CountSweep:
        """The same rays and static hits with another return model (noise, drop): ``sensor`` must
        differ from this one only in those fields."""
        other = object.__new__(CountSweep)
        other.__dict__.update(self.__dict__)
        other.sensor = sensor
        other.static = replace(self.static, sensor=sensor)
        return other

    def person(self, track: Track, distance_m: float):
        """The ``Person`` of ``track`` standing ``distance_m`` from the sensor at the track's azimuth."""
        placed = place_motion(track.motion, {"type": "standing", "distance": float(distance_m), "azimuth_deg": track.azimuth_deg,
                                             "facing_deg": track.facing_deg},
                              sensor_xy=self.mount[:2], ground_z=self.scene.ground_z)
        return Person(self.body, placed, track.betas, clothing=track.clothing)

    def run(self, distances_m: list[float], rng: np.random.Generator, progress=None,
            capture_factory=None) -> list[SettingResult]:
        """Simulate every sample at every distance; one ``SettingResult`` per distance.

        Track by track: the person is posed once per firing time (at the first distance) and
        translated to the others, exact because placing a person at another distance on the same
        azimuth (facing the sensor turned by the same angle) is a pure radial translation. ``capture_factory()`` (a
        ``CaptureEval`` per distance) also scores a model on the clouds.
        """
        distances = [float(d) for d in distances_m]
        frames = self.setup.frames
        n = len(self.tracks) * frames
        shape = (len(distances), n)
        points, parts, unmixed = np.zeros(shape, dtype=np.int64), np.zeros(shape), np.zeros(shape, dtype=np.int64)
        analytic, beams = np.zeros(shape), np.zeros(shape)
        captures = [capture_factory() for _ in distances] if capture_factory is not None else None
        period = 1.0 / self.sensor.rate_hz
        sensor_z, pitch = self.mount[2], self.mount[4]
        for ti, track in enumerate(self.tracks):
            ref = self.person(track, distances[0])
            cache = PoseCache(ref)
            for di, d in enumerate(distances):
                offset = (d - distances[0]) * track.direction
                person = ref if di == 0 or captures is None else self.person(track, d)  # captures score its ground truth
                base = ref.instance()
                joints = None if base.joints_fn is None else lambda t, o=offset, j=base.joints_fn: j(t) + o
                inst = replace(base, pose_fn=lambda t, o=offset: cache.vertices(t) + o,
                               root_fn=lambda t, o=offset: ref.state_at(t)[1] + o, joints_fn=joints)
                for f in range(frames):
                    i = ti * frames + f
                    pts = self.sim.sweep([inst], f * period, rng, scan=self.static, block_columns=self.setup.block_columns)
                    on = pts["instance"] == 1
                    points[di, i] = int(on.sum())
                    unmixed[di, i] = int((on & (pts["mixed"] == 0)).sum()) if "mixed" in pts.fields else points[di, i]
                    parts[di, i] = len(np.unique(pts["body_part"][on])) / NUM_PARTS
                    t = float(pts.person_time_s[0])
                    if (ti, f) not in self._silhouettes:
                        verts = cache.vertices(np.array([t]))[0]
                        self._silhouettes[(ti, f)] = silhouette(verts, inst.faces, track.direction)
                    sil = self._silhouettes[(ti, f)]
                    h = sensor_z - sil.bottom_m
                    analytic[di, i] = expected_points(self.sensor, d, h, pitch, sil.height_m, sil.width_m)
                    beams[di, i] = beams_on_body(self.sensor, d, h, pitch, sil.height_m)
                    if captures is not None and on.any():  # a frame without points has no cloud to score
                        captures[di].add(ti, pts.xyz[on], person, t, self.T)
                    if progress is not None:
                        progress.update(1)
        results = []
        for di, d in enumerate(distances):
            r = SettingResult(self.sensor.name, self.sensor.columns, self.sensor.return_model.noise_sigma_a_m, d, points[di],
                              parts[di], analytic[di], beams[di], population=self.setup.population,
                              clothing=self.setup.clothing_label, unmixed=unmixed[di])
            if captures is not None:
                r.metrics = captures[di].score(self.sensor.rate_hz)
            results.append(r)
        return results


class PoseCache:
    """World vertices of what the sensor sees of one person (``Person.surface``: clothed or not),
    posed once per distinct time (s) and kept (float64, metres)."""

    def __init__(self, person):
        self.person = person
        self._verts: dict[float, np.ndarray] = {}

    def vertices(self, times_s: np.ndarray) -> np.ndarray:
        """(len(times), V, 3) vertices at absolute times ``times_s``."""
        times = [float(t) for t in np.asarray(times_s, dtype=np.float64).reshape(-1)]
        missing = sorted({t for t in times if t not in self._verts})
        if missing:
            verts = self.person.surface(np.array(missing))
            self._verts.update(zip(missing, verts))
        return np.stack([self._verts[t] for t in times])
