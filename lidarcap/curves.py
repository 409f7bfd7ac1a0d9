"""Learning curves as a PNG: validation MPJPE (and the training loss) against epoch and against
training time, one line per run, each run's mean-pose baseline dotted. ``lidarcap train`` writes
``RUN/curves.png`` after every epoch; ``lidarcap curves RUN [RUN ...] --out F.png`` overlays runs.
Read from each run's ``log.csv`` (the rows ``lidarcap.train`` writes)."""

from __future__ import annotations

import csv
from pathlib import Path

from simlidar.atomic import atomic_path
from simlidar.errors import fail


def read_log(run: str | Path) -> list[dict[str, float]]:
    """The rows of ``run``/log.csv as floats (empty cells as NaN)."""
    path = Path(run) / "log.csv"
    if not path.is_file():
        raise fail(str(path), None, "a training log (lidarcap train writes RUN/log.csv after every epoch)")
    with open(path, newline="") as f:
        return [{k: float(v) if v not in ("", None) else float("nan") for k, v in row.items()} for row in csv.DictReader(f)]


def plot_runs(runs: dict[str, list[dict[str, float]]], out: str | Path) -> Path:
    """Write the curves of ``runs`` (label -> log rows) to ``out`` (PNG, atomically)."""
    # lazy: matplotlib draws figures only
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a_ep, a_t, a_loss) = plt.subplots(1, 3, figsize=(15, 4.2))
    for i, (label, rows) in enumerate(runs.items()):
        colour = f"C{i % 10}"
        epochs = [r["epoch"] for r in rows]
        minutes, t = [], 0.0
        for r in rows:
            t += r.get("epoch_s", float("nan")) / 60.0
            minutes.append(t)
        if "val_mpjpe_mm" in rows[0]:
            val = [r["val_mpjpe_mm"] for r in rows]
            a_ep.plot(epochs, val, "o-", color=colour, label=label)
            a_t.plot(minutes, val, "o-", color=colour, label=label)
            if "val_mean_pose_mpjpe_mm" in rows[0]:
                base = rows[0]["val_mean_pose_mpjpe_mm"]
                for ax in (a_ep, a_t):
                    ax.axhline(base, color=colour, ls=":", lw=1)
        a_loss.semilogy(epochs, [r["loss"] for r in rows], "o-", color=colour, label=label)
    a_ep.set(xlabel="epoch", ylabel="validation MPJPE (mm)", title="MPJPE (dotted: mean pose)")
    a_t.set(xlabel="training time (min, validation excluded)", ylabel="validation MPJPE (mm)", title="MPJPE per minute")
    a_loss.set(xlabel="epoch", ylabel="training loss", title="training loss")
    for ax in (a_ep, a_t, a_loss):
        ax.grid(alpha=0.3)
    a_loss.legend(fontsize=8)  # every run has a loss line; validation lines only with a test file
    fig.tight_layout()
    out = Path(out)
    with atomic_path(out, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)
    return out
