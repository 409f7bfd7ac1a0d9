"""LiDARCap on real scans: each annotated person of a real scan (``simlidar.realscan``) cut out as
the training export's realistic crop does (the box plus a margin, the ground removed), filled to
512 points as the export fills them, followed through a recording's frames, and predicted in
windows of 16 frames; per frame, the quantities a box can check (docs/LIDARCAP.md, "On real scans").

Frames and units: the sensor frame (x forward, y left, z up), metres, radians.

- **Tracks.** In a recording (ROS 2: consecutive sweeps) a person is followed from frame to frame
  by the nearest box centre within ``GATE_M`` (greedy, one box per track, no gaps). A scan of
  independent frames (KITTI's object layout, a point file) gives one-frame tracks. A track
  shorter than 16 frames repeats its last frame to fill the window (``lidarcap.data``'s
  ``covering_windows``): a one-frame track is the frame repeated 16 times, and every output
  says so (``repeated``). A repeated frame's output is the window's last one.
- **Joints in the sensor frame**: the stage-1 joints (beta = 0, root-relative) placed at the
  predicted pelvis (the translation head, ``--predict-trans``), else at the points' centroid.
- **Facing** (``facing_yaw``): the horizontal direction the torso faces, perpendicular to the
  hips' and shoulders' left-right axes (SMPL joints 1/2 and 16/17), as a box's yaw.
- **Height** (``height_above_ground``): the highest joint above the crop's ground plane plus the
  mean body's crown above that joint at rest (``crown_offset_m``); on a person whose feet stand on
  the fitted plane that is the standing height, as a box's ``h`` is.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from simlidar.errors import fail
from simlidar.formats.lidarcap import fix_points_num
from simlidar.realscan.boxes import Box3D
from simlidar.realscan.crop import PersonCrop, crop_box
from simlidar.realscan.frame import RealFrame
from simlidar.realscan.pointfile import read_point_file
from lidarcap.data import SEQLEN, joints_of
from lidarcap.inference import predict_frames
from lidarcap.model import LiDARCap

GATE_M = 1.5  # a person moves less than this between consecutive sweeps (10 Hz: 15 m/s)
LEFT_RIGHT = ((1, 2), (16, 17))  # SMPL: left/right hip, left/right shoulder
HEAD = 15


@dataclass
class RealTrack:
    """One real person in consecutive frames: a crop per frame (at least one point each)."""

    crops: list[PersonCrop]

    @property
    def repeated(self) -> bool:
        """True when the track is shorter than a window: its last frame fills the rest."""
        return len(self.crops) < SEQLEN


@dataclass
class TrackPrediction:
    """Per frame of a track (F frames): ``joints`` (F, 24, 3) in the sensor frame, ``pelvis`` (F, 3),
    ``facing_rad`` (F,) yaw of the facing direction (0 on +x, counter-clockwise), ``height_m`` (F,),
    ``pose`` (F, 72) axis-angle or None (a joints-only model); ``repeated``: the window was filled
    by repeating frames."""

    track: RealTrack
    joints: np.ndarray
    pelvis: np.ndarray
    facing_rad: np.ndarray
    height_m: np.ndarray
    pose: np.ndarray | None
    repeated: bool
    notes: list[str] = field(default_factory=list)


def is_recording(path: str | Path) -> bool:
    """True for a ROS 2 recording (an ``.mcap`` file or a rosbag2 folder): consecutive sweeps."""
    p = Path(path)
    return p.suffix.lower() == ".mcap" or (p.is_dir() and (p / "metadata.yaml").is_file())


def person_crops(frames: list[RealFrame], *, sensor=None, margin_m: float = 0.2, ground_clearance_m: float = 0.12,
                 min_points: int = 1) -> tuple[list[list[PersonCrop]], list[str]]:
    """Per frame, the crops of its person boxes with at least ``min_points`` points after the
    ground's removal, and one line for each box left out (``frame F box i: ...``)."""
    out, skipped = [], []
    for frame in frames:
        crops = []
        for i, box in enumerate(frame.boxes):
            if not box.is_person:
                continue
            c = crop_box(frame, i, margin_m=margin_m, sensor=sensor, ground_clearance_m=ground_clearance_m)
            if c.num_points < min_points:
                skipped.append(f"frame {frame.frame_id} box {i}: {c.num_points} point(s) inside the box after the ground's "
                               f"removal (at least {min_points} needed); left out")  # fmt: skip
            else:
                crops.append(c)
        out.append(crops)
    return out, skipped


def track_people(per_frame: list[list[PersonCrop]], recording: bool, gate_m: float = GATE_M) -> list[RealTrack]:
    """Tracks from per-frame crops (module docstring): in a recording by the nearest box centre
    within ``gate_m`` of a track's crop in the previous frame; else one track per crop."""
    if not recording:
        return [RealTrack([c]) for crops in per_frame for c in crops]
    done: list[RealTrack] = []
    active: list[RealTrack] = []
    for crops in per_frame:
        centres = np.array([c.box.centre[:2] for c in crops]).reshape(-1, 2)
        last = np.array([t.crops[-1].box.centre[:2] for t in active]).reshape(-1, 2)
        dist = np.linalg.norm(last[:, None, :] - centres[None, :, :], axis=2)
        pairs = sorted((dist[a, b], a, b) for a in range(len(active)) for b in range(len(crops)) if dist[a, b] <= gate_m)
        used_t, used_c, nxt = set(), set(), []
        for _, a, b in pairs:
            if a in used_t or b in used_c:
                continue
            used_t.add(a)
            used_c.add(b)
            active[a].crops.append(crops[b])
            nxt.append(active[a])
        done += [t for a, t in enumerate(active) if a not in used_t]
        active = nxt + [RealTrack([c]) for b, c in enumerate(crops) if b not in used_c]
    return done + active


def facing_yaw(joints: np.ndarray) -> np.ndarray:
    """(...,) yaw (rad, 0 on +x, counter-clockwise) of the direction joints (..., 24, 3) (z up) face:
    up x (the hips' and shoulders' summed left-minus-right vector)."""
    j = np.asarray(joints, dtype=np.float64)
    left = sum(j[..., a, :] - j[..., b, :] for a, b in LEFT_RIGHT)
    # forward = left x up = (left_y, -left_x, 0)
    return np.arctan2(-left[..., 0], left[..., 1])


def crown_offset_m(body, convention: str = "regressed") -> float:
    """The mean body's crown above its head joint (``HEAD``) at rest, m (its y axis is up)."""
    rest = torch.zeros((1, 24, 3, 3), dtype=body.dtype) + torch.eye(3, dtype=body.dtype)
    with torch.no_grad():
        head = float(joints_of(body, rest, convention)[0, HEAD, 1])
    return float(body.v_template[:, 1].max()) - head


def height_above_ground(joints: np.ndarray, ground: tuple[float, float, float], crown_m: float) -> np.ndarray:
    """(F,) standing height, m: the highest joint of (F, 24, 3) above the plane z = a x + b y + c
    (perpendicular distance) plus ``crown_m``."""
    a, b, c = ground
    j = np.asarray(joints, dtype=np.float64)
    above = (j[..., 2] - (a * j[..., 0] + b * j[..., 1] + c)) / np.sqrt(1.0 + a * a + b * b)
    return above.max(axis=-1) + crown_m


def angle_error_deg(a_rad: np.ndarray, b_rad: np.ndarray) -> np.ndarray:
    """Absolute difference of two yaws, wrapped to [0, 180] degrees."""
    d = (np.asarray(a_rad, dtype=np.float64) - np.asarray(b_rad, dtype=np.float64) + np.pi) % (2 * np.pi) - np.pi
    return np.degrees(np.abs(d))


def predict_tracks(model: LiDARCap, tracks: list[RealTrack], crown_m: float, batch_size: int = 8, device: str = "cpu",
                   seed: int = 0) -> list[TrackPrediction]:
    """The model's prediction of every frame of every track (module docstring). The 512-point fill
    is seeded per track by ``seed`` (the export's fill rule)."""
    if not tracks:
        return []
    clouds, seq_ids = [], []
    for k, t in enumerate(tracks):
        rng = np.random.default_rng([seed, k])
        clouds += [fix_points_num(c.points.astype(np.float64), rng) for c in t.crops]
        seq_ids += [k] * len(t.crops)
    seq_ids = np.asarray(seq_ids, dtype=np.int64)
    pred = predict_frames(model, np.stack(clouds), seq_ids, batch_size, device)
    anchor = pred.pelvis if pred.pelvis is not None else pred.centroid
    joints = pred.joints.astype(np.float64) - pred.joints[:, :1].astype(np.float64) + anchor[:, None, :]
    pose = pred.pose()
    out = []
    for k, t in enumerate(tracks):
        sel = seq_ids == k
        j = joints[sel]
        facing = facing_yaw(j)
        height = np.array([height_above_ground(j[i], c.ground, crown_m) for i, c in enumerate(t.crops)])
        notes = [f"{len(t.crops)} frame(s): the window repeats the last frame to fill {SEQLEN}"] if t.repeated else []
        out.append(TrackPrediction(t, j, j[:, 0].copy(), facing, height, None if pose is None else pose[sel], t.repeated, notes))
    return out


def read_crop_file(path: str | Path) -> RealFrame:
    """A ready crop (``.pcd``, ``.ply``, ``.bin``, ``.npy``: the person's points, sensor frame) as a
    frame without boxes; ``crop_track`` makes its track."""
    frame = read_point_file(path)
    if len(frame) == 0:
        raise fail(str(path), None, "a crop with at least one point")
    return frame


def crop_track(frame: RealFrame) -> RealTrack:
    """The one-frame track of a ready crop: every point is the person's; the ground below it is
    the level plane through its lowest point (its height then counts from the lowest point)."""
    pts = frame.points
    lo, hi = pts.min(0).astype(np.float64), pts.max(0).astype(np.float64)
    box = Box3D(tuple(0.5 * (lo + hi)), tuple(np.maximum(hi - lo, 1e-3)), 0.0, "person", {})
    rng = np.hypot(np.hypot(pts[:, 0], pts[:, 1]), pts[:, 2]).astype(np.float32)
    crop = PersonCrop(frame_id=frame.frame_id, box_index=0, box=box, points=pts, range_m=rng, intensity=frame.intensity,
                      ring=frame.ring, ring_source="file" if frame.ring is not None else None, ground=(0.0, 0.0, float(lo[2])),
                      ground_fit="lowest point", ground_removed=0, points_in_box=len(pts))  # fmt: skip
    return RealTrack([crop])
