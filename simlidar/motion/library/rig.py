"""``Rig``: the pose-building kit of the action library (vectorised over frames).

Working frame "Wb": the SMPL model frame standing in the world — y up, facing +z, left at +x,
metres, ground at y = 0. Generators set the pelvis pose, world targets for the ankles (solved by
two-bone leg IK with flat or pitched feet), arm directions relative to the torso, and spine/head
angles. ``finish`` turns Wb into the z-up world facing +x, grounds the feet, and builds a Motion.
"""

from __future__ import annotations

import numpy as np
from scipy.interpolate import CubicSpline

from simlidar.motion import kinematics, rot
from simlidar.motion.motion import Motion

GRAVITY_MPS2 = 9.81
# Wb -> world: body forward (+z) -> +x, body left (+x) -> +y, up (+y) -> +z
WB_TO_WORLD = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
SIDES = {"L": (1, 4, 7, 10, 16, 18, 1.0), "R": (2, 5, 8, 11, 17, 19, -1.0)}  # hip knee ankle foot shoulder elbow sign


def smooth(u: np.ndarray) -> np.ndarray:
    """Smooth 0 -> 1 step on u in [0, 1] (clipped), zero slope at both ends."""
    return 0.5 - 0.5 * np.cos(np.pi * np.clip(u, 0.0, 1.0))


def periodic(phase: np.ndarray, knots, values) -> np.ndarray:
    """Periodic cubic spline through ``values`` (K, D) at ``knots`` (K,) in [0, 1); phase any real."""
    k = np.asarray(knots, dtype=np.float64)
    v = np.asarray(values, dtype=np.float64)
    v = v[:, None] if v.ndim == 1 else v
    spline = CubicSpline(np.append(k, k[0] + 1.0), np.vstack([v, v[:1]]), bc_type="periodic")
    out = spline(np.mod(phase - k[0], 1.0) + k[0])
    return out[:, 0] if np.ndim(values) == 1 else out


class Rig:
    """Per-frame pose under construction: T frames at times ``t`` (s)."""

    def __init__(self, t: np.ndarray, betas: np.ndarray | None = None):
        self.t = t
        self.n = len(t)
        self.betas = betas
        self.rest = kinematics.rest_joints(betas)
        self.feet = kinematics.foot_points(betas)
        self.local = np.broadcast_to(np.eye(3), (self.n, 24, 3, 3)).copy()
        self.pelvis = np.zeros((self.n, 3))  # pelvis joint position in Wb
        self.contact = np.ones((self.n, 2), dtype=bool)  # L, R foot planted
        r = self.rest
        self.ankle_height = float(r[7, 1] - self.feet["L"][0][:, 1].min())
        self.leg_length = float(np.linalg.norm(r[4] - r[1]) + np.linalg.norm(r[7] - r[4]))
        self.hip_drop = float(r[0, 1] - r[1, 1])  # pelvis joint above the hip joints
        self.stance_width = float(abs(r[7, 0]))

    # ----- trunk, head and arms -------------------------------------------------------------
    def set_pelvis(self, pos: np.ndarray, pitch=0.0, yaw=0.0, roll=0.0) -> None:
        """Pelvis position (T, 3) in Wb and its rotation: yaw about y, then pitch (+x bends forward), roll about z."""
        self.pelvis = np.asarray(pos, dtype=np.float64)
        self.local[:, 0] = self._zxy(roll, pitch, yaw, about_y_first=False)

    def _zxy(self, z, x, y, about_y_first: bool = True) -> np.ndarray:
        ang = np.stack(np.broadcast_arrays(*(np.broadcast_to(np.asarray(a, float), (self.n,)) for a in (z, x, y))), -1)
        if about_y_first:  # R = Rz Rx Ry: twist about the bone first
            return rot.euler("ZXY", ang)
        return rot.euler("YXZ", ang[:, [2, 1, 0]])  # R = Ry Rx Rz: yaw outermost

    def set_spine(self, bend=0.0, side=0.0, twist=0.0) -> None:
        """Total trunk forward bend (+), side bend (+ leans to the body's right), twist (+ turns left), rad."""
        r = self._zxy(np.asarray(side) / 3, np.asarray(bend) / 3, np.asarray(twist) / 3)
        for j in (3, 6, 9):
            self.local[:, j] = r

    def set_head(self, nod=0.0, turn=0.0, tilt=0.0) -> None:
        """Head nod forward (+), turn left (+), tilt to the right (+), rad, split over neck and head."""
        r = self._zxy(np.asarray(tilt) / 2, np.asarray(nod) / 2, np.asarray(turn) / 2)
        self.local[:, 12] = r
        self.local[:, 15] = r

    def set_arm(self, side: str, direction: np.ndarray, elbow=0.0) -> None:
        """Upper arm along ``direction`` (T, 3) in the torso frame (x left, y up, z forward); elbow flex (rad)."""
        _, _, _, _, sh, el, sign = SIDES[side]
        d = np.broadcast_to(np.asarray(direction, dtype=np.float64), (self.n, 3))
        self.local[:, sh] = rot.aim(np.array([sign, 0.0, 0.0]), d)
        self.local[:, el] = rot.axis_rot("y", -sign * np.broadcast_to(np.asarray(elbow, float), (self.n,)))

    def arms_relaxed(self, swing_l=0.0, swing_r=0.0, elbow=0.25) -> None:
        """Arms hanging at the sides, swung forward by ``swing_*`` (rad)."""
        for side, sw in (("L", swing_l), ("R", swing_r)):
            sign = SIDES[side][6]
            sw = np.broadcast_to(np.asarray(sw, float), (self.n,))
            self.set_arm(side, np.stack([np.full(self.n, 0.15 * sign), -np.cos(sw), np.sin(sw)], -1), elbow)

    # ----- legs ---------------------------------------------------------------------------
    def place_feet(self, ankle_l: np.ndarray, ankle_r: np.ndarray, yaw_l=0.0, yaw_r=0.0, pitch_l=0.0, pitch_r=0.0) -> None:
        """Solve both legs so the ankles reach world targets (T, 3) in Wb; feet get global yaw/pitch (rad)."""
        targets = {"L": np.asarray(ankle_l, float), "R": np.asarray(ankle_r, float)}
        foot_rot = {
            "L": self._zxy(0.0, pitch_l, yaw_l, about_y_first=False),
            "R": self._zxy(0.0, pitch_r, yaw_r, about_y_first=False),
        }
        aim_at = {s: v.copy() for s, v in targets.items()}
        for _ in range(3):  # IK on a simplified leg, then correct by the FK residual
            for s in ("L", "R"):
                self._solve_leg(s, aim_at[s], foot_rot[s])
            posed, _ = kinematics.joint_fk(self.local, self.rest)
            for s in ("L", "R"):
                ankle = posed[:, SIDES[s][2]] - self.rest[0] + self.pelvis
                aim_at[s] = aim_at[s] + (targets[s] - ankle)

    def _solve_leg(self, side: str, target: np.ndarray, foot_global: np.ndarray) -> None:
        hip, knee, ankle, *_ = SIDES[side]
        r, rp = self.rest, self.local[:, 0]
        hip_w = self.pelvis + np.einsum("tab,b->ta", rp, r[hip] - r[0])
        d = np.einsum("tba,tb->ta", rp, target - hip_w)  # pelvis frame
        fwd_foot = np.einsum("tba,tb->ta", rp, foot_global[:, :, 2])
        twist = np.arctan2(fwd_foot[:, 0], fwd_foot[:, 2])
        ry = rot.axis_rot("y", twist)
        d = np.einsum("tba,tb->ta", ry, d)
        rest_d = r[ankle] - r[hip]
        abd = np.arctan2(d[:, 0], -d[:, 1]) - np.arctan2(rest_d[0], -rest_d[1])
        lt, ls = np.linalg.norm(r[knee] - r[hip]), np.linalg.norm(r[ankle] - r[knee])
        down = np.hypot(d[:, 0], d[:, 1])
        dist = np.clip(np.hypot(down, d[:, 2]), 0.3 * (lt + ls), 0.9995 * (lt + ls))
        alpha = np.arctan2(d[:, 2], down)
        beta = np.arccos(np.clip((lt**2 + dist**2 - ls**2) / (2 * lt * dist), -1, 1))
        kappa = np.pi - np.arccos(np.clip((lt**2 + ls**2 - dist**2) / (2 * lt * ls), -1, 1))
        t0 = np.arctan2((r[knee] - r[hip])[2], -(r[knee] - r[hip])[1])
        s0 = np.arctan2((r[ankle] - r[knee])[2], -(r[ankle] - r[knee])[1])
        phi_t, phi_s = alpha + beta, alpha + beta - kappa
        self.local[:, hip] = ry @ rot.axis_rot("z", abd) @ rot.axis_rot("x", -(phi_t - t0))
        self.local[:, knee] = rot.axis_rot("x", -((phi_s - s0) - (phi_t - t0)))
        chain = rp @ self.local[:, hip] @ self.local[:, knee]
        self.local[:, ankle] = np.swapaxes(chain, -1, -2) @ foot_global

    def stance_height(self, ankles: list[np.ndarray], reach: float = 0.98) -> np.ndarray:
        """Pelvis height (T,) that leaves the lowest-reaching planted leg at ``reach`` x leg length."""
        out = np.full(self.n, np.inf)
        for k, a in enumerate(ankles):
            hip_x = self.pelvis[:, 0] + SIDES["LR"[k]][6] * abs(self.rest[1, 0])
            horiz2 = (a[:, 2] - self.pelvis[:, 2]) ** 2 + (a[:, 0] - hip_x) ** 2
            h = a[:, 1] + np.sqrt(np.maximum((reach * self.leg_length) ** 2 - horiz2, 0.01)) + self.hip_drop
            out = np.where(self.contact[:, k], np.minimum(out, h), out)
        return out

    # ----- output -------------------------------------------------------------------------
    def finish(self, fps: float, name: str, lift: np.ndarray | None = None) -> Motion:
        """The Motion in the z-up world facing +x, feet on z = 0.

        In frames with a planted foot the root height is corrected so the lowest vertex of the
        planted feet sits exactly on the ground; in flight frames (no contact) the correction is
        interpolated and the designed ballistic height is kept.
        """
        local = self.local.copy()
        local[:, 0] = WB_TO_WORLD @ local[:, 0]
        j0 = self.rest[0]
        trans = self.pelvis @ WB_TO_WORLD.T - j0
        posed, glob = kinematics.joint_fk(local, self.rest)
        pts = kinematics.posed_foot_points(glob, posed, self.rest, self.feet)
        low = np.stack([pts["L"][..., 2].min(1), pts["R"][..., 2].min(1)], -1) + trans[:, 2:3]
        planted = np.where(self.contact, low, np.inf).min(1)
        has = self.contact.any(1)
        idx = np.arange(self.n)
        corr = np.interp(idx, idx[has], -planted[has]) if has.any() else np.zeros(self.n)
        trans[:, 2] += corr
        poses = rot.mat_to_aa(local).reshape(self.n, 72)
        return Motion(poses, trans, fps, betas=self.betas, name=name, source=f"library:{name}", loop=True)
