"""Documented human joint-rotation limits for the library (local rotation angle per joint, degrees).

A limit bounds the norm of a joint's local axis-angle (its total rotation away from the T-pose).
Knees and elbows also may not hyperextend by more than ``HYPEREXTENSION_DEG``.
"""

from __future__ import annotations

import numpy as np

from simlidar.body import SMPL_JOINT_NAMES

MAX_ANGLE_DEG = {
    "L_hip": 130, "R_hip": 130, "spine1": 45, "L_knee": 150, "R_knee": 150, "spine2": 45,
    "L_ankle": 60, "R_ankle": 60, "spine3": 45, "L_foot": 40, "R_foot": 40, "neck": 60,
    "L_collar": 40, "R_collar": 40, "head": 60, "L_shoulder": 180, "R_shoulder": 180,
    "L_elbow": 160, "R_elbow": 160, "L_wrist": 80, "R_wrist": 80, "L_hand": 40, "R_hand": 40,
}  # fmt: skip
HYPEREXTENSION_DEG = 10.0


def limit_violations(poses: np.ndarray) -> list[str]:
    """Joint names (with the worst angle) whose local rotation exceeds the limits, for poses (T, 72)."""
    aa = np.asarray(poses).reshape(-1, 24, 3)
    ang = np.degrees(np.linalg.norm(aa, axis=-1))
    bad = []
    for j, name in enumerate(SMPL_JOINT_NAMES[1:], start=1):
        worst = float(ang[:, j].max())
        if worst > MAX_ANGLE_DEG[name] + 1e-6:
            bad.append(f"{name} {worst:.0f} deg > {MAX_ANGLE_DEG[name]}")
    for j, axis, sign in ((4, 0, 1), (5, 0, 1), (18, 1, -1), (19, 1, 1)):  # knees flex +x, elbows -y (L) / +y (R)
        hyper = float(np.degrees((-sign * aa[:, j, axis]).max()))
        if hyper > HYPEREXTENSION_DEG:
            bad.append(f"{SMPL_JOINT_NAMES[j]} hyperextended {hyper:.0f} deg")
    return bad
