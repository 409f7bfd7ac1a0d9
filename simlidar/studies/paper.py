"""The LiDARCap paper's dataset figures (LiDARHuman26M, CVPR 2022) and our numbers under its
distance distribution (Table 2)."""

from __future__ import annotations

import csv
from pathlib import Path

from simlidar.errors import fail

# Table 2: distance bins (m, inclusive integer ranges) and the share of frames in each, percent
TABLE2_BINS: dict[tuple[int, int], float] = {(11, 13): 0.7, (14, 16): 31.4, (17, 19): 47.2, (20, 22): 17.4,
                                             (23, 25): 2.4, (26, 28): 0.9}
PAPER_FRAMES = 184_048
PAPER_POINTS = 26_414_383
PAPER_POINTS_RANGE = (30, 450)  # "ranging from 30 points to 450 points" on one person (Fig. 3)


def table2_mean(rows: list[dict], column: str = "points_mean") -> float:
    """Points per frame under Table 2: each bin's share times the mean of ``column`` over the
    rows whose (integer) distance falls in the bin; every bin must have at least one row."""
    total = 0.0
    for (lo, hi), share in TABLE2_BINS.items():
        vals = [float(r[column]) for r in rows if lo - 0.5 <= float(r["distance_m"]) < hi + 0.5]
        if not vals:
            raise fail("sweep.csv", "distance_m", f"rows in every Table 2 bin; none in {lo}-{hi} m")
        total += share / 100.0 * sum(vals) / len(vals)
    return total


def summary(csv_path: str | Path) -> str:
    """Our numbers beside the paper's, from a ``sweep distance`` CSV covering 11-28 m."""
    all_rows = list(csv.DictReader(open(csv_path, newline="")))
    paper = PAPER_POINTS / PAPER_FRAMES
    blocks = []
    for sensor in dict.fromkeys(r["sensor"] for r in all_rows):  # one block per sensor setting (e.g. --beam both)
        rows = [r for r in all_rows if r["sensor"] == sensor]
        sim, ana = table2_mean(rows), table2_mean(rows, "points_analytic")
        lo = min(int(r["points_min"]) for r in rows)
        hi = max(int(r["points_max"]) for r in rows)
        unmixed = table2_mean(rows, "points_unmixed_mean") if "points_unmixed_mean" in rows[0] else sim
        blocks.append(f"{sensor}: points per frame under Table 2: simulated {sim:.1f}, analytic {ana:.1f}, paper {paper:.1f} "
                      f"(ratio {sim / paper:.2f}); without mixed returns {unmixed:.1f} (ratio {unmixed / paper:.2f})\n"
                      f"points over {PAPER_FRAMES} frames: simulated {sim * PAPER_FRAMES / 1e6:.2f} M, paper {PAPER_POINTS / 1e6:.2f} M\n"
                      f"points on a person over the CSV's distances: {lo} to {hi} (paper {PAPER_POINTS_RANGE[0]} to {PAPER_POINTS_RANGE[1]})")
    return "\n".join(blocks)


if __name__ == "__main__":
    import sys

    print(summary(sys.argv[1]))
