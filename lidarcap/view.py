"""``lidarcap predict --view``: a Rerun recording of the input with the predicted skeleton beside
the ground truth (``simlidar.viz.rerun_view``).

The predicted skeleton is the model's output in the metric's convention: with rotations (full
model), the SMPL layer's joints of the predicted pose (β = 0; ``regressed`` joints as the
checkpoint was trained on); without (P++/GRU), its stage-1 joints. It is placed at the predicted
pelvis when the model has a translation head, else root-aligned to the ground-truth pelvis (as
MPJPE compares them). Sensor frame, metres; the ground truth is the sequence's
``people/joints_sensor`` or the LiDARCap file's ``full_joints + trans``.
"""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np
import torch

from simlidar.body import load_body
from simlidar.formats.locate import file_kind
from simlidar.viz.rerun_view import write_prediction_recording
from lidarcap.data import joints_of


def ground_truth_pelvis(input_path: str | Path, frames: np.ndarray, person: int = 1) -> np.ndarray:
    """(N, 3) ground-truth pelvis (joint 0) of ``frames`` in the sensor frame, metres."""
    with h5py.File(input_path, "r") as f:
        if file_kind(input_path) == "lidarcap":
            trans = f["trans"][()][frames]
            return (f["full_joints"][()][frames, 0] + trans) if "full_joints" in f else trans
        return f["people/joints_sensor"][()][frames, person - 1, 0].astype(np.float64)


def predicted_joints(pred: dict[str, np.ndarray], body: str | None = None, convention: str = "regressed") -> np.ndarray:
    """(N, 24, 3) the prediction's joints, root-relative: the SMPL layer's joints of ``pose`` when
    present (and a body is named), else the stage-1 ``joints``."""
    if "pose" in pred and body is not None:
        layer = load_body(body, device="cpu")
        with torch.no_grad():
            j = joints_of(layer, torch.as_tensor(pred["pose"], dtype=layer.dtype), convention).numpy()
    else:
        j = np.asarray(pred["joints"])
    return j.astype(np.float64) - j[:, :1].astype(np.float64)


def write_prediction_view(pred_npz: str | Path, input_path: str | Path, out: str | Path, person: int = 1,
                          body: str | None = None, convention: str = "regressed") -> Path:
    """Write ``out`` (.rrd) from ``lidarcap predict``'s ``.npz`` and its input file."""
    with np.load(pred_npz) as z:
        pred = {k: z[k] for k in z.files}
    frames = pred["frame"].astype(np.int64)
    rel = predicted_joints(pred, body, convention)
    anchor = pred["pelvis"].astype(np.float64) if "pelvis" in pred else ground_truth_pelvis(input_path, frames, person)
    return write_prediction_recording(input_path, out, frames, rel + anchor[:, None, :])
