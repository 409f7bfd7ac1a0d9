"""A preview strip of skeleton poses (matplotlib, Agg): side and front views of evenly spaced frames."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from simlidar.atomic import write_figure_atomic
from simlidar.body import SMPL_PARENTS
from simlidar.motion import kinematics
from simlidar.motion.motion import Motion


def save_preview(motion: Motion, path: str | os.PathLike, frames: int = 8) -> Path:
    """Draw ``frames`` poses of ``motion`` side by side (top row: side view x-z, bottom: front view y-z)."""
    # lazy: matplotlib draws figures only
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    idx = np.linspace(0, motion.num_frames - 1, frames).round().astype(int)
    joints = kinematics.motion_joints(motion.poses[idx], motion.trans[idx], motion.betas)
    fig, axes = plt.subplots(2, frames, figsize=(1.6 * frames, 4.4), squeeze=False)
    for k, (i, j) in enumerate(zip(idx, joints)):
        centre = j[0]
        for row, (a, b) in enumerate(((0, 2), (1, 2))):
            ax = axes[row, k]
            for c, p in enumerate(SMPL_PARENTS):
                if p >= 0:
                    colour = "tab:blue" if c in (1, 4, 7, 10, 13, 16, 18, 20, 22) else "tab:red" if c in (2, 5, 8, 11, 14, 17, 19, 21, 23) else "k"
                    ax.plot([j[p, a] - centre[a] * (a != 2), j[c, a] - centre[a] * (a != 2)], [j[p, b], j[c, b]], color=colour, lw=1.5)
            ax.axhline(0.0, color="0.6", lw=0.8)
            ax.set_xlim(-1.0, 1.0)
            ax.set_ylim(-0.1, 2.2)
            ax.set_aspect("equal")
            ax.set_xticks([])
            ax.set_yticks([])
            if row == 0:
                ax.set_title(f"{i / motion.fps:.2f} s", fontsize=8)
    fig.suptitle(f"{motion.name}  (top: side x-z, bottom: front y-z; blue = left)", fontsize=9)
    fig.tight_layout()
    return write_figure_atomic(fig, path, dpi=80)
