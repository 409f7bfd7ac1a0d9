"""A camera frame's per-person labels: the 24 SMPL joints in pixels and whether each is visible,
the amodal box and the box of the person's instance pixels (the rules: ``simlidar.camera.render``'s
docstring), and the SMPL part of a hit on a person."""

from __future__ import annotations

import functools
from typing import TYPE_CHECKING, Callable, Sequence

import numpy as np

from simlidar.body.skeleton import SMPL_PARENTS
from simlidar.camera.model import Camera, distort_normalized, in_image, invert_rigid, project

if TYPE_CHECKING:
    from simlidar.camera.render import PosedPerson

NUM_JOINTS = 24


@functools.cache
def joint_neighbours() -> list[frozenset[int]]:
    """For each SMPL joint: itself, its parent and its children (the parts whose skin covers it)."""
    near = [{j} for j in range(NUM_JOINTS)]
    for j, parent in enumerate(SMPL_PARENTS):
        if parent >= 0:
            near[j].add(int(parent))
            near[int(parent)].add(j)
    return [frozenset(n) for n in near]


def hit_parts(person: PosedPerson, prim: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """SMPL part (0..23) of hits on ``person``'s triangles ``prim`` at barycentric ``uv``: the
    triangle's part, or the part of its vertex nearest the hit."""
    if person.face_parts is not None:
        return person.face_parts[prim].astype(np.int64)
    corner = np.argmax(np.stack([1 - uv[:, 0] - uv[:, 1], uv[:, 0], uv[:, 1]], 1), axis=1)
    return person.vertex_parts[person.faces[prim, corner]].astype(np.int64)


def person_labels(camera: Camera, field: tuple[np.ndarray, np.ndarray], cast: Callable, world_from_camera: np.ndarray,
                  people: Sequence[PosedPerson], instance: np.ndarray):
    """Per person: the 24 joints in pixels (NaN behind the camera) and their visibility
    (``simlidar.camera.render``'s rule, through ``cast(origin, directions)``: the scene's first
    hits, ``CameraScene.cast``), the amodal box (``field``: the normalized image coordinates the
    image covers) and the box of its ``instance`` pixels."""
    cam, c = camera, world_from_camera[:3, 3]
    P = len(people)
    joints_uv = np.full((P, NUM_JOINTS, 2), np.nan, np.float32)
    visible = np.zeros((P, NUM_JOINTS), bool)
    boxes = np.full((P, 4), np.nan, np.float32)
    vboxes = np.full((P, 4), np.nan, np.float32)
    cam_from_world = invert_rigid(world_from_camera)
    for k, p in enumerate(people):
        jc = p.joints @ cam_from_world[:3, :3].T + cam_from_world[:3, 3]
        juv, front = project(cam, jc)
        joints_uv[k] = np.where(front[:, None], juv, np.nan)
        inside = front & in_image(cam, juv)
        if inside.any():
            vec = p.joints - c
            dist = np.linalg.norm(vec, axis=1)
            dirs = vec / dist[:, None]
            t_first, who, jprim, juv_hit = cast(c, dirs)
            tol = 2e-3 + 1e-5 * dist
            clear = t_first >= dist - tol                  # nothing before the joint
            skin = np.zeros(NUM_JOINTS, bool)              # first hit: its own skin over the joint
            own = (who == k + 1) & (t_first < dist + tol)
            if own.any():
                hp = hit_parts(p, jprim[own], juv_hit[own])
                skin[own] = [int(h) in joint_neighbours()[j] for j, h in zip(np.nonzero(own)[0], hp)]
            visible[k] = inside & (clear | skin)
        boxes[k] = amodal_box(cam, field, p.vertices @ cam_from_world[:3, :3].T + cam_from_world[:3, 3])
        rows, cols = np.nonzero(instance == p.instance_id + 1)
        if len(rows):
            vboxes[k] = (cols.min() - 0.5, rows.min() - 0.5, cols.max() + 0.5, rows.max() + 0.5)
    return joints_uv, visible, boxes, vboxes


def amodal_box(cam: Camera, field: tuple[np.ndarray, np.ndarray], pts_cam: np.ndarray) -> np.ndarray:
    """x0, y0, x1, y1 of the projected points in front of the camera, clipped to the image; NaN if
    none / out of view (with lens distortion: beyond ``field``, the image's edge on that side)."""
    z = pts_cam[:, 2]
    front = z > 1e-6
    if not front.any():
        return np.full(4, np.nan)
    xy = pts_cam[front, :2] / z[front, None]
    if cam.has_distortion:
        lo, hi = field
        uv = distort_normalized(cam, np.clip(xy, lo, hi))
        uv = np.where(xy < lo, -np.inf, np.where(xy > hi, np.inf, uv))
    else:
        uv = np.stack([cam.fx * xy[:, 0] + cam.cx, cam.fy * xy[:, 1] + cam.cy], 1)
    x0, y0 = max(uv[:, 0].min(), -0.5), max(uv[:, 1].min(), -0.5)
    x1, y1 = min(uv[:, 0].max(), cam.width - 0.5), min(uv[:, 1].max(), cam.height - 0.5)
    if not (x0 < x1 and y0 < y1):
        return np.full(4, np.nan)
    return np.array([x0, y0, x1, y1])
