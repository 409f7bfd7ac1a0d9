"""LiDARCap metrics on the in-memory clouds of ``simlidar sweep`` (``lidarcap sweep distance|density
--ckpt``): ``lidarcap.inference.predict_frames`` and ``lidarcap.evaluate.score_predictions``, one
setting at a time.

simlidar knows nothing of LiDARCap: its sweeps take a ``capture_factory`` (any callable returning
an object with ``add`` and ``score``, see ``simlidar.studies.counts.CountSweep.run``); this module
provides the LiDARCap one and the command that passes it (``sweep_command``).

Each track (body, orientation) is one sequence of consecutive sweeps. Points are the person's
points in the sensor frame, fixed to 512 as the official preprocessing does; the ground-truth
pose is moved into the sensor frame (docs/CONVENTIONS.md) at the time the person was scanned. Metrics
follow the official protocol (beta = 0, no translation, 24 joints).
"""

from __future__ import annotations

import numpy as np

from simlidar.body import load_body
from simlidar.cli.sweep import add_sweep_kinds
from simlidar.formats.lidarcap import fix_points_num
from simlidar.simulate.people import smpl_to_frame
from lidarcap.checkpoint import load_checkpoint, model_from_checkpoint
from lidarcap.evaluate import score_predictions
from lidarcap.inference import predict_frames


class CaptureEval:
    """Collects (track, cloud, ground truth) and scores a LiDARCap checkpoint on them."""

    def __init__(self, model, body, seed: int = 0, device: str = "cpu"):
        self.model = model
        self.body = body
        self.device = device
        self.rng = np.random.default_rng(seed)
        self.clouds: list[np.ndarray] = []
        self.poses: list[np.ndarray] = []
        self.seq: list[int] = []

    @classmethod
    def from_checkpoint(cls, path: str, device: str = "cpu") -> CaptureEval:
        state = load_checkpoint(path)
        return cls(model_from_checkpoint(state, device), load_body(state["config"]["body"], device=device), device=device)

    def add(self, track: int, points_sensor: np.ndarray, person, time_s: float, world_from_sensor: np.ndarray) -> None:
        """One frame: the person's points (k, 3) sensor frame, and ``person``'s pose at ``time_s``."""
        self.clouds.append(fix_points_num(np.asarray(points_sensor, dtype=np.float64), self.rng))
        pose, trans = person.state_at(np.array([time_s]))
        pose_s, _ = smpl_to_frame(pose, trans, person.pelvis_rest, np.linalg.inv(world_from_sensor))
        self.poses.append(pose_s[0])
        self.seq.append(track)

    def score(self, fps: float) -> dict[str, float]:
        """The six metrics (mm, fractions, m/s^2) over every frame added so far."""
        seq = np.asarray(self.seq, dtype=np.int64)
        gt = np.stack(self.poses)
        pred = predict_frames(self.model, np.stack(self.clouds), seq, device=self.device)
        return score_predictions(self.model, self.body, pred, gt, seq, fps)["model"]


def capture_factory(ckpt: str, seed: int = 0, device: str = "cpu"):
    """A ``capture_factory`` for ``simlidar.studies.run_settings``: one fresh ``CaptureEval`` per
    (setting, distance), all sharing the checkpoint's model and body (loaded once)."""
    proto = CaptureEval.from_checkpoint(ckpt, device=device)
    return lambda: CaptureEval(proto.model, proto.body, seed=seed, device=device)


def register(sub) -> None:
    """``lidarcap sweep distance|density --ckpt CKPT ...``: ``simlidar sweep`` plus the checkpoint's
    six metrics per setting (the same options as ``simlidar sweep``)."""
    p = sub.add_parser("sweep", help="simlidar sweep distance|density plus a checkpoint's metrics per setting")
    for kind in add_sweep_kinds(p, sweep_command):
        kind.add_argument("--ckpt", required=True, help="LiDARCap checkpoint scored per setting (use --frames >= 16)")
        kind.add_argument("--device", default="cpu", help="torch device for the model (default cpu)")


def sweep_command(args, run) -> int:
    """Run one ``simlidar sweep`` kind (``run(args, capture_factory)``) with the checkpoint's scorer."""
    return run(args, capture_factory(args.ckpt, seed=args.seed, device=args.device))
