"""The action library: procedural, parametrised daily actions (the LiDARCap dataset's kind).

``make_action(name, duration_s, fps, speed, amplitude, variation, seed)`` -> a looping Motion
facing +x in the z-up world, starting near the origin, feet on z = 0. ``speed`` scales the tempo
(for locomotion: the travel speed, e.g. walking = 1.3 m/s x speed); ``amplitude`` scales the
main excursions (clamped to human limits); ``variation`` in [0, 1] adds per-seed changes of
tempo, posture and phase. The duration is covered by a whole number of cycles, so the motion
loops cleanly (``Motion.loop`` is True).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import lru_cache
from typing import Callable

import numpy as np

from simlidar.errors import fail
from simlidar.motion.library import actions
from simlidar.motion.library.rig import Rig
from simlidar.motion.motion import Motion


@dataclass(frozen=True)
class ActionSpec:
    fn: Callable
    period_s: float  # one cycle at speed 1
    description: str
    locomotion: bool = False
    flight: bool = False  # has airborne phases (both feet off the ground)


def _walk_period(speed: float) -> float:
    return 2.0 / (1.8 * np.sqrt(speed))  # cadence ~108 steps/min at 1.3 m/s, rising with speed


ACTIONS: dict[str, ActionSpec] = {
    "walking": ActionSpec(actions.walking, 1.11, "walking forward at 1.3 m/s x speed", locomotion=True),
    "running": ActionSpec(actions.running, 0.72, "running forward at 3.0 m/s x speed", locomotion=True, flight=True),
    "side_stepping": ActionSpec(actions.side_stepping, 1.2, "stepping sideways to the left at 0.5 m/s x speed", locomotion=True),
    "turning_around": ActionSpec(actions.turning_around, 4.4, "stepping on the spot through a full turn"),
    "standing": ActionSpec(actions.standing, 6.0, "standing idle, weight shifts and glances"),
    "looking_around": ActionSpec(actions.looking_around, 5.0, "standing, turning head and trunk left and right"),
    "phoning": ActionSpec(actions.phoning, 6.0, "standing with a phone at the right ear, gesturing"),
    "waving": ActionSpec(actions.waving, 1.5, "waving the raised right hand"),
    "clapping": ActionSpec(actions.clapping, 0.5, "clapping hands in front of the chest"),
    "boxing": ActionSpec(actions.boxing, 1.2, "boxing stance, left jab and right cross"),
    "raising_hands": ActionSpec(actions.raising_hands, 3.0, "raising both hands above the head and lowering them"),
    "arm_circles": ActionSpec(actions.arm_circles, 1.2, "arms out to the sides drawing circles"),
    "stretching": ActionSpec(actions.stretching, 6.0, "arms overhead, bending to the left and right"),
    "swimming": ActionSpec(actions.swimming, 1.8, "standing breaststroke arm strokes"),
    "bowing": ActionSpec(actions.bowing, 3.0, "bowing from the hips and straightening up"),
    "picking_up": ActionSpec(actions.picking_up, 3.5, "bending to pick something up from the floor with the right hand"),
    "squatting": ActionSpec(actions.squatting, 2.5, "deep squats, arms forward"),
    "sitting_down_standing_up": ActionSpec(actions.sitting_down_standing_up, 5.0, "sitting down on a 0.45 m seat and standing up"),
    "lunging": ActionSpec(actions.lunging, 4.0, "forward lunges, left then right"),
    "kicking": ActionSpec(actions.kicking, 2.0, "front kick with the right leg"),
    "jumping": ActionSpec(actions.jumping, 1.2, "vertical jumps on the spot", flight=True),
    "jumping_jacks": ActionSpec(actions.jumping_jacks, 1.0, "jumping jacks", flight=True),
}


def list_actions() -> list[str]:
    """Names of the library actions."""
    return list(ACTIONS)


def make_action(
    name: str, duration_s: float = 10.0, fps: float = 30.0, speed: float = 1.0, amplitude: float = 1.0,
    variation: float = 0.0, seed: int = 0, betas: np.ndarray | None = None,
) -> Motion:  # fmt: skip
    """Generate a library action as a looping Motion (see the module docstring for the parameters).
    The same arguments give the same motion: it is built once per process (a config check and
    every shard of a sequence ask for it again) and each call returns its own copy."""
    key = None if betas is None else tuple(np.asarray(betas, dtype=np.float64).reshape(-1).tolist())
    m = _built_action(name, float(duration_s), float(fps), float(speed), float(amplitude), float(variation), int(seed), key)
    return replace(m, poses=m.poses.copy(), trans=m.trans.copy(), betas=None if m.betas is None else m.betas.copy())


@lru_cache(maxsize=64)
def _built_action(name: str, duration_s: float, fps: float, speed: float, amplitude: float, variation: float, seed: int,
                  betas: tuple | None) -> Motion:  # fmt: skip
    betas = None if betas is None else np.asarray(betas)
    src = f"action {name!r}"
    if name not in ACTIONS:
        raise fail(src, "name", f"one of {list_actions()}")
    for field, value, lo, hi in (("duration_s", duration_s, 1e-3, 1e5), ("fps", fps, 1e-3, 1e4),
                                 ("speed", speed, 0.2, 3.0), ("amplitude", amplitude, 0.0, 2.0),
                                 ("variation", variation, 0.0, 1.0)):  # fmt: skip
        if not (np.isfinite(value) and lo <= value <= hi):
            raise fail(src, field, f"a number in [{lo}, {hi}], got {value}")
    spec = ACTIONS[name]
    rng = np.random.default_rng([int(seed), sum(map(ord, name))])
    tempo = speed * (1.0 + variation * 0.1 * rng.uniform(-1, 1))
    base = _walk_period(tempo) * spec.period_s / 1.11 if spec.locomotion else spec.period_s / tempo
    n = max(2, int(round(duration_s * fps)))
    cycles = max(1, int(round(n / fps / base)))
    period = n / fps / cycles
    t = np.arange(n) / fps
    amp = float(np.clip(amplitude * (1.0 + variation * 0.15 * rng.uniform(-1, 1)), 0.0, 2.0))
    phase0 = variation * rng.uniform(0, 1) if not spec.locomotion else 0.0
    ctx = actions.ActionContext(phase=t / period + phase0, period=period, amp=amp,
                                speed=speed if spec.locomotion else tempo, rng=rng, variation=variation)
    rig = Rig(t, betas)
    spec.fn(rig, ctx)
    motion = rig.finish(fps, name)
    motion.trans[:, :2] -= motion.trans[0, :2]
    return motion
