"""The simulator: one sensor in one scene on one platform, any sweep of it.

``Simulator`` composes the stages (``simlidar.simulate.sweep``): it owns the scene scan — the
static scene cast once for a sensor on a static mount whose pattern repeats (``cast_static``),
or each sweep's own cast for a moving platform or a pattern that continues from frame to frame
(``prepare_moving`` once, ``cast_moving`` per sweep) — and simulates sweeps through it
(``simulate_sweep``). ``simlidar generate`` (per shard, ``simlidar.generate.shard``),
``simlidar scan`` and the count sweeps (``simlidar.studies.counts``) all go through it.
"""

from __future__ import annotations

import numpy as np

from simlidar.platform import StaticPlatform
from simlidar.scene import Scene
from simlidar.sensor import Sensor, world_from_sensor
from simlidar.sensor.patterns import make_pattern
from simlidar.simulate.bodies import BodyInstance
from simlidar.simulate.points import SweepPoints
from simlidar.simulate.scene_scan import MovingScene, SceneScan, cast_moving, cast_static, prepare_moving
from simlidar.simulate.sweep import simulate_sweep


class Simulator:
    """``sensor`` in ``scene`` on ``platform`` (a ``simlidar.platform.Platform``; None: the scene's
    mount, or ``mount`` (x, y, z, roll, pitch, yaw in metres/radians) when given); the static
    scene cast through ``backend``."""

    def __init__(self, sensor: Sensor, scene: Scene, platform=None, mount=None, backend: str = "default"):
        self.sensor, self.scene = sensor, scene
        if platform is None and not make_pattern(sensor).repeats:  # each sweep its own rays: cast per sweep
            platform = StaticPlatform(world_from_sensor(mount if mount is not None else scene.sensor_mount))
        self.platform = platform
        self.moving: MovingScene | None = None
        self.static: SceneScan | None = None
        if platform is not None:
            self.moving = prepare_moving(sensor, scene, platform, backend=backend)
        else:
            self.static = cast_static(sensor, scene, mount=mount, backend=backend)

    @property
    def scene_scan(self) -> SceneScan | MovingScene:
        """The cached static scan, or the moving scene that casts each sweep."""
        return self.static if self.static is not None else self.moving

    @property
    def world_from_sensor(self) -> np.ndarray:
        """(4,4) the sensor's pose at t = 0."""
        return self.scene_scan.world_from_sensor

    def scan(self, t0: float) -> SceneScan:
        """The scene scan of the sweep starting at absolute time ``t0`` (s)."""
        return self.static if self.static is not None else cast_moving(self.moving, float(t0))

    def sweep(self, bodies: list[BodyInstance], t0: float, rng: np.random.Generator, scan: SceneScan | None = None,
              **options) -> SweepPoints:
        """The sweep starting at ``t0`` (s) with people ``bodies`` (``simulate_sweep``; ``options``:
        its ``block_columns``, ``margin_m``, ``body_caster``, ``scope``, ``plans``); ``scan`` a
        scan of this sweep made beforehand (``scan(t0)``)."""
        return simulate_sweep(scan if scan is not None else self.scan(t0), bodies, t0, rng, **options)
