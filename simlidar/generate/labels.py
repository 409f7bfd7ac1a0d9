"""A shard's ground truth per sweep: each person's SMPL state, joints and (stored) vertices at the
labels' time, in the world and in the sensor frame, in the writer's key order."""

from __future__ import annotations

import numpy as np

from simlidar.simulate.people import Person, smpl_to_frame
from simlidar.simulate.scene_scan import MovingScene

LABEL_KEYS = ("pose", "trans", "pose_sensor", "trans_sensor", "joints_world", "joints_sensor", "num_points", "time_s")  # the writer's order (then "vertices" when stored)


def person_labels(person: Person, times: np.ndarray, store_vertices: bool, sensor_from_world: np.ndarray | None,
                  moving: MovingScene | None) -> dict[str, np.ndarray]:
    """Ground truth of one person at ``times`` (N,) s: SMPL pose and translation in the world and in
    the sensor frame (``sensor_from_world`` (4,4); None: the moving platform's frame at each
    time), FK joints in both frames, and the posed vertices when stored."""
    pose, trans = person.state_at(times)
    out = {"pose": pose, "trans": trans, "time_s": times}
    if store_vertices:
        out["vertices"], joints = person.posed(times)
    else:
        joints = person.joints(times)
    if sensor_from_world is not None:
        out["pose_sensor"], out["trans_sensor"] = smpl_to_frame(pose, trans, person.pelvis_rest, sensor_from_world)
        out["joints_sensor"] = joints @ sensor_from_world[:3, :3].T + sensor_from_world[:3, 3]
    else:
        at_time = [np.linalg.inv(moving.platform.pose(float(t))) for t in times]  # sensor from world at each time
        in_sensor = [smpl_to_frame(pose[i : i + 1], trans[i : i + 1], person.pelvis_rest, T) for i, T in enumerate(at_time)]
        out["pose_sensor"] = np.concatenate([p for p, _ in in_sensor])
        out["trans_sensor"] = np.concatenate([t for _, t in in_sensor])
        out["joints_sensor"] = np.stack([joints[i] @ T[:3, :3].T + T[:3, 3] for i, T in enumerate(at_time)])
    out["joints_world"] = joints
    return out


def in_writer_order(gt: dict, store_vertices: bool) -> dict[str, np.ndarray]:
    """The ground-truth dict in the writer's key order (empty arrays for a scene without people)."""
    keys = LABEL_KEYS + (("vertices",) if store_vertices else ())
    return {k: gt.get(k, np.zeros(0)) for k in keys}
