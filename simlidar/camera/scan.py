"""A camera frame beside one LiDAR sweep (``simlidar scan --camera``; docs/TOOLS.md, docs/CAMERA.md).

The camera is rendered at the sweep's mid time ``t_mid = sweep_period_s / 2`` (s since the sweep's
start): the people are posed at ``t_mid``, and the camera's world pose is
``world_from_camera(camera, world_from_sensor(t_mid))``, the LiDAR's world pose at that instant
(on a moving platform the platform's pose then) carried through the camera's
``camera_from_lidar``. Every LiDAR point of the sweep is moved into the world at its own firing
instant (``simlidar.platform.points_at_firing``, as ``points_in_world``), then projected through
the camera's world pose, which is right for a static and for a moving sensor alike.

Files, next to ``out`` (the LiDAR point file) with ``name = <out stem>_<camera name>``::

    name.png                 the RGB image (8-bit sRGB)
    name_points.png          the RGB with every LiDAR point in view drawn: background points one
                             pixel each, coloured by depth along the camera axis (red near ... blue
                             far, 2nd to 98th percentile of the points in view), drawn far to near;
                             people's points 3x3 px magenta squares, drawn last
    name/                    simlidar.camera.io.write_frame(name, 0, frame, time_s=t_mid):
                             rgb/000000.png, depth/000000.exr, instance/000000.png, part/000000.png,
                             labels/000000.json (joints, boxes, camera, world_from_camera)

Every file is written atomically (``simlidar.atomic``). No occlusion test: a point hidden from the
camera but seen by the LiDAR (parallax) is drawn too.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np
from PIL import Image

from simlidar.atomic import atomic_path
from simlidar.camera.io import depth_colors, draw_points, write_frame
from simlidar.camera.model import in_image, invert_rigid, project, world_from_camera
from simlidar.camera.render import PosedPerson
from simlidar.errors import fail
from simlidar.platform import points_at_firing

PERSON_COLOR = (255, 0, 255)  # magenta: no depth colour (red, yellow, green, cyan, blue) is magenta
BACKGROUND_RADIUS = 0         # background points: one pixel each (the image stays visible between them)
PERSON_RADIUS = 1             # people's points: 3x3 pixel squares


def file_stem(name: str) -> str:
    """A camera name usable in a file name: anything but letters, digits, ``.``, ``_`` and ``-``
    becomes ``_`` (a ROS ``camera_name`` may hold ``/``)."""
    return re.sub(r"[^A-Za-z0-9._-]", "_", name).strip(".") or "camera"


def camera_paths(out: str | Path, camera_name: str) -> dict[str, Path]:
    """The paths ``write_camera_scan`` writes for the LiDAR point file ``out``: ``rgb``
    (``<stem>_<camera>.png``), ``points`` (``<stem>_<camera>_points.png``), ``folder``
    (``<stem>_<camera>/``, ``write_frame``'s layout)."""
    out = Path(out)
    base = f"{out.stem}_{file_stem(camera_name)}"
    return {"rgb": out.with_name(f"{base}.png"), "points": out.with_name(f"{base}_points.png"),
            "folder": out.with_name(base)}


def posed_people(bodies: Sequence, t: float) -> list:
    """``PosedPerson``s of ``bodies`` (``simlidar.simulate.bodies.BodyInstance``) at absolute time
    ``t`` (s): the surface the LiDAR sees (clothed when dressed), its SMPL parts, the 24 joints;
    person k (0-based) has ``instance_id`` k, so the camera's instance image shows k + 1 as the
    LiDAR's ``instance`` field does. Albedo: the person's reflectivity (per garment when dressed)."""
    people = []
    times = np.array([float(t)])
    for k, b in enumerate(bodies):
        if b.joints_fn is None:
            raise fail(f"person {k}", "joints_fn", "a body with joints (simlidar.simulate.people.Person.instance())")
        vertices, joints = np.asarray(b.pose_fn(times)[0], np.float64), np.asarray(b.joints_fn(times)[0], np.float64)
        people.append(PosedPerson(vertices, b.faces, joints, k, vertex_parts=np.asarray(b.vertex_parts),
                                  albedo=float(b.reflectivity), face_albedo=b.face_reflectivity))
    return people


@dataclass
class PointsOverlay:
    """The projected LiDAR points: ``uv`` (N,2) distorted pixels, ``z`` (N,) depth along the camera
    axis (m), ``visible`` (N,) in front and inside the image, ``person`` (N,) on a person; the image."""

    image: np.ndarray
    uv: np.ndarray
    z: np.ndarray
    visible: np.ndarray
    person: np.ndarray


def overlay_points(rgb: np.ndarray, camera, world_from_camera: np.ndarray, points_world: np.ndarray,
                   instance: np.ndarray, radius: int = BACKGROUND_RADIUS,
                   person_radius: int = PERSON_RADIUS) -> PointsOverlay:
    """Project ``points_world`` (N,3) through the camera posed at ``world_from_camera`` (4,4) and
    draw them on ``rgb`` (module docstring: background points by depth, far to near, as
    (2 ``radius`` + 1)-pixel squares; people's points (``instance`` > 0) magenta
    (2 ``person_radius`` + 1)-pixel squares on top)."""
    C = invert_rigid(world_from_camera)
    pc = np.asarray(points_world, dtype=np.float64).reshape(-1, 3) @ C[:3, :3].T + C[:3, 3]
    uv, front = project(camera, pc)
    z = pc[:, 2]
    visible = front & in_image(camera, uv)
    person = np.asarray(instance).reshape(-1) > 0
    img = np.array(rgb, dtype=np.uint8, copy=True)
    bg = np.nonzero(visible & ~person)[0]
    if len(bg):
        bg = bg[np.argsort(-z[bg], kind="stable")]  # far first: nearer points end on top
        near, far = np.percentile(z[bg], [2.0, 98.0])
        img = draw_points(img, uv[bg], depth_colors(z[bg], near, max(far, near + 1e-3)), radius=radius)
    on = np.nonzero(visible & person)[0]
    if len(on):
        img = draw_points(img, uv[on], np.array(PERSON_COLOR, np.uint8), radius=person_radius)
    return PointsOverlay(img, uv, z, visible, person)


def write_png(path: Path, rgb: np.ndarray) -> Path:
    """An 8-bit RGB PNG, atomically."""
    with atomic_path(path, suffix=".png") as tmp:
        Image.fromarray(np.ascontiguousarray(rgb, dtype=np.uint8)).save(tmp, format="PNG")
    return path


@dataclass
class CameraScan:
    """What ``write_camera_scan`` rendered and wrote."""

    paths: dict[str, Path]
    frame: object           # the CameraFrame
    overlay: PointsOverlay
    time_s: float

    def summary(self) -> str:
        """One line: the files, the camera, the time and the points in view."""
        cam, p = self.frame.camera, self.paths
        vis = self.overlay.visible
        people = [f"person {i + 1}: {n} px" for i, n in
                  enumerate(int(np.count_nonzero(self.frame.instance == k + 1)) for k in self.frame.instance_ids)]
        return (f"{p['rgb']}, {p['points']}, {p['folder']}/ (depth, instance, part, labels): {cam.name} "
                f"{cam.width}x{cam.height} at t = {self.time_s:.3f} s, spp {self.frame.spp}; "
                f"{int(vis.sum())} of {len(vis)} points in view ({int((vis & self.overlay.person).sum())} on people)"
                + (f"; {', '.join(people)}" if people else ""))


def write_camera_scan(renderer, out: str | Path, bodies: Sequence, xyz_sensor: np.ndarray, times_s: np.ndarray,
                      instance: np.ndarray, world_from_sensor_at, t_mid: float, *, spp: int, seed: int) -> CameraScan:
    """Render ``renderer``'s camera at absolute time ``t_mid`` (s) and write the files of the module
    docstring next to ``out``. ``bodies`` the people (``BodyInstance``), ``xyz_sensor`` (N,3) the
    sweep's points in the sensor frame of their firing instants ``times_s`` (N,, absolute s),
    ``instance`` (N,) their person (0: none); ``world_from_sensor_at`` a (4,4) pose or a function of
    times -> (N,4,4) poses."""
    camera = renderer.camera
    if callable(world_from_sensor_at):
        T_sensor = np.asarray(world_from_sensor_at(np.array([float(t_mid)])), dtype=np.float64)[0]
    else:
        T_sensor = np.asarray(world_from_sensor_at, dtype=np.float64)
    T_cam = world_from_camera(camera, T_sensor)
    frame = renderer.render(T_cam, posed_people(bodies, t_mid), spp=spp, seed=seed)
    pts_w = points_at_firing(xyz_sensor, times_s, world_from_sensor_at)
    ov = overlay_points(frame.rgb, camera, T_cam, pts_w, instance)
    paths = camera_paths(out, camera.name)
    write_frame(paths["folder"], 0, frame, time_s=float(t_mid))
    write_png(paths["rgb"], frame.rgb)
    write_png(paths["points"], ov.image)
    return CameraScan(paths, frame, ov, float(t_mid))
