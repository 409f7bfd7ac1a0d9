"""``load_motion``: one entry point for library names, AMASS .npz, BVH and native .npz files."""

from __future__ import annotations

import os
from pathlib import Path

from simlidar.errors import fail
from simlidar.limits import read_npz
from simlidar.motion.amass import load_amass
from simlidar.motion.bvh import parse_bvh
from simlidar.motion.library import ACTIONS, make_action
from simlidar.motion.motion import NATIVE_FORMAT, Motion, load_native
from simlidar.motion.retarget import retarget_bvh


def load_motion(path_or_name: str | os.PathLike, fps: float | None = None, **params) -> Motion:
    """Load a motion and (optionally) resample it to ``fps`` Hz.

    - a library action name (see ``list_actions()``): ``params`` go to ``make_action``
      (duration_s, speed, amplitude, variation, seed), generated at ``fps`` (default 30);
    - ``*.bvh``: parsed and retargeted; ``params``: mapping (dict or YAML path), units, betas;
    - ``*.npz``: our native format (key ``format``) or an AMASS file (SMPL / SMPL-H / SMPL-X).
    """
    key = str(path_or_name)
    if key in ACTIONS:
        return make_action(key, fps=30.0 if fps is None else fps, **params)
    path = Path(key)
    if path.suffix.lower() not in (".bvh", ".npz"):
        raise fail(key, None, "a library action name (`simlidar motion list`), an AMASS/native .npz or a .bvh file")
    if not path.is_file():
        raise fail(key, None, "an existing motion file")
    if path.suffix.lower() == ".bvh":
        unknown = set(params) - {"mapping", "units", "betas", "body"}
        if unknown:
            raise fail(key, "options", f"BVH options mapping, units, betas, body; got {sorted(unknown)}")
        motion = retarget_bvh(parse_bvh(path), **params)
    else:
        if params:
            raise fail(key, "options", f"no options for .npz motions, got {sorted(params)}")
        data = read_npz(path, "motion")  # declared shapes checked against the file and memory first
        if "format" in data:
            if str(data["format"]) != NATIVE_FORMAT:
                raise fail(key, "format", f"{NATIVE_FORMAT!r}, got {str(data['format'])!r}")
            motion = load_native(path, data)
        else:
            motion = load_amass(path, data)
    return motion if fps is None else motion.resample(fps)
