"""Preview PNG of a sequence: the scan from the side, the person's points by body part, and the
points-on-person against distance curve."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from simlidar.atomic import write_figure_atomic
from simlidar.formats.sequence import SequenceFile


def person_distance_m(seq: SequenceFile, person: int = 0) -> np.ndarray:
    """Horizontal distance (F,) from the sensor to person ``person``'s pelvis joint, metres."""
    j = seq.people("joints_sensor")[:, person, 0]
    return np.hypot(j[:, 0], j[:, 1])


def write_preview(seq_path: str | Path, out_png: str | Path, frame: int | None = None) -> Path:
    # lazy: matplotlib draws figures only
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    with SequenceFile(seq_path) as seq:
        counts = seq.people("num_points")
        n_frames, n_people = counts.shape
        f = int(np.argmax(counts[:, 0])) if frame is None else frame
        pts = seq.frame(f, ["x", "y", "z", "instance", "body_part"])
        T = seq.f["frames/world_from_sensor"][f]
        dists = [person_distance_m(seq, k) for k in range(n_people)]
        name = seq.attrs.get("shard", Path(seq_path).stem)
    xyz = np.stack([pts["x"], pts["y"], pts["z"]], 1) @ T[:3, :3].T + T[:3, 3]
    person = pts["instance"] > 0
    fig, ax = plt.subplots(1, 3, figsize=(16, 4.8), gridspec_kw={"width_ratios": [2.2, 1, 1.4]})
    bg = ~person & (np.abs(xyz[:, 1]) < 6)
    ax[0].scatter(xyz[bg, 0], xyz[bg, 2], s=0.3, c="0.6", lw=0)
    ax[0].scatter(xyz[person, 0], xyz[person, 2], s=2, c=pts["body_part"][person], cmap="tab20", vmin=0, vmax=23, lw=0)
    ax[0].plot([T[0, 3]], [T[2, 3]], "r^", ms=8, label="sensor")
    ax[0].set(xlabel="world x (m)", ylabel="world z (m)", title=f"frame {f}: side view (|y| < 6 m)")
    ax[0].set_aspect("equal")
    ax[0].legend(loc="upper right")
    if person.any():
        p = xyz[person]
        ax[1].scatter(p[:, 1], p[:, 2], s=8, c=pts["body_part"][person], cmap="tab20", vmin=0, vmax=23, lw=0)
        ax[1].set_aspect("equal")
    ax[1].set(xlabel="world y (m)", ylabel="world z (m)", title=f"person points by SMPL part ({int(person.sum())})")
    for k in range(n_people):
        ax[2].plot(dists[k], counts[:, k], ".", ms=4, label=f"person {k + 1}")
    ax[2].set(xlabel="distance to sensor (m)", ylabel="points on person", title="points on person vs distance")
    ax[2].grid(alpha=0.3)
    fig.suptitle(name)
    fig.tight_layout()
    return write_figure_atomic(fig, out_png, dpi=110)

