"""lidarcap's compiled kernels before their first call: its own list (``kernels.json`` beside this
module: the grouping and row kernels of training and inference, and the simlidar kernels they
reach), compiled by simlidar's machinery (``simlidar/kernels.py``: numba's cache, per CPU, over
the cores). ``lidarcap train`` and ``eval`` compile what is missing before they start;
``lidarcap compile`` does it (and simlidar's list) at install; ``lidarcap compile --record``
writes the list again from a training run of each recipe and an evaluation."""

from __future__ import annotations

from pathlib import Path

from simlidar.kernels import Kernel, load_kernels

KERNELS_FILE = Path(__file__).with_name("kernels.json")
PACKAGES = ("lidarcap.", "simlidar.")


def kernels() -> list[Kernel]:
    """lidarcap's list."""
    return load_kernels(KERNELS_FILE, PACKAGES)
