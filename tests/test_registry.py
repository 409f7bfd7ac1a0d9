"""A new kind is one class: a test registers a scan pattern, a platform and a beam model of its
own (``simlidar.registry``) and runs them through config validation, generation and the files'
records, end to end, without touching the simulator.

- ``line2d``: a single-line 2-D scanner (one laser sweeping a flat fan, as a SICK LMS does, tilted
  down by its one laser's elevation),
  validated as a sensor file's ``pattern`` section;
- ``lift``: a platform rising vertically at constant speed, validated as a sensor entry's
  ``platform``, recorded in the file and rebuilt by ``from_record`` for ``points_in_world``;
- ``test-counting``: a people caster (the clustered caster, counting its casts), chosen by a
  config's ``simulation.people_caster`` and giving the clustered caster's bytes.

Backends and placements of the test's own are registered in their tests below.
"""

from __future__ import annotations

import json
from typing import Literal

import h5py
import numpy as np
import pytest
import yaml
from pydantic import Field

from simlidar.errors import SimlidarError
from simlidar.formats import points_in_world
from simlidar.platform import PLATFORMS, Platform, pose_matrices
from simlidar.schema import Schema
from simlidar.sensor.beams import BEAM_MODELS, BeamModel, ReturnPart
from simlidar.sensor.patterns import PATTERNS, OneLaser
from simlidar.sensor.rays import SweepRays
from simlidar.sensor.waveform import pulse_returns
from test_moving_sensor import _triangle_distance  # tests/ is on the path (pytest rootdir conftest)


class Line2DSection(OneLaser, Schema):  # one laser: shot_rate_hz makes the columns
    type: Literal["line2d"]
    fov_deg: float = Field(gt=0.0, le=360.0)
    shot_rate_hz: float = Field(gt=0.0)


class Line2DPattern:
    type = "line2d"
    Section = Line2DSection
    angular_grid = False
    repeats = True

    def __init__(self, sensor, frame_index: int = 0):
        self.sensor = sensor
        self.fov = np.radians(sensor.pattern.section.fov_deg)

    @property
    def frame_period_s(self) -> float:
        return 1.0 / self.sensor.rate_hz

    @property
    def rays_per_frame(self) -> int:
        return self.sensor.columns

    def rays(self, t_start_s: float = 0.0, t_end_s: float | None = None) -> SweepRays:
        shot = np.arange(self.sensor.columns)
        time = shot / self.sensor.pattern.section.shot_rate_hz
        end = self.frame_period_s if t_end_s is None else t_end_s
        keep = (time >= t_start_s) & (time < end)
        shot, time = shot[keep], time[keep]
        az = -0.5 * self.fov + self.fov * shot / max(1, self.sensor.columns - 1)
        el = self.sensor.elevation_rad[0]  # the fan's tilt
        dirs = np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.full_like(az, np.sin(el))], axis=1)
        n = len(shot)
        return SweepRays(origins=np.zeros((n, 3)), directions=dirs, time_s=time, column=shot.astype(np.int32),
                         laser=np.zeros(n, np.int16), ring=np.zeros(n, np.int16), azimuth_rad=az)

    def frame_rays(self) -> SweepRays:
        return self.rays()


class LiftSection(Schema):
    type: Literal["lift"]
    speed_mps: float = Field(ge=0.0, le=5.0)


class LiftPlatform(Platform):
    type = "lift"
    Section = LiftSection

    def __init__(self, start: np.ndarray, speed_mps: float):
        self.start, self.speed = np.asarray(start, dtype=np.float64), float(speed_mps)

    def world_from_sensor(self, times_s: np.ndarray) -> np.ndarray:
        t = np.asarray(times_s, dtype=np.float64).reshape(-1)
        pos = self.start[:3, 3] + np.outer(t, [0.0, 0.0, self.speed])
        return pose_matrices(np.broadcast_to(self.start[:3, :3], (len(t), 3, 3)), pos)

    def record(self) -> dict:
        return {"type": "lift", "start_world_from_sensor": self.start.tolist(), "speed_mps": self.speed}

    @classmethod
    def build(cls, section, mount, people=None, span_s=(0.0, 1.0)) -> LiftPlatform:
        return cls(mount, section.speed_mps)

    @classmethod
    def from_record(cls, record: dict) -> LiftPlatform:
        return cls(np.asarray(record["start_world_from_sensor"]), record["speed_mps"])


@pytest.fixture
def kinds():
    PATTERNS.register(Line2DPattern)
    PLATFORMS.register(LiftPlatform)
    yield
    PATTERNS.unregister("line2d")
    PLATFORMS.unregister("lift")


def _sensor_file(tmp_path):
    path = tmp_path / "line2d.yaml"
    path.write_text(yaml.safe_dump({
        "name": "line2d", "pattern": {"type": "line2d", "fov_deg": 120.0, "shot_rate_hz": 20000.0},
        "elevation_deg": [-8.0], "columns": 1000, "rate_hz": 20.0, "direction": "ccw", "start_azimuth_deg": 0.0,
        "min_range_m": 0.1, "max_range_m": 60.0}))
    return path


def test_registered_kinds_run_end_to_end(tmp_path, kinds):
    from simlidar.generate.config import load_generation_config
    from simlidar.generate.shard import build_shard, run_shard, shard_path

    cfg = load_generation_config({
        "duration_s": 0.1, "seed": 3, "scenes": ["street"], "motions": ["waving"], "bodies": {"population": "mean"},
        "sensors": [{"preset": str(_sensor_file(tmp_path)), "platform": {"type": "lift", "speed_mps": 2.0}}],
        "placements": [{"type": "standing", "distance": 6.0, "azimuth_deg": 10.0}],
        "simulation": {"noise": False, "store": "all"}, "export": {"lidarcap": False}}, source="registry test")
    spec = cfg.shards[0]
    run_shard(spec, tmp_path, json.dumps(cfg.raw))
    path = shard_path(tmp_path, spec)
    _, scene, people, _ = build_shard(spec)
    with h5py.File(path) as f:
        assert yaml.safe_load(f.attrs["sensor"])["pattern"] == {"type": "line2d", "fov_deg": 120.0, "shot_rate_hz": 20000.0}
        assert json.loads(f.attrs["platform"])["type"] == "lift"
        assert np.all(f["points/laser"][:] == 0) and len(f["points/x"]) > 200
        a, b = f["frames/offsets"][0], f["frames/offsets"][1]
        geom, prim, inst = f["points/geom_id"][a:b], f["points/prim_id"][a:b], f["points/instance"][a:b]
        t = f["frames/time_s"][0] + f["points/time"][a:b].astype(np.float64)
        z_start, z_end = f["frames/world_from_sensor"][0][2, 3], f["frames/world_from_sensor_end"][0][2, 3]
    assert z_end - z_start == pytest.approx(2.0 / 20.0)  # the lift rose 0.1 m during the sweep
    pw = points_in_world(path, 0)
    static = geom < len(scene.meshes)
    for gi in np.unique(geom[static]):
        sel = static & (geom == gi)
        m = scene.meshes[gi]
        tri = np.asarray(m.vertices, dtype=np.float64)[np.asarray(m.faces)[prim[sel]]]
        assert _triangle_distance(pw[sel], tri[:, 0], tri[:, 1], tri[:, 2]).max() < 1e-3
    on = inst == 1
    assert on.sum() >= 5  # the fan crosses the person at the sensor's height
    verts, _ = people[0].posed(t[on])
    tri = verts[np.arange(on.sum())[:, None], people[0].body.faces_np[prim[on]]]
    assert _triangle_distance(pw[on], tri[:, 0], tri[:, 1], tri[:, 2]).max() < 1e-3


def test_a_registered_kind_is_validated_by_its_own_section(tmp_path, kinds):
    from simlidar.generate.config import load_generation_config
    from simlidar.sensor import load_sensor

    with pytest.raises(SimlidarError, match=r"pattern\.fov_deg: expected less than or equal to 360"):
        load_sensor(_sensor_file(tmp_path), yaml_overrides={"pattern": {"type": "line2d", "fov_deg": 400.0, "shot_rate_hz": 2e4}})
    with pytest.raises(SimlidarError, match=r"sensors\[0\]\.platform\.speed_mps: expected less than or equal to 5"):
        load_generation_config({"sensors": [{"preset": "vlp-16", "platform": {"type": "lift", "speed_mps": 9.0}}],
                                "scenes": ["street"], "motions": ["walking"]}, source="x.yaml")


def test_an_unregistered_type_names_the_registered_ones():
    from simlidar.generate.config import load_generation_config

    with pytest.raises(SimlidarError, match=r"platform\.type: expected one of attached, linear, static, trajectory, found 'lift'"):
        load_generation_config({"sensors": [{"preset": "vlp-16", "platform": {"type": "lift", "speed_mps": 1.0}}],
                                "scenes": ["street"], "motions": ["walking"]}, source="x.yaml")
    with pytest.raises(ValueError, match="already registered"):
        class Other(LiftPlatform):
            type = "linear"
        PLATFORMS.register(Other)


class _CountingEmbree:
    """A backend kind of the test's own: embree, counting the casters it makes."""

    type = "test-embree"
    package = "embreex"
    made = 0

    @classmethod
    def caster(cls):
        from simlidar.raycast.embree_backend import EmbreeCaster

        cls.made += 1
        return EmbreeCaster()


def test_a_registered_backend_runs_a_generation_with_the_builtin_ones_bytes(tmp_path):
    """A new ray-casting backend is one registered class: a config selects it by name
    (simulation.backend), and it gives the bytes of the backend it wraps."""
    pytest.importorskip("embreex")
    from simlidar.generate.config import load_generation_config
    from simlidar.generate.shard import run_shard
    from simlidar.raycast.factory import BACKENDS, available_backends

    BACKENDS.register(_CountingEmbree)
    try:
        assert "test-embree" in available_backends()
        base = {"seed": 2, "duration_s": 0.1, "sensors": [{"preset": "vlp-16", "columns": 256}], "scenes": ["patio"],
                "motions": ["walking"], "bodies": {"population": "mean"}, "placements": [{"type": "standing", "distance": 12.0}]}
        out = {}
        for backend in ("embree", "test-embree"):
            cfg = load_generation_config({**base, "simulation": {"backend": backend}}, source="test")
            entry = run_shard(cfg.shards[0], tmp_path / backend)
            with h5py.File(tmp_path / backend / entry["file"]) as f:
                out[backend] = {k: f["points"][k][()] for k in f["points"]}
        assert _CountingEmbree.made >= 1
        assert out["embree"].keys() == out["test-embree"].keys()
        for k, v in out["embree"].items():
            np.testing.assert_array_equal(v, out["test-embree"][k], err_msg=k)
    finally:
        BACKENDS.unregister("test-embree")
    with pytest.raises(SimlidarError, match="simulation.backend"):
        load_generation_config({"simulation": {"backend": "test-embree"}}, source="test")


def test_a_registered_placement_puts_people_where_it_says(tmp_path):
    """A new placement is one registered class: a config names it, its section validates the
    entry (errors named by its own keys), and people stand where its polyline starts."""
    from typing import Literal

    from simlidar.generate.config import load_generation_config
    from simlidar.motion import kinematics
    from simlidar.placement import PLACEMENTS, Placement, PlacementSection
    from simlidar.simulate.people import placed_motion

    @PLACEMENTS.register
    class Spot(Placement):
        """At a world point (x, y), facing the sensor."""

        type = "test_spot"
        stands = True

        class Section(PlacementSection):
            type: Literal["test_spot"]
            x: float = Field(gt=0.0)
            y: float

        def polyline(self, sensor, length, rng):
            p = np.array([self.section.x, self.section.y])
            return np.stack([p, p + (sensor - p) / np.linalg.norm(sensor - p)])

    try:
        cfg = load_generation_config({"scenes": ["open-field"], "motions": ["standing"], "bodies": {"population": "mean"},
                                      "placements": [{"type": "test_spot", "x": 14.0, "y": 3.0}]}, source="test")
        person = cfg.shards[0].people[0]
        motion = placed_motion(person, cfg.shards[0].scene, 1.0)
        pelvis = motion.trans[0] + kinematics.rest_joints(motion.betas)[0]  # the root joint at rest, as place_motion
        np.testing.assert_allclose(pelvis[:2], [14.0, 3.0], atol=1e-9)
        with pytest.raises(SimlidarError, match=r"placements\[0\]\.x"):
            load_generation_config({"placements": [{"type": "test_spot", "x": -1.0, "y": 0.0}]}, source="test")
    finally:
        PLACEMENTS.unregister("test_spot")


class PeopleOnlyBeam(BeamModel):
    """A beam model of the test's own: the thin ray's people cast, returns from people only."""

    type = "people_only"
    any_pattern = True
    calls = 0

    def sweep_returns(self, sweep, caster, rng):
        PeopleOnlyBeam.calls += 1
        for k, body, plan in sweep.people:
            sweep.keep_nearer(sweep.person_hits(caster, body, plan), caster, body, plan, k)
        on_people = np.flatnonzero(sweep.instance > 0)
        ret = pulse_returns(sweep.sensor, sweep.t, sweep.strength, sweep.geom, on_people, rng)
        return [ReturnPart(ret, ret.ray, sweep.tables)]


def test_a_registered_beam_model_runs_a_generation(tmp_path):
    """A new beam model is one registered class: a sensor file names it (``beam.model``, or the
    shorthand ``beam: name``), the loaded sensor carries it, and the simulation calls it for the
    sweep's people cast and returns, with no branch on its name."""
    from dataclasses import dataclass

    from simlidar.generate.config import load_generation_config
    from simlidar.generate.shard import run_shard
    from simlidar.sensor import load_sensor, with_overrides

    kind = BEAM_MODELS.register(dataclass(frozen=True)(PeopleOnlyBeam))
    try:
        points = {}
        for beam in ("thin", "people_only"):
            path = tmp_path / f"{beam}.yaml"
            path.write_text(yaml.safe_dump({"base": "vlp-16", "name": beam, "beam": beam}))
            if beam == "people_only":
                sensor = load_sensor(path)
                assert type(sensor.beam) is kind and sensor.beam.model == "people_only"
                assert with_overrides(sensor, beam={"model": "thin"}).beam.model == "thin"
            cfg = load_generation_config({
                "seed": 2, "duration_s": 0.1, "sensors": [{"preset": str(path), "columns": 512}], "scenes": ["street"],
                "motions": ["waving"], "bodies": {"population": "mean"},
                "placements": [{"type": "standing", "distance": 6.0, "azimuth_deg": 10.0}],
                "simulation": {"store": "all", "noise": False}, "export": {"lidarcap": False}}, source="registry test")
            entry = run_shard(cfg.shards[0], tmp_path / beam)
            with h5py.File(tmp_path / beam / entry["file"]) as f:
                assert (yaml.safe_load(f.attrs["sensor"]).get("beam") or {"model": "thin"})["model"] == beam
                points[beam] = {k: f["points"][k][()] for k in ("x", "y", "z", "instance", "body_vertex")}
        assert PeopleOnlyBeam.calls >= 1
        thin, mine = points["thin"], points["people_only"]
        on = thin["instance"] > 0
        assert on.sum() > 20 and np.all(mine["instance"] == 1)  # the person's points only: the thin ray's
        for k in thin:
            np.testing.assert_array_equal(mine[k], thin[k][on], err_msg=k)
    finally:
        BEAM_MODELS.unregister("people_only")
    with pytest.raises(SimlidarError, match=r"beam\.model: expected one of thin, edge, subrays, found 'people_only'"):
        load_sensor("vlp-16", yaml_overrides={"beam": {"model": "people_only"}})


class _CountingCaster:
    """A people caster kind of the test's own: the clustered caster, counting its casts."""

    type = "test-counting"
    any_rays = True
    batched = False
    threaded = False
    per_scan = True
    casts = 0

    def __init__(self, inner):
        self.inner, self.name = inner, "test-counting"

    @classmethod
    def for_scan(cls, scan):
        from simlidar.raycast.clustered import ClusteredPosedCaster

        return cls(ClusteredPosedCaster.for_scan(scan))

    def cast_posed(self, mesh, origins, directions, t_max=np.inf):
        type(self).casts += 1
        return self.inner.cast_posed(mesh, origins, directions, t_max)


def test_a_registered_people_caster_runs_a_generation_with_the_clustered_bytes(tmp_path):
    """A new people caster is one registered class: a config selects it by name
    (simulation.people_caster), the shard casts every person through it, and it gives the bytes
    of the caster it wraps, on a static sensor and on a moving one."""
    from simlidar.generate.config import load_generation_config
    from simlidar.generate.shard import run_shard
    from simlidar.raycast import PEOPLE_CASTERS

    PEOPLE_CASTERS.register(_CountingCaster)
    try:
        base = {"seed": 2, "duration_s": 0.2, "scenes": ["patio"], "motions": ["walking"], "bodies": {"population": "mean"},
                "placements": [{"type": "standing", "distance": 8.0, "azimuth_deg": 0.0}]}
        for moving in (False, True):
            sensor = {"preset": "vlp-16", "columns": 256, **({"platform": {"type": "linear", "speed_mps": 1.0}} if moving else {})}
            out = {}
            for caster in ("clustered", "test-counting"):
                cfg = load_generation_config({**base, "sensors": [sensor], "simulation": {"people_caster": caster}}, source="test")
                folder = tmp_path / f"{caster}-{moving}"
                entry = run_shard(cfg.shards[0], folder)
                with h5py.File(folder / entry["file"]) as f:
                    out[caster] = {k: f["points"][k][()] for k in f["points"]}
            assert _CountingCaster.casts >= cfg.shards[0].n_frames  # every sweep's person
            assert np.count_nonzero(out["test-counting"]["instance"] == 1) >= 5  # the person is seen
            for k, v in out["clustered"].items():
                np.testing.assert_array_equal(v, out["test-counting"][k], err_msg=k)
            _CountingCaster.casts = 0
    finally:
        PEOPLE_CASTERS.unregister("test-counting")
    with pytest.raises(SimlidarError, match="simulation.people_caster: expected one of auto, angular"):
        load_generation_config({"simulation": {"people_caster": "test-counting"}}, source="test")
    with pytest.raises(TypeError, match="needs threaded, per_scan"):
        class Incomplete:
            type, any_rays, batched = "test-incomplete", True, False

            def for_scan(self, scan): ...

            def cast_posed(self, mesh, origins, directions, t_max=np.inf): ...
        PEOPLE_CASTERS.register(Incomplete)
