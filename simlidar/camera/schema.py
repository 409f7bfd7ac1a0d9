"""The ``cameras:`` section of a generation config's sensor entry (docs/GENERATE.md, "Cameras").

A camera belongs to a LiDAR rig, so it is listed under the sensor entry that carries it::

    sensors:
      - preset: os1-128
        cameras:
          - {preset: kitti-cam2}                                   # the preset's intrinsics and extrinsic
          - name: side
            intrinsics: {fx: 400, fy: 400, cx: 319.5, cy: 239.5, width: 640, height: 480}
            distortion: [-0.1, 0.01, 0, 0, 0]                      # k1 k2 p1 p2 k3 (OpenCV's order)
            pose: {xyz_m: [0, 0, -0.1], rpy_deg: [0, 0, 90]}       # in the LiDAR frame: looks left
            fps: 10, exposure_s: 0.005, spp: 16

``CameraEntry`` validates one entry (types, ranges, exactly one source of intrinsics, at most one
extrinsic, unique names are checked by ``check_names``); ``resolve_camera`` turns it, once, into a
``CameraSetup``: the ``simlidar.camera.Camera`` (intrinsics, distortion, ``camera_from_lidar``,
fps, exposure, name) and the samples per pixel. Downstream code sees only ``CameraSetup``.

Defaults: the extrinsic is the preset's (or the calibration file's); without one, a camera at
the LiDAR origin looking along its +x (``CAMERA_FROM_LIDAR_AXES``). ``fps`` is the LiDAR's
``rate_hz`` (a camera triggered by the LiDAR, as KITTI's), ``exposure_s`` the preset's or the
file's (explicit intrinsics: 0.01 s), ``name`` the preset's name (a calibration file: its stem;
intrinsics: ``camera``), ``spp`` 16.
"""

from __future__ import annotations

import dataclasses
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated

import numpy as np
from pydantic import AfterValidator, Field, model_validator

from simlidar.camera.model import CAMERA_FROM_LIDAR_AXES, Camera, invert_rigid
from simlidar.camera.presets import list_cameras, load_camera, read_calibration
from simlidar.errors import SimlidarError, fail
from simlidar.schema import ConfigPath, Schema, field_error
from simlidar.sensor import world_from_sensor

DEFAULT_SPP = 16
_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]*")  # a folder name on every file system


def _check_preset(name: str) -> str:
    if name not in list_cameras():
        raise ValueError(f"a camera preset ({', '.join(list_cameras())})")
    return name


_NAME_RULE = "a camera name of letters, digits, '.', '_' and '-' (a folder name), at most 64 characters"


Vec3 = Annotated[list[float], Field(min_length=3, max_length=3)]
Row4 = Annotated[list[float], Field(min_length=4, max_length=4)]


class Intrinsics(Schema):
    """Pinhole intrinsics in pixels (OpenCV: the centre of pixel (row j, column i) is (u, v) = (i, j))."""

    fx: float = Field(gt=0.0, le=1e6, description="focal length along x, pixels")
    fy: float = Field(gt=0.0, le=1e6, description="focal length along y, pixels")
    cx: float = Field(ge=-1e5, le=1e5, description="principal point x, pixels")
    cy: float = Field(ge=-1e5, le=1e5, description="principal point y, pixels")
    width: int = Field(ge=1, le=16384, description="image width, pixels")
    height: int = Field(ge=1, le=16384, description="image height, pixels")


class MountPose(Schema):
    """Where the camera sits in the LiDAR frame (x forward, y left, z up): ``xyz_m`` its optical
    centre, m; ``rpy_deg`` roll, pitch, yaw, deg, R = Rz(yaw) Ry(pitch) Rx(roll) applied to a
    camera looking along the LiDAR's +x (as a scene's mount: positive pitch looks down, positive
    yaw turns left)."""

    xyz_m: Vec3 = Field([0.0, 0.0, 0.0], description="optical centre in the LiDAR frame, m")
    rpy_deg: Annotated[list[Annotated[float, Field(ge=-360.0, le=360.0)]], Field(min_length=3, max_length=3)] = Field(
        [0.0, 0.0, 0.0], description="roll, pitch, yaw of the camera from looking along the LiDAR's +x, deg")

    def camera_from_lidar(self) -> np.ndarray:
        """(4,4) float64 LiDAR -> camera (OpenCV frame: x right, y down, z forward)."""
        lidar_from_rig = world_from_sensor([*self.xyz_m, *np.radians(self.rpy_deg)])  # the mount's convention
        return CAMERA_FROM_LIDAR_AXES @ invert_rigid(lidar_from_rig)


class CameraEntry(Schema):
    """One camera of a rig: exactly one of ``preset``, ``calibration`` or ``intrinsics``; at most
    one of ``camera_from_lidar`` or ``pose``."""

    name: str | None = Field(
        None, description="folder and HDF5 group name, unique per sensor (default: the preset's name; a calibration "
                          "file: its stem; intrinsics: camera)")
    preset: Annotated[str, AfterValidator(_check_preset)] | None = Field(
        None, description="a camera preset (simlidar.camera.presets: kitti-cam2, tum-fr1-rgb)")
    calibration: ConfigPath | None = Field(None, min_length=1, description="an OpenCV or ROS calibration file (.yaml, .yml, "
                                                                     ".json), relative to the config file")
    intrinsics: Intrinsics | None = Field(None, description="{fx, fy, cx, cy, width, height}, pixels")
    distortion: Annotated[list[Annotated[float, Field(ge=-1e3, le=1e3)]], Field(min_length=5, max_length=5)] | None = Field(
        None, description="with intrinsics: k1, k2, p1, p2, k3 (OpenCV's distCoeffs order; default none)")
    camera_from_lidar: Annotated[list[Row4], Field(min_length=4, max_length=4)] | None = Field(
        None, description="4x4 LiDAR -> camera (OpenCV frame): p_cam = R p_lidar + t, m (default: the preset's or "
                          "the file's, else a camera at the LiDAR origin looking along +x)")
    pose: MountPose | None = Field(None, description="or the camera's placement in the LiDAR frame: {xyz_m, rpy_deg}")
    fps: float | None = Field(None, gt=0.0, le=1000.0, description="frames per second (default: the LiDAR's rate_hz)")
    exposure_s: float | None = Field(None, ge=0.0, le=1.0, description="exposure time, s (default: the preset's or "
                                                                       "the file's; intrinsics: 0.01)")
    spp: int = Field(DEFAULT_SPP, ge=1, le=4096, description="samples per pixel of the RGB render")

    @model_validator(mode="after")
    def _one_source(self) -> CameraEntry:
        given = [k for k in ("preset", "calibration", "intrinsics") if getattr(self, k) is not None]
        if len(given) != 1:
            raise field_error("preset", "exactly one of 'preset', 'calibration' or 'intrinsics'"
                                        + (f", found {' and '.join(given)}" if given else ""))
        if self.distortion is not None and self.intrinsics is None:
            raise field_error("distortion", "only with 'intrinsics' (a preset or a calibration file has its own)")
        if self.camera_from_lidar is not None and self.pose is not None:
            raise field_error("pose", "one of 'camera_from_lidar' or 'pose', not both")
        if self.camera_from_lidar is not None:
            a = np.array(self.camera_from_lidar, dtype=np.float64)
            r = a[:3, :3]
            if not np.allclose(a[3], [0, 0, 0, 1], atol=1e-9) or not np.allclose(r @ r.T, np.eye(3), atol=1e-4) \
                    or np.linalg.det(r) < 0:
                raise field_error("camera_from_lidar", "a rigid transform: an orthonormal rotation (det +1, no scale) "
                                                       "and a last row 0 0 0 1")
        return self



def check_names(cameras: list[CameraEntry] | None) -> None:
    """Raise a field error (for the sensor entry's validator) when a camera's name is not a folder
    name or two cameras share one. (Checked here, not on the field: the error's location is
    ``cameras[j].name`` either way.)"""
    seen: dict[str, int] = {}
    for j, c in enumerate(cameras or ()):
        name = default_name(c)
        if not _NAME.fullmatch(name) or len(name) > 64:
            what = "" if c.name is not None else f" (the default, from {'the calibration file' if c.calibration else 'the entry'})"
            raise field_error(f"cameras.{j}.name", f"{_NAME_RULE}, found {name!r}{what}")
        if name in seen:
            raise field_error(f"cameras.{j}.name", f"a name unique among the sensor's cameras: cameras[{seen[name]}] "
                                                   f"is also {name!r}")
        seen[name] = j


def default_name(entry: CameraEntry) -> str:
    """The entry's name, or its default: the preset's name, the calibration file's stem, or ``camera``."""
    if entry.name is not None:
        return entry.name
    if entry.preset is not None:
        return entry.preset
    if entry.calibration is not None:
        return Path(entry.calibration).stem
    return "camera"


@dataclass(frozen=True, eq=False)
class CameraSetup:
    """A resolved camera of a rig: the ``Camera`` (its ``name``, intrinsics, distortion,
    ``camera_from_lidar``, ``fps``, ``exposure_s``) and ``spp``, the RGB render's samples per pixel."""

    camera: object  # simlidar.camera.Camera
    spp: int = DEFAULT_SPP

    @property
    def name(self) -> str:
        return self.camera.name


def resolve_camera(entry: CameraEntry, rate_hz: float, source: str, where: str) -> CameraSetup:
    """``entry`` as a ``CameraSetup`` for a LiDAR of ``rate_hz``; errors (a calibration file that
    does not read, a Camera refusing a value) name ``source`` and the field ``where``."""
    try:
        if entry.preset is not None:
            base = load_camera(entry.preset)
        elif entry.calibration is not None:
            base = read_calibration(entry.calibration)
        else:
            i = entry.intrinsics
            d = entry.distortion or [0.0] * 5
            base = Camera(fx=i.fx, fy=i.fy, cx=i.cx, cy=i.cy, width=i.width, height=i.height, k1=d[0], k2=d[1], p1=d[2],
                          p2=d[3], k3=d[4], name="camera")
    except SimlidarError as e:
        key = "calibration" if entry.calibration is not None else "preset" if entry.preset is not None else "intrinsics"
        raise SimlidarError(f"{source}: {where}.{key}: {e}") from None
    changes: dict = {"fps": float(entry.fps) if entry.fps is not None else float(rate_hz)}
    if entry.exposure_s is not None:
        changes["exposure_s"] = float(entry.exposure_s)
    if entry.camera_from_lidar is not None:
        changes["camera_from_lidar"] = np.array(entry.camera_from_lidar, dtype=np.float64)
    elif entry.pose is not None:
        changes["camera_from_lidar"] = entry.pose.camera_from_lidar()
    changes["name"] = default_name(entry)
    if not _NAME.fullmatch(changes["name"]) or len(changes["name"]) > 64:
        raise fail(source, f"{where}.name", f"{_NAME_RULE}, found {changes['name']!r}")
    try:
        camera = dataclasses.replace(base, **changes)
    except SimlidarError as e:
        raise SimlidarError(f"{source}: {where}: {e}") from None
    return CameraSetup(camera=camera, spp=int(entry.spp))
