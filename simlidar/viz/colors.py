"""Point colours by label, as uint8 RGB, vectorised (one table look-up or colormap call per frame).

Modes (``COLOR_MODES``): ``instance`` (background grey, each person its own colour), ``part``
(the 24 SMPL body parts; off-body grey), ``label`` (semantic class), ``ring`` (beam rank,
low = dark), ``intensity`` (0..1), ``time`` (firing time within the sweep, 0..sweep period).
"""

from __future__ import annotations

import numpy as np

COLOR_MODES = ("instance", "part", "label", "ring", "intensity", "time")
BACKGROUND_RGB = (150, 150, 150)

# distinct colours for people 1..K (matplotlib's tab10 without its grey), cycled
_PEOPLE = np.array([(31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189),
                    (140, 86, 75), (227, 119, 194), (188, 189, 34), (23, 190, 207)], np.uint8)  # fmt: skip
# semantic classes 0..8 (simlidar.scene.SEMANTIC_CLASSES)
_CLASSES = np.array([(90, 90, 90), (230, 25, 75), (170, 150, 120), (120, 130, 160), (200, 200, 200),
                     (60, 170, 60), (70, 110, 230), (250, 200, 40), (180, 100, 200)], np.uint8)  # fmt: skip


def _table(name: str, n: int) -> np.ndarray:
    """(n, 3) uint8 colours sampled from a matplotlib colormap."""
    # lazy: matplotlib draws figures only
    from matplotlib import colormaps

    return (colormaps[name](np.linspace(0.0, 1.0, n))[:, :3] * 255).round().astype(np.uint8)


def part_colors() -> np.ndarray:
    """(24, 3) uint8: one colour per SMPL joint/part (tab20 then 4 of tab20b)."""
    # lazy: matplotlib draws figures only
    from matplotlib import colormaps

    tab = np.concatenate([colormaps["tab20"].colors, colormaps["tab20b"].colors[::5]])[:24]
    return (np.asarray(tab) * 255).round().astype(np.uint8)


def person_color(k: int) -> tuple[int, int, int]:
    """The colour of person ``k`` (1-based instance id)."""
    return tuple(int(c) for c in _PEOPLE[(k - 1) % len(_PEOPLE)])


def scalar_colors(values: np.ndarray, lo: float, hi: float, cmap: str = "turbo") -> np.ndarray:
    """(n, 3) uint8 colours of ``values`` mapped linearly from [lo, hi] (clipped) through ``cmap``."""
    lut = _table(cmap, 256)
    span = hi - lo if hi > lo else 1.0
    idx = np.clip((np.asarray(values, np.float64) - lo) / span * 255.0, 0, 255).astype(np.int64)
    return lut[idx]


def point_colors(points: dict[str, np.ndarray], mode: str, num_beams: int = 128, sweep_s: float = 0.1) -> np.ndarray:
    """(n, 3) uint8 colours of one frame's points (a dict of the sequence file's point fields).

    ``num_beams`` scales ``ring``; ``sweep_s`` (one revolution, s) scales ``time``.
    """
    if mode == "instance":
        inst = points["instance"].astype(np.int64)
        lut = np.concatenate([np.array([BACKGROUND_RGB], np.uint8), _PEOPLE])
        return lut[np.where(inst > 0, (inst - 1) % len(_PEOPLE) + 1, 0)]
    if mode == "part":
        part = points["body_part"].astype(np.int64)
        lut = np.concatenate([np.array([BACKGROUND_RGB], np.uint8), part_colors()])
        return lut[np.clip(part + 1, 0, 24)]
    if mode == "label":
        return _CLASSES[np.clip(points["label"].astype(np.int64), 0, len(_CLASSES) - 1)]
    if mode == "ring":
        return scalar_colors(points["ring"], 0, max(num_beams - 1, 1), "viridis")
    if mode == "intensity":
        return scalar_colors(points["intensity"], 0.0, 1.0, "inferno")
    if mode == "time":
        return scalar_colors(points["time"], 0.0, sweep_s, "turbo")
    raise ValueError(f"colour mode must be one of {COLOR_MODES}, got {mode!r}")
