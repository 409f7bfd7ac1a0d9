"""Camera presets of common rigs (with their sources) and a reader for OpenCV / ROS calibration files.

    from simlidar.camera.presets import load_camera, read_calibration
    cam = load_camera("kitti-cam2")            # a preset name ...
    cam = load_camera("calib/head_cam.yaml")   # ... or a calibration file
    cam = read_calibration("ost.yaml", camera_from_lidar=T)  # T: (4,4) LiDAR -> camera

Calibration files (docs/CAMERA.md): OpenCV's ``cv::FileStorage`` YAML (``%YAML:1.0``, matrices as
``!!opencv-matrix {rows, cols, dt, data}``) or JSON (matrices as ``{"type_id": "opencv-matrix",
rows, cols, dt, data}``), with ``image_width``, ``image_height``, ``camera_matrix`` and
``distortion_coefficients`` as OpenCV's calibration sample writes them; ROS ``camera_calibration``'s
YAML (the same keys with ``{rows, cols, data}`` and ``distortion_model: plumb_bob``); or a ROS
``sensor_msgs/CameraInfo`` dump (``width``, ``height``, ``K``, ``D``, ``distortion_model``). An
optional ``camera_from_lidar`` 4x4 matrix (any of those matrix forms) sets the extrinsic.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from simlidar.camera.model import CAMERA_FROM_LIDAR_AXES, Camera
from simlidar.errors import SimlidarError, fail
from simlidar.limits import BoundedLoader, parse_json, parse_yaml, read_text_bounded

# --- KITTI raw, 2011_09_26, rectified left colour camera (cam2) ---------------------------------------
# Geiger et al., "Vision meets Robotics: The KITTI Dataset", IJRR 2013; the raw-data calibration
# 2011_09_26_calib.zip. Numbers copied from the public repository
#   ssharifbe23-cell/UCS645-Project---Road-Mapping-Pipeline, calib/calib_cam_to_cam.txt (P_rect_02)
#   and calib/calib_velo_to_cam.txt (R, T; calib_time 15-Mar-2012 11:37:16), commit cc114f2bcb2a;
# that copy sets R_rect_00 to the identity, so R_rect_00 below is the 2011_09_26 file's own, as quoted
# identically by several public repositories that cite that file (the index holds no complete copy).
# S_rect_02 (the rectified size) is 1242 x 375. The cameras are triggered by the Velodyne at 10 Hz;
# the paper gives a maximum shutter time of 2 ms.
_KITTI_P_RECT_02 = np.array([[7.215377e+02, 0.000000e+00, 6.095593e+02, 4.485728e+01],
                             [0.000000e+00, 7.215377e+02, 1.728540e+02, 2.163791e-01],
                             [0.000000e+00, 0.000000e+00, 1.000000e+00, 2.745884e-03]])
_KITTI_R_RECT_00 = np.array([[9.999239e-01, 9.837760e-03, -7.445048e-03],
                             [-9.869795e-03, 9.999421e-01, -4.278459e-03],
                             [7.402527e-03, 4.351614e-03, 9.999631e-01]])
_KITTI_VELO_R = np.array([[7.533745e-03, -9.999714e-01, -6.166020e-04],
                          [1.480249e-02, 7.280733e-04, -9.998902e-01],
                          [9.998621e-01, 7.523790e-03, 1.480755e-02]])
_KITTI_VELO_T = np.array([-4.069766e-03, -7.631618e-02, -2.717806e-01])


def kitti_camera_from_velo(P_rect: np.ndarray, R_rect_00: np.ndarray, R: np.ndarray, T: np.ndarray) -> np.ndarray:
    """(4,4) rectified-camera-from-Velodyne of KITTI raw: ``[I | t] @ R_rect_00 @ [R | T]`` where
    ``P_rect = K [I | t]`` (t: the rectified camera's offset from rectified cam0, metres), so that
    ``P_rect @ R_rect_00 @ Tr_velo_to_cam @ x`` and ``K @ camera_from_velo @ x`` agree."""
    K = P_rect[:, :3]
    t = np.linalg.solve(K, P_rect[:, 3])
    velo = np.eye(4)
    velo[:3, :3], velo[:3, 3] = R, T
    rect = np.eye(4)
    rect[:3, :3] = R_rect_00
    shift = np.eye(4)
    shift[:3, 3] = t
    return shift @ rect @ velo  # the published 7-digit rotations are orthonormal to ~1e-6: kept as published


def _kitti_cam2() -> Camera:
    P = _KITTI_P_RECT_02
    return Camera(fx=P[0, 0], fy=P[1, 1], cx=P[0, 2], cy=P[1, 2], width=1242, height=375,
                  camera_from_lidar=kitti_camera_from_velo(P, _KITTI_R_RECT_00, _KITTI_VELO_R, _KITTI_VELO_T),
                  fps=10.0, exposure_s=0.002, name="kitti-cam2")


# --- TUM RGB-D, freiburg1 (Kinect v1 RGB camera, 640 x 480, 30 Hz) ----------------------------------
# Sturm et al., "A Benchmark for the Evaluation of RGB-D SLAM Systems", IROS 2012: the published
# calibration of the fr1 RGB camera, OpenCV order. Copied from the public repository
#   raulmur/ORB_SLAM2, Examples/RGB-D/TUM1.yaml (commit 0d9b0cdfb924): Camera.fx/fy/cx/cy, k1 k2 p1 p2 k3.
# The Kinect has no LiDAR: camera_from_lidar is a nominal mount (the camera 10 cm below the LiDAR,
# optical axis along the LiDAR's forward +x), and exposure_s a nominal 1/60 s.
def _tum_fr1() -> Camera:
    T = CAMERA_FROM_LIDAR_AXES.copy()
    T[:3, 3] = -T[:3, :3] @ np.array([0.0, 0.0, -0.10])
    return Camera(fx=517.306408, fy=516.469215, cx=318.643040, cy=255.313989, width=640, height=480,
                  k1=0.262383, k2=-0.953104, p1=-0.005358, p2=0.002628, k3=1.163314,
                  camera_from_lidar=T, fps=30.0, exposure_s=1.0 / 60.0, name="tum-fr1-rgb")


PRESETS = {"kitti-cam2": _kitti_cam2, "tum-fr1-rgb": _tum_fr1}


def list_cameras() -> list[str]:
    """The preset names."""
    return sorted(PRESETS)


def load_camera(name_or_path: str | Path, **kwargs: Any) -> Camera:
    """A preset by name (``list_cameras()``) or a calibration file (``read_calibration``, which
    takes the keyword arguments)."""
    key = str(name_or_path)
    if key in PRESETS and not kwargs:
        return PRESETS[key]()
    p = Path(key)
    if p.suffix.lower() in (".yaml", ".yml", ".json"):
        return read_calibration(p, **kwargs)
    raise fail(key, None, f"a camera preset ({', '.join(list_cameras())}) or a calibration file (.yaml, .yml, .json)")


# --- calibration files ------------------------------------------------------------------------------
def _yaml_loader() -> type:
    class _Loader(BoundedLoader):
        """The bounded SafeLoader (``simlidar.limits``) reading OpenCV's ``!!opencv-matrix`` tag as a plain mapping."""

    def matrix(loader, node):
        return dict(loader.construct_mapping(node, deep=True), type_id="opencv-matrix")

    _Loader.add_constructor("tag:yaml.org,2002:opencv-matrix", matrix)
    _Loader.add_constructor("tag:yaml.org,2002:opencv-nd-matrix", matrix)
    return _Loader


def _read_mapping(path: Path) -> dict:
    """A calibration file's mapping (JSON or YAML; OpenCV's ``%YAML:1.0`` header dropped), read
    within the limits of every input (``simlidar.limits``)."""
    text = read_text_bounded(path, "calibration")
    if path.suffix.lower() == ".json":
        data = parse_json(text, str(path))
    else:
        lines = text.splitlines()
        header = 1 if lines and lines[0].startswith("%YAML") else 0  # OpenCV writes "%YAML:1.0", which PyYAML refuses
        data = parse_yaml("\n".join(lines[header:]), str(path), loader=_yaml_loader(), line_offset=header)
    if not isinstance(data, dict):
        raise fail(str(path), None, "a mapping of calibration fields (image_width, camera_matrix, ...)")
    return data


def _matrix(path: Path, data: dict, key: str, shapes: tuple[tuple[int, int], ...], what: str) -> np.ndarray:
    """A matrix field: {rows, cols, data} (OpenCV YAML/JSON, ROS) or a flat/nested list."""
    value = data[key]
    src = str(path)
    if isinstance(value, dict):
        if "data" not in value:
            raise fail(src, key, f"{what}: a matrix with rows, cols and data")
        rows, cols, flat = value.get("rows"), value.get("cols"), value["data"]
        try:
            a = np.array(flat, dtype=np.float64).ravel()
        except (TypeError, ValueError):
            raise fail(src, f"{key}.data", f"{what}: a list of numbers") from None
        if not all(isinstance(n, int) and not isinstance(n, bool) for n in (rows, cols)) or rows * cols != a.size:
            raise fail(src, key, f"{what}: rows x cols matching the {a.size} numbers of data, "
                                 f"got rows={rows!r} cols={cols!r}")
        shape = (rows, cols)
    else:
        try:
            a = np.array(value, dtype=np.float64)
        except (TypeError, ValueError):
            raise fail(src, key, f"{what}: a list of numbers") from None
        flat = a.ndim == 1
        shape = a.shape if a.ndim == 2 else (1, a.size)
        a = a.ravel()
        if flat and any(r * c == a.size for r, c in shapes):  # a flat list, row-major
            shape = next((r, c) for r, c in shapes if r * c == a.size)
    if not np.all(np.isfinite(a)):
        raise fail(src, key, f"{what}: finite numbers")
    if shapes and not any(shape == s or (s[0] * s[1] == a.size and 1 in s and 1 in shape) for s in shapes):
        raise fail(src, key, f"{what}: {' or '.join(f'{r}x{c}' for r, c in shapes)}, got {shape[0]}x{shape[1]}")
    return a


def _first(data: dict, *keys: str) -> str | None:
    return next((k for k in keys if k in data), None)


def read_calibration(path: str | Path, *, camera_from_lidar: np.ndarray | None = None, fps: float | None = None,
                     exposure_s: float | None = None, name: str | None = None) -> Camera:
    """A ``Camera`` from an OpenCV (YAML/JSON) or ROS calibration file (module docstring).

    The extrinsic is ``camera_from_lidar`` when given, else the file's ``camera_from_lidar``
    field, else ``CAMERA_FROM_LIDAR_AXES`` (the camera at the LiDAR origin, looking along its +x).
    ``fps`` / ``exposure_s`` likewise (file fields ``fps``, ``exposure_s``; defaults 30 and 0.01 s).
    Bad input raises ``SimlidarError`` naming the file and the field.
    """
    path = Path(path)
    src = str(path)
    data = _read_mapping(path)
    wk, hk = _first(data, "image_width", "width"), _first(data, "image_height", "height")
    kk = _first(data, "camera_matrix", "K", "k")
    dk = _first(data, "distortion_coefficients", "D", "d")
    for key, label in ((wk, "image_width"), (hk, "image_height"), (kk, "camera_matrix")):
        if key is None:
            raise fail(src, label, "missing (an OpenCV or ROS camera calibration: image_width, image_height, camera_matrix)")
    size = []
    for key in (wk, hk):
        v = data[key]
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise fail(src, key, f"a positive integer (pixels), got {v!r}")
        size.append(v)
    K = _matrix(path, data, kk, ((3, 3),), "the 3x3 camera matrix").reshape(3, 3)
    if K[0, 1] != 0 or K[1, 0] != 0 or not np.allclose(K[2], [0, 0, 1]):
        raise fail(src, kk, f"a camera matrix [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] (no skew), got {K.tolist()}")
    model = data.get("distortion_model", "plumb_bob")
    if model not in ("plumb_bob", "rational_polynomial"):
        raise fail(src, "distortion_model",
                   f"plumb_bob (OpenCV k1 k2 p1 p2 k3) or rational_polynomial with zero k4..k6, got {model!r}")
    d = np.zeros(5)
    if dk is not None:
        dist = _matrix(path, data, dk, (), "the distortion coefficients")
        if dist.size not in (0, 4, 5, 8, 12, 14):
            raise fail(src, dk, f"4, 5, 8, 12 or 14 coefficients (OpenCV's distCoeffs), got {dist.size}")
        if dist.size > 5 and np.any(dist[5:] != 0):
            raise fail(src, dk, "k1 k2 p1 p2 k3 only: the rational / thin-prism / tilt terms beyond the fifth must be 0")
        d[:min(5, dist.size)] = dist[:5]
    if camera_from_lidar is None:
        camera_from_lidar = CAMERA_FROM_LIDAR_AXES
        if "camera_from_lidar" in data:
            camera_from_lidar = _matrix(path, data, "camera_from_lidar", ((4, 4),), "the 4x4 LiDAR->camera transform").reshape(4, 4)
    scalars = {}
    for key, given, default in (("fps", fps, 30.0), ("exposure_s", exposure_s, 0.01)):
        v = given if given is not None else data.get(key, default)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v):
            raise fail(src, key, f"a finite number, got {v!r}")
        scalars[key] = float(v)
    cam_name = name or str(data.get("camera_name") or path.stem)
    try:
        return Camera(fx=K[0, 0], fy=K[1, 1], cx=K[0, 2], cy=K[1, 2], width=size[0], height=size[1],
                      k1=d[0], k2=d[1], p1=d[2], p2=d[3], k3=d[4], camera_from_lidar=camera_from_lidar,
                      name=cam_name, **scalars)
    except Exception as e:  # the Camera's own one-line check, re-addressed to the file
        if isinstance(e, SimlidarError):
            raise fail(src, None, str(e)) from None
        raise
