"""The procedural daily actions. Each generator fills a ``Rig`` for phases ``c.phase`` (cycles, any real).

A generator's motion is periodic in the phase (period ``c.period`` s), so library motions loop.
Amplitude ``c.amp`` scales the main excursions; ``c.jit(scale)`` gives a per-seed constant
offset proportional to the variation. Locomotion sets foot world targets that stay fixed while a
foot is planted; the pelvis then moves at exactly the requested speed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from simlidar.motion.library.rig import GRAVITY_MPS2, Rig, periodic, smooth

TAU = 2 * np.pi


@dataclass
class ActionContext:
    phase: np.ndarray  # phase in cycles (t / period)
    period: float
    amp: float
    speed: float
    rng: np.random.Generator
    variation: float

    @property
    def cycle_fraction(self) -> np.ndarray:
        """The phase within its cycle, in [0, 1)."""
        return np.mod(self.phase, 1.0)

    def jit(self, scale: float) -> float:
        return float(self.variation * scale * self.rng.standard_normal())


def _stand(rig: Rig, c: ActionContext, height_drop=0.0, sway=0.01, width=1.0, stagger=0.0):
    """Feet planted side by side (``stagger`` m: left foot forward), gentle sway; returns ankle targets."""
    w = rig.stance_width * width
    h = rig.ankle_height
    al = np.tile([w, h, stagger / 2], (rig.n, 1))
    ar = np.tile([-w, h, -stagger / 2], (rig.n, 1))
    sx = sway * np.sin(TAU * c.phase + c.jit(1.0))
    rig.pelvis = np.stack([sx, np.zeros(rig.n), np.zeros(rig.n)], -1)
    y = rig.stance_height([al, ar], reach=0.985) - height_drop
    rig.pelvis[:, 1] = y
    return al, ar


def _finish_stand(rig: Rig, al, ar, pitch=0.0, yaw=0.0, roll=0.0):
    rig.set_pelvis(rig.pelvis, pitch=pitch, yaw=yaw, roll=roll)
    rig.place_feet(al, ar)


def _gait(rig: Rig, c: ActionContext, v: float, duty: float, clearance: float, reach: float, lateral=False):
    """Planted-foot gait along +z (or +x if lateral) at speed v (m/s). Returns ankle targets, lift."""
    n, P = rig.n, c.period
    stride = v * P
    ankles, swing_u = [], []
    for k, off in enumerate((0.0, 0.5)):
        phk = c.phase - off
        cyc, f = np.floor(phk), np.mod(phk, 1.0)
        u = np.clip((f - duty) / (1 - duty), 0, 1)
        along = stride * (cyc + duty / 2 + smooth(u)) + off * stride
        if lateral:  # side-stepping: both feet share the stepping, the width is kept
            along = stride * (cyc + smooth(np.clip((f - 0.0) / 0.35, 0, 1))) + off * stride
            u = np.clip(f / 0.35, 0, 1) * (f < 0.35)
            rig.contact[:, k] = f >= 0.35
        else:
            rig.contact[:, k] = f < duty
        height = rig.ankle_height + clearance * np.sin(np.pi * u) * (u > 0)
        side = 1.0 if k == 0 else -1.0
        w = rig.stance_width * (0.95 if lateral else 0.65)
        a = np.zeros((n, 3))
        if lateral:
            a[:, 0], a[:, 2] = along + side * w, 0.0
        else:
            a[:, 0], a[:, 2] = side * w, along
        a[:, 1] = height
        ankles.append(a)
        swing_u.append(u)
    t = c.phase * P
    mean_along = np.mean([(a[:, 0] if lateral else a[:, 2]) for a in ankles], axis=0)
    centre = np.mean(mean_along - v * t) if n else 0.0
    pelvis = np.zeros((n, 3))
    pelvis[:, 0 if lateral else 2] = v * t + centre
    rig.pelvis = pelvis
    y = rig.stance_height(ankles, reach=reach)
    flight = ~rig.contact.any(1)
    lift = np.zeros(n)
    if flight.any():  # ballistic flight between the takeoff and the landing height
        tf = (0.5 - duty) * P
        fl = np.mod(c.phase, 0.5) - duty
        tau = np.clip(fl * P, 0, tf)
        lift = np.where(flight, 0.5 * GRAVITY_MPS2 * tau * (tf - tau), 0.0)
        y_to = np.interp(np.flatnonzero(flight), np.flatnonzero(~flight), y[~flight])
        y[flight] = y_to
        for a in ankles:
            a[:, 1] += lift
    pelvis[:, 1] = y + lift
    return ankles, swing_u


def walking(rig: Rig, c: ActionContext, v_nominal=1.3, duty=0.62, clearance=0.07, reach=0.975, arm=0.35, elbow=0.3):
    v = v_nominal * c.speed
    (al, ar), (ul, ur) = _gait(rig, c, v, duty, clearance * c.amp, reach)
    angle = TAU * c.phase
    rig.pelvis[:, 0] += 0.02 * c.amp * np.sin(angle)
    lean = 0.04 + 0.04 * (c.speed - 1) + c.jit(0.03)
    rig.set_pelvis(rig.pelvis, pitch=lean, yaw=0.08 * c.amp * np.cos(angle), roll=0.03 * np.sin(angle))
    rig.set_spine(bend=0.02, twist=-0.1 * c.amp * np.cos(angle))
    sw = arm * c.amp * np.cos(angle)
    rig.arms_relaxed(swing_l=-sw + c.jit(0.05), swing_r=sw, elbow=elbow + 0.15 * np.maximum(np.cos(angle), 0) + c.jit(0.1))
    rig.place_feet(al, ar, pitch_l=0.2 * np.sin(np.pi * ul), pitch_r=0.2 * np.sin(np.pi * ur))


def running(rig: Rig, c: ActionContext):
    v = 3.0 * c.speed
    (al, ar), (ul, ur) = _gait(rig, c, v, 0.36, 0.18 * min(1.2, c.amp), 0.95)
    angle = TAU * c.phase
    rig.set_pelvis(rig.pelvis, pitch=0.12 + c.jit(0.03), yaw=0.1 * np.cos(angle), roll=0.03 * np.sin(angle))
    rig.set_spine(bend=0.05, twist=-0.15 * np.cos(angle))
    sw = 0.6 * c.amp * np.cos(angle)
    rig.arms_relaxed(swing_l=-sw, swing_r=sw, elbow=1.5 + c.jit(0.1))
    rig.place_feet(al, ar, pitch_l=0.35 * np.sin(np.pi * ul), pitch_r=0.35 * np.sin(np.pi * ur))


def side_stepping(rig: Rig, c: ActionContext):
    v = 0.5 * c.speed
    (al, ar), _ = _gait(rig, c, v, 0.65, 0.06 * c.amp, 0.97, lateral=True)
    rig.pelvis[:, 1] -= 0.04
    rig.set_pelvis(rig.pelvis, pitch=0.05)
    rig.arms_relaxed(elbow=0.4 + c.jit(0.1))
    rig.place_feet(al, ar)


def standing(rig: Rig, c: ActionContext):
    al, ar = _stand(rig, c, sway=0.02 * c.amp)
    angle = TAU * c.phase
    _finish_stand(rig, al, ar, roll=0.02 * c.amp * np.sin(angle + 0.5), yaw=c.jit(0.1))
    rig.set_spine(bend=0.03 + c.jit(0.05), side=0.02 * np.sin(angle))
    rig.set_head(nod=0.05 * np.sin(2 * angle) + c.jit(0.1), turn=0.2 * c.amp * np.sin(angle + 1.0))
    rig.arms_relaxed(swing_l=0.05 * np.sin(angle), swing_r=0.05 * np.sin(angle + 1), elbow=0.2 + c.jit(0.1))


def looking_around(rig: Rig, c: ActionContext):
    al, ar = _stand(rig, c, sway=0.01)
    angle = TAU * c.phase
    _finish_stand(rig, al, ar, yaw=0.15 * c.amp * np.sin(angle))
    rig.set_spine(twist=0.35 * c.amp * np.sin(angle))
    rig.set_head(turn=0.9 * c.amp * np.sin(angle), nod=-0.1 * np.cos(2 * angle) + c.jit(0.1))
    rig.arms_relaxed(elbow=0.2)


def phoning(rig: Rig, c: ActionContext):
    al, ar = _stand(rig, c, sway=0.025 * c.amp)
    angle = TAU * c.phase
    _finish_stand(rig, al, ar, roll=0.03 * np.sin(angle))
    rig.set_spine(bend=0.05, side=0.03 * np.sin(angle))
    rig.set_head(tilt=0.15 + c.jit(0.05), nod=0.1, turn=0.25 * np.sin(angle))
    rig.set_arm("R", np.array([-0.35, -0.45, 0.6]), elbow=2.45)
    gesture = 0.3 * c.amp * np.sin(3 * angle) ** 2
    rig.set_arm("L", np.stack([0.3 + 0 * angle, -np.cos(gesture + 0.2), np.sin(gesture + 0.2)], -1), elbow=0.5 + gesture)


def waving(rig: Rig, c: ActionContext):
    al, ar = _stand(rig, c)
    angle = TAU * c.phase
    _finish_stand(rig, al, ar)
    rig.set_spine(side=-0.05)
    rig.set_head(turn=-0.1)
    wave = 0.45 * c.amp * np.sin(3 * angle)
    rig.set_arm("R", np.stack([-np.cos(0.9 + 0 * angle), np.sin(0.9 + 0 * angle) + 0 * angle, 0.25 + 0 * angle], -1), elbow=1.2 + wave)
    rig.set_arm("L", np.array([0.15, -1.0, 0.05]), elbow=0.2)


def clapping(rig: Rig, c: ActionContext):
    al, ar = _stand(rig, c)
    _finish_stand(rig, al, ar)
    open_ = 0.5 - 0.5 * np.cos(TAU * c.phase)
    x = 0.12 + 0.35 * c.amp * open_
    for s, sign in (("L", 1.0), ("R", -1.0)):
        rig.set_arm(s, np.stack([sign * x, -0.45 + 0 * x, 0.85 + 0 * x], -1), elbow=1.35 - 0.3 * open_)
    rig.set_head(nod=0.15)


def boxing(rig: Rig, c: ActionContext):
    al, ar = _stand(rig, c, height_drop=0.06, stagger=0.35, sway=0.0)
    angle = TAU * c.phase
    rig.pelvis[:, 1] += 0.015 * np.sin(2 * angle)
    jab = smooth(periodic(c.phase, [0, 0.1, 0.2, 0.5, 0.6, 0.7], [0, 1, 0, 0, 0, 0]).clip(0, 1) * 1.0)
    cross = smooth(periodic(c.phase, [0, 0.5, 0.6, 0.7], [0, 0, 1, 0]).clip(0, 1))
    _finish_stand(rig, al, ar, yaw=0.3 + 0.35 * c.amp * (cross - jab))
    rig.set_spine(bend=0.12, twist=0.2 * c.amp * (cross - jab))
    for s, sign, p in (("L", 1.0, jab), ("R", -1.0, cross)):
        guard = np.array([sign * 0.35, -0.75, 0.5])
        reach = np.array([sign * 0.12, 0.15, 1.0])
        d = guard[None] * (1 - p[:, None]) + reach[None] * p[:, None]
        rig.set_arm(s, d, elbow=2.1 * (1 - p) + 0.1)
    rig.set_head(nod=0.2)


def raising_hands(rig: Rig, c: ActionContext):
    al, ar = _stand(rig, c)
    _finish_stand(rig, al, ar)
    up = smooth(np.clip(1.6 * (0.5 - 0.5 * np.cos(TAU * c.phase)) - 0.3, 0, 1))
    th = 0.2 + min(2.75, 2.75 * c.amp) * up
    for s, sign in (("L", 1.0), ("R", -1.0)):
        rig.set_arm(s, np.stack([sign * np.sin(th), -np.cos(th), 0.15 + 0 * th], -1), elbow=0.15)
    rig.set_head(nod=-0.2 * up)


def arm_circles(rig: Rig, c: ActionContext):
    al, ar = _stand(rig, c)
    _finish_stand(rig, al, ar)
    a = TAU * c.phase
    r = 0.45 * c.amp
    for s, sign in (("L", 1.0), ("R", -1.0)):
        rig.set_arm(s, np.stack([sign * np.ones_like(a), r * np.sin(a), r * np.cos(a)], -1), elbow=0.05)


def stretching(rig: Rig, c: ActionContext):
    al, ar = _stand(rig, c, sway=0.0)
    s2 = np.sin(TAU * c.phase)
    _finish_stand(rig, al, ar, roll=0.05 * s2)
    rig.set_spine(side=0.45 * c.amp * s2, bend=0.05)
    th = 1.9 + 1.1 * s2**2
    for s, sign in (("L", 1.0), ("R", -1.0)):
        rig.set_arm(s, np.stack([sign * np.sin(th), -np.cos(th), 0.1 + 0 * th], -1), elbow=0.1)
    rig.set_head(tilt=0.2 * s2)


def swimming(rig: Rig, c: ActionContext):
    """Standing breaststroke: arms glide forward, sweep out, pull to the chest, recover."""
    al, ar = _stand(rig, c, sway=0.0, height_drop=0.02)
    keys = [0.0, 0.25, 0.5, 0.75]
    dx = periodic(c.phase, keys, [0.08, 0.75, 0.45, 0.12])
    dy = periodic(c.phase, keys, [0.1, 0.05, -0.45, -0.2])
    dz = periodic(c.phase, keys, [1.0, 0.6, 0.45, 0.8])
    elbow = periodic(c.phase, keys, [0.05, 0.3, 1.9, 1.2]) * min(1.0, c.amp)
    pitch = 0.1 + 0.12 * c.amp * np.sin(TAU * c.phase)
    _finish_stand(rig, al, ar, pitch=pitch * 0.5)
    rig.set_spine(bend=pitch)
    for s, sign in (("L", 1.0), ("R", -1.0)):
        rig.set_arm(s, np.stack([sign * dx * c.amp + sign * 0.05, dy, dz], -1), elbow=elbow)
    rig.set_head(nod=-0.3 * np.sin(TAU * c.phase))


def bowing(rig: Rig, c: ActionContext):
    al, ar = _stand(rig, c, sway=0.0)
    b = smooth(np.clip(1.5 * (0.5 - 0.5 * np.cos(TAU * c.phase)) - 0.25, 0, 1))
    depth = min(1.2, 0.8 * c.amp) * b
    rig.pelvis[:, 2] -= 0.12 * depth
    _finish_stand(rig, al, ar, pitch=0.55 * depth)
    rig.set_spine(bend=0.45 * depth)
    rig.set_head(nod=0.2 * depth)
    rig.arms_relaxed(swing_l=0.3 * depth, swing_r=0.3 * depth, elbow=0.1)


def picking_up(rig: Rig, c: ActionContext):
    b = smooth(np.clip(1.5 * (0.5 - 0.5 * np.cos(TAU * c.phase)) - 0.25, 0, 1)) * min(1.0, c.amp)
    al, ar = _stand(rig, c, sway=0.0, height_drop=0.0)
    rig.pelvis[:, 1] -= 0.22 * b
    rig.pelvis[:, 2] -= 0.18 * b
    _finish_stand(rig, al, ar, pitch=0.75 * b)
    rig.set_spine(bend=0.7 * b)
    rig.set_head(nod=-0.2 * b)
    reach = np.stack([np.full(rig.n, -0.1), -np.cos(0.4 * b), np.sin(0.4 * b) + 0.3], -1)
    rig.set_arm("R", reach, elbow=0.15)
    rig.set_arm("L", np.stack([np.full(rig.n, 0.25), -np.ones(rig.n), 0.2 + 0.3 * b], -1), elbow=0.8 * b + 0.2)


def squatting(rig: Rig, c: ActionContext):
    b = smooth(np.clip(1.4 * (0.5 - 0.5 * np.cos(TAU * c.phase)) - 0.2, 0, 1))
    depth = min(0.42, 0.38 * c.amp) * b
    al, ar = _stand(rig, c, sway=0.0, width=1.2)
    rig.pelvis[:, 1] -= depth
    rig.pelvis[:, 2] -= 0.35 * depth
    _finish_stand(rig, al, ar, pitch=0.9 * depth)
    rig.set_spine(bend=0.5 * depth)
    for s, sign in (("L", 1.0), ("R", -1.0)):
        rig.set_arm(s, np.stack([sign * 0.15 + 0 * b, -np.cos(1.5 * b), np.sin(1.5 * b)], -1), elbow=0.1)


def sitting_down_standing_up(rig: Rig, c: ActionContext):
    """Sit on an (invisible) chair 0.45 m high and stand up again; the scene may add the chair."""
    f = c.cycle_fraction
    seat = smooth(np.clip((f - 0.1) / 0.25, 0, 1)) * (1 - smooth(np.clip((f - 0.65) / 0.25, 0, 1)))
    lean = np.sin(np.pi * np.clip((f - 0.1) / 0.25, 0, 1)) + np.sin(np.pi * np.clip((f - 0.65) / 0.25, 0, 1))
    al, ar = _stand(rig, c, sway=0.0)
    al[:, 2] += 0.08
    ar[:, 2] += 0.08
    stand_y = rig.pelvis[:, 1].copy()
    rig.pelvis[:, 1] = stand_y * (1 - seat) + (0.45 + 0.08) * seat
    rig.pelvis[:, 2] -= 0.3 * seat * min(1.0, c.amp)
    _finish_stand(rig, al, ar, pitch=0.45 * lean + 0.05)
    rig.set_spine(bend=0.2 * lean)
    rig.arms_relaxed(swing_l=0.5 * seat + 0.3 * lean, swing_r=0.5 * seat + 0.3 * lean, elbow=0.3 + 0.6 * seat)


def lunging(rig: Rig, c: ActionContext):
    f = c.cycle_fraction
    step = 0.5 * min(1.0, c.amp)
    depth = 0.18 * min(1.0, c.amp)
    ankles, downs = [], []
    al, ar = _stand(rig, c, sway=0.0)
    for k, (a, start) in enumerate(((al, 0.0), (ar, 0.5))):
        g = np.clip((f - start) / 0.5, 0, 1) * ((f >= start) & (f < start + 0.5))
        out = smooth(g / 0.15) * (1 - smooth((g - 0.85) / 0.15))
        a[:, 2] += step * out
        swing = ((g > 0) & (g < 0.15)) | ((g > 0.85) & (g < 1))
        a[:, 1] += 0.05 * (np.sin(np.pi * np.clip(g / 0.15, 0, 1)) + np.sin(np.pi * np.clip((g - 0.85) / 0.15, 0, 1)))
        rig.contact[:, k] = ~swing
        down = smooth((g - 0.2) / 0.2) * (1 - smooth((g - 0.6) / 0.2))
        rig.pelvis[:, 2] += 0.45 * step * out
        downs.append(down)
        ankles.append(a)
    down = downs[0] + downs[1]
    rig.pelvis[:, 1] = np.minimum(rig.pelvis[:, 1], rig.stance_height(ankles, reach=0.985)) - depth * down
    _finish_stand(rig, ankles[0], ankles[1], pitch=0.03)
    rig.arms_relaxed(elbow=0.4)


def kicking(rig: Rig, c: ActionContext):
    """Front kick with the right leg, the left foot planted."""
    f = c.cycle_fraction
    k = smooth(np.clip((f - 0.2) / 0.25, 0, 1)) * (1 - smooth(np.clip((f - 0.5) / 0.25, 0, 1)))
    al, ar = _stand(rig, c, sway=0.0)
    rig.contact[:, 1] = ~((f > 0.18) & (f < 0.77))
    lift = np.sin(np.pi * np.clip((f - 0.18) / 0.59, 0, 1))
    ar[:, 1] += 0.55 * min(1.0, c.amp) * k + 0.05 * lift
    ar[:, 2] += 0.55 * min(1.0, c.amp) * k + 0.03 * lift
    ar[:, 0] += 0.05 * lift
    rig.pelvis[:, 0] += 0.06 * smooth(np.clip(f / 0.18, 0, 1)) * (1 - smooth(np.clip((f - 0.77) / 0.18, 0, 1)))
    rig.pelvis[:, 1] = np.minimum(rig.pelvis[:, 1], rig.stance_height([al, ar], reach=0.985)) - 0.03 * lift
    _finish_stand(rig, al, ar, pitch=-0.15 * k)
    rig.set_spine(bend=0.1 * k)
    for s, sign in (("L", 1.0), ("R", -1.0)):
        rig.set_arm(s, np.array([sign * 0.6, -0.55, 0.4]), elbow=1.6)


def jumping(rig: Rig, c: ActionContext):
    """Vertical jumps on the spot: crouch, take off, fly, land and absorb."""
    P = c.period
    tf = 0.38 * np.sqrt(min(1.5, c.amp))
    f = c.cycle_fraction
    fl0 = 1 - tf / P
    flight = f >= fl0
    tau = np.clip((f - fl0) * P, 0, tf)
    lift = np.where(flight, 0.5 * GRAVITY_MPS2 * tau * (tf - tau), 0.0)
    al, ar = _stand(rig, c, sway=0.0)
    rig.contact[:] = ~flight[:, None]
    crouch = 0.18 * min(1.3, c.amp) * np.sin(np.pi * np.clip(f / fl0, 0, 1)) ** 2
    stand_y = rig.pelvis[:, 1].copy()
    rig.pelvis[:, 1] = stand_y - crouch + lift
    al[:, 1] += lift
    ar[:, 1] += lift
    _finish_stand(rig, al, ar, pitch=0.6 * crouch)
    rig.set_spine(bend=0.5 * crouch)
    swing = 2.2 * (1 - np.cos(TAU * f)) / 2 - 0.8 * crouch
    rig.arms_relaxed(swing_l=swing - 0.5, swing_r=swing - 0.5, elbow=0.3)


def jumping_jacks(rig: Rig, c: ActionContext):
    f = c.cycle_fraction
    P = c.period
    tf = 0.15 * P
    fl = np.mod(f, 0.5) - (0.5 - 0.15)
    flight = fl >= 0
    tau = np.clip(fl * P, 0, tf)
    lift = np.where(flight, 0.5 * GRAVITY_MPS2 * tau * (tf - tau), 0.0)
    # feet apart in [0, 0.35), together in [0.5, 0.85); moving during the flights
    out = periodic(f, [0.0, 0.35, 0.5, 0.85], [1.0, 1.0, 0.0, 0.0]).clip(0, 1)
    w = rig.stance_width * (0.55 + (1.9 * min(1.3, c.amp) - 0.55) * out)
    al, ar = _stand(rig, c, sway=0.0)
    al[:, 0], ar[:, 0] = w, -w
    rig.contact[:] = ~flight[:, None]
    rig.pelvis[:, 1] = rig.stance_height([al, ar], reach=0.97)
    rig.pelvis[:, 1] = np.where(flight, np.interp(np.arange(rig.n), np.flatnonzero(~flight), rig.pelvis[~flight, 1]), rig.pelvis[:, 1]) + lift
    al[:, 1] += lift
    ar[:, 1] += lift
    _finish_stand(rig, al, ar)
    th = 0.25 + 2.55 * min(1.0, c.amp) * smooth(out)
    for s, sign in (("L", 1.0), ("R", -1.0)):
        rig.set_arm(s, np.stack([sign * np.sin(th), -np.cos(th), 0.1 + 0 * th], -1), elbow=0.15)


def turning_around(rig: Rig, c: ActionContext):
    """Stepping on the spot while turning a full 360 degrees per cycle in 8 steps."""
    steps = 4  # per foot per cycle
    w = rig.stance_width * 0.7
    ankles, yaws = [], []
    for k, off in enumerate((0.0, 0.5)):
        p4 = c.phase * steps - off
        cyc, f = np.floor(p4), np.mod(p4, 1.0)
        duty = 0.6
        u = np.clip((f - duty) / (1 - duty), 0, 1)
        fy = TAU / steps * (cyc + duty / 2 + smooth(u) + off)
        rig.contact[:, k] = f < duty
        side = 1.0 if k == 0 else -1.0
        a = np.stack([side * w * np.cos(fy), rig.ankle_height + 0.06 * np.sin(np.pi * u), -side * w * np.sin(fy)], -1)
        ankles.append(a)
        yaws.append(fy)
    rig.pelvis = np.zeros((rig.n, 3))
    rig.pelvis[:, 1] = rig.stance_height(ankles, reach=0.975)
    rig.set_pelvis(rig.pelvis, yaw=TAU * c.phase)
    rig.arms_relaxed(elbow=0.3)
    rig.set_head(turn=0.15)
    rig.place_feet(ankles[0], ankles[1], yaw_l=yaws[0], yaw_r=yaws[1])
