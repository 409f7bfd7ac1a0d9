"""An RGB camera beside the LiDAR: intrinsics, Brown–Conrady distortion, the LiDAR→camera extrinsic.

Frames (docs/CAMERA.md, docs/CONVENTIONS.md):

- **camera frame**: OpenCV's, x right, y down, z forward (the optical axis), metres;
- **LiDAR sensor frame**: x forward, y left, z up, metres;
- **world**: z-up, metres.

Pixels follow OpenCV: pixel (row j, column i) has its centre at (u, v) = (i, j), so the image spans
u in [-0.5, width - 0.5), v in [-0.5, height - 0.5). A point (X, Y, Z) in the camera frame projects to
the ideal normalized point (x, y) = (X/Z, Y/Z), is distorted exactly as ``cv2.projectPoints`` does
with ``distCoeffs = (k1, k2, p1, p2, k3)``::

    r2 = x^2 + y^2,  radial = 1 + k1 r2 + k2 r2^2 + k3 r2^3
    xd = x radial + 2 p1 x y + p2 (r2 + 2 x^2)
    yd = y radial + p1 (r2 + 2 y^2) + 2 p2 x y
    u = fx xd + cx,  v = fy yd + cy

and ``undistort_pixels`` inverts that iteratively (as ``cv2.undistortPoints``, run to convergence).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from simlidar.errors import fail

# camera_from_lidar of a camera at the LiDAR's origin looking along the LiDAR's +x (forward):
# x_cam = -y_lidar (right), y_cam = -z_lidar (down), z_cam = x_lidar (forward)
CAMERA_FROM_LIDAR_AXES = np.array([[0.0, -1.0, 0.0, 0.0],
                                   [0.0, 0.0, -1.0, 0.0],
                                   [1.0, 0.0, 0.0, 0.0],
                                   [0.0, 0.0, 0.0, 1.0]])


def _rigid(source: str, name: str, m, tol: float = 1e-4) -> np.ndarray:
    """A (4,4) float64 read-only rigid transform (rotation orthonormal within ``tol``, det +1)."""
    try:
        a = np.array(m, dtype=np.float64)
    except (TypeError, ValueError):
        raise fail(source, name, "a 4x4 matrix of numbers") from None
    if a.shape != (4, 4) or not np.all(np.isfinite(a)):
        raise fail(source, name, f"a finite 4x4 matrix, got shape {a.shape}")
    if not np.allclose(a[3], [0, 0, 0, 1], atol=1e-9):
        raise fail(source, name, "a rigid transform whose last row is 0 0 0 1")
    r = a[:3, :3]
    if not np.allclose(r @ r.T, np.eye(3), atol=tol) or np.linalg.det(r) < 0:
        raise fail(source, name, "a rigid transform (an orthonormal rotation with determinant +1, no scale)")
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class Camera:
    """A pinhole camera with Brown–Conrady lens distortion, mounted on the LiDAR.

    ``fx, fy`` focal lengths and ``cx, cy`` principal point, in pixels (OpenCV convention: the
    centre of pixel (row j, column i) is (u, v) = (i, j)); ``width, height`` in pixels;
    ``k1, k2, p1, p2, k3`` the distortion coefficients in OpenCV's ``distCoeffs`` order
    (dimensionless, for normalized image coordinates); ``camera_from_lidar`` (4,4) maps points
    from the LiDAR sensor frame (x forward, y left, z up) into the camera frame (x right, y down,
    z forward), metres: ``p_cam = T[:3,:3] @ p_lidar + T[:3,3]``; ``fps`` frames per second;
    ``exposure_s`` the exposure (shutter) time in seconds (recorded; the renderer does not blur).
    """

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int
    k1: float = 0.0
    k2: float = 0.0
    p1: float = 0.0
    p2: float = 0.0
    k3: float = 0.0
    camera_from_lidar: np.ndarray = field(default_factory=lambda: CAMERA_FROM_LIDAR_AXES.copy())
    fps: float = 30.0
    exposure_s: float = 0.01
    name: str = "camera"

    def __post_init__(self) -> None:
        src = f"camera {self.name!r}"
        for f in ("fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3", "fps", "exposure_s"):
            v = getattr(self, f)
            if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)) or not math.isfinite(v):
                raise fail(src, f, f"a finite number, got {v!r}")
            object.__setattr__(self, f, float(v))
        for f in ("width", "height"):
            v = getattr(self, f)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
                raise fail(src, f, f"a positive integer (pixels), got {v!r}")
            object.__setattr__(self, f, int(v))
        if self.fx <= 0 or self.fy <= 0:
            raise fail(src, "fx/fy", f"positive focal lengths in pixels, got {self.fx}, {self.fy}")
        if self.fps <= 0 or self.exposure_s < 0:
            raise fail(src, "fps/exposure_s", "fps > 0 and exposure_s >= 0")
        object.__setattr__(self, "camera_from_lidar", _rigid(src, "camera_from_lidar", self.camera_from_lidar))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Camera):
            return NotImplemented
        return all(getattr(self, f) == getattr(other, f) for f in _SCALARS) and \
            np.array_equal(self.camera_from_lidar, other.camera_from_lidar)

    __hash__ = None  # type: ignore[assignment]  (holds an array)

    @property
    def K(self) -> np.ndarray:
        """(3,3) float64 intrinsic matrix [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] (pixels)."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def dist_coeffs(self) -> np.ndarray:
        """(5,) float64 ``(k1, k2, p1, p2, k3)``: OpenCV's ``distCoeffs`` order."""
        return np.array([self.k1, self.k2, self.p1, self.p2, self.k3])

    @property
    def has_distortion(self) -> bool:
        """Whether any distortion coefficient is non-zero."""
        return bool(np.any(self.dist_coeffs != 0.0))

    @property
    def lidar_from_camera(self) -> np.ndarray:
        """(4,4) float64 inverse of ``camera_from_lidar``."""
        return invert_rigid(self.camera_from_lidar)

    def record(self) -> dict:
        """A JSON-able description (what ``simlidar.camera.io`` writes beside the images)."""
        return {"name": self.name, "width": self.width, "height": self.height, "fx": self.fx, "fy": self.fy,
                "cx": self.cx, "cy": self.cy, "dist_coeffs": self.dist_coeffs.tolist(),
                "dist_model": "opencv k1 k2 p1 p2 k3 (plumb_bob)", "camera_from_lidar": self.camera_from_lidar.tolist(),
                "fps": self.fps, "exposure_s": self.exposure_s}


_SCALARS = ("fx", "fy", "cx", "cy", "width", "height", "k1", "k2", "p1", "p2", "k3", "fps", "exposure_s", "name")


def invert_rigid(T: np.ndarray) -> np.ndarray:
    """(4,4) float64 inverse of a rigid transform: [R^T, -R^T t]."""
    T = np.asarray(T, dtype=np.float64)
    out = np.eye(4)
    out[:3, :3] = T[:3, :3].T
    out[:3, 3] = -T[:3, :3].T @ T[:3, 3]
    return out


def camera_from_world(camera: Camera, world_from_sensor: np.ndarray) -> np.ndarray:
    """(4,4) float64 camera_from_world of a camera on a LiDAR whose pose is ``world_from_sensor``
    (4,4, LiDAR sensor frame → z-up world, metres): ``camera_from_lidar @ inverse(world_from_sensor)``."""
    return camera.camera_from_lidar @ invert_rigid(world_from_sensor)


def world_from_camera(camera: Camera, world_from_sensor: np.ndarray) -> np.ndarray:
    """(4,4) float64 pose of the camera in the world: ``world_from_sensor @ lidar_from_camera``."""
    return np.asarray(world_from_sensor, dtype=np.float64) @ camera.lidar_from_camera


def _distort_normalized(camera: Camera, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Brown–Conrady distortion of ideal normalized coordinates, OpenCV's formula and order."""
    k1, k2, p1, p2, k3 = camera.k1, camera.k2, camera.p1, camera.p2, camera.k3
    r2 = x * x + y * y
    radial = 1 + k1 * r2 + k2 * r2 * r2 + k3 * r2 * r2 * r2
    a1, a2, a3 = 2 * x * y, r2 + 2 * x * x, r2 + 2 * y * y
    return x * radial + p1 * a1 + p2 * a2, y * radial + p1 * a3 + p2 * a1


def distort_normalized(camera: Camera, xy: np.ndarray) -> np.ndarray:
    """(N,2) float64 distorted pixels (u, v) of ideal normalized image coordinates ``xy`` (N,2) = (X/Z, Y/Z)."""
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    xd, yd = _distort_normalized(camera, xy[:, 0], xy[:, 1])
    return np.stack([camera.fx * xd + camera.cx, camera.fy * yd + camera.cy], axis=1)


def project(camera: Camera, points_cam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Project points of the camera frame (N,3), metres, to distorted pixels.

    Returns ``uv`` (N,2) float64 — exactly ``cv2.projectPoints(points, 0, 0, K, distCoeffs)``
    for points with Z != 0 (OpenCV's formula, evaluated the same way also for Z < 0; NaN where
    Z == 0) — and ``in_front`` (N,) bool, Z > 0. Whether a pixel lies in the image is the
    caller's test (``in_image``).
    """
    p = np.asarray(points_cam, dtype=np.float64).reshape(-1, 3)
    z = p[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = np.where(z != 0, 1.0 / np.where(z != 0, z, 1.0), np.nan)
    xy = p[:, :2] * inv[:, None]
    return distort_normalized(camera, xy), z > 0


def in_image(camera: Camera, uv: np.ndarray) -> np.ndarray:
    """(N,) bool: pixel coordinates inside the image, -0.5 <= u < width - 0.5 and likewise v
    (the pixel whose centre is nearest lies in the image)."""
    uv = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
    with np.errstate(invalid="ignore"):
        return (uv[:, 0] >= -0.5) & (uv[:, 0] < camera.width - 0.5) & (uv[:, 1] >= -0.5) & (uv[:, 1] < camera.height - 0.5)


def undistort_pixels(camera: Camera, uv: np.ndarray, *, normalized: bool = False, max_iterations: int = 100,
                     tolerance_px: float = 1e-9) -> np.ndarray:
    """Invert the lens distortion of pixels ``uv`` (N,2): the ideal pinhole pixels (same fx, fy,
    cx, cy; as ``cv2.undistortPoints(uv, K, d, P=K)``) or, with ``normalized``, the ideal
    normalized coordinates (X/Z, Y/Z) (as ``cv2.undistortPoints(uv, K, d)``). (N,2) float64.

    OpenCV's fixed-point iteration ``x = (x0 - tangential(x)) / radial(x)`` (which OpenCV stops
    after 5 iterations by default) followed by Newton steps on the distortion, until the
    distorted result is within ``tolerance_px`` of ``uv``; a pixel that does not converge (beyond
    the region where the polynomial is invertible) is NaN.
    """
    uv = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
    x0 = (uv[:, 0] - camera.cx) / camera.fx
    y0 = (uv[:, 1] - camera.cy) / camera.fy
    x, y = x0.copy(), y0.copy()
    if camera.has_distortion:
        k1, k2, p1, p2, k3 = camera.k1, camera.k2, camera.p1, camera.p2, camera.k3
        with np.errstate(all="ignore"):
            for _ in range(10):  # OpenCV's scheme: a good start
                r2 = x * x + y * y
                icdist = 1.0 / (1 + ((k3 * r2 + k2) * r2 + k1) * r2)
                dx = 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
                dy = p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
                x, y = (x0 - dx) * icdist, (y0 - dy) * icdist
            tol = tolerance_px / max(camera.fx, camera.fy)
            for _ in range(max_iterations):  # Newton on distort(x, y) = (x0, y0)
                xd, yd = _distort_normalized(camera, x, y)
                ex, ey = xd - x0, yd - y0
                if not np.any(np.abs(ex) > tol) and not np.any(np.abs(ey) > tol):
                    break
                r2 = x * x + y * y
                radial = 1 + k1 * r2 + k2 * r2 * r2 + k3 * r2 * r2 * r2
                dradial = 2 * (k1 + 2 * k2 * r2 + 3 * k3 * r2 * r2)  # d radial / d r2 times 2
                jxx = radial + x * dradial * x + 2 * p1 * y + 6 * p2 * x
                jxy = x * dradial * y + 2 * p1 * x + 2 * p2 * y
                jyx = y * dradial * x + 2 * p1 * x + 2 * p2 * y
                jyy = radial + y * dradial * y + 6 * p1 * y + 2 * p2 * x
                det = jxx * jyy - jxy * jyx
                x = x - (jyy * ex - jxy * ey) / det
                y = y - (-jyx * ex + jxx * ey) / det
            xd, yd = _distort_normalized(camera, x, y)
            bad = ~((np.abs(xd - x0) * camera.fx <= 1e-6) & (np.abs(yd - y0) * camera.fy <= 1e-6))
        x[bad] = np.nan
        y[bad] = np.nan
    if normalized:
        return np.stack([x, y], axis=1)
    return np.stack([camera.fx * x + camera.cx, camera.fy * y + camera.cy], axis=1)


def pixel_grid(camera: Camera) -> np.ndarray:
    """(H,W,2) float64 (u, v) of every pixel centre of the (distorted) image: u = column, v = row."""
    v, u = np.mgrid[0:camera.height, 0:camera.width].astype(np.float64)
    return np.stack([u, v], axis=-1)


def pixel_rays(camera: Camera) -> np.ndarray:
    """(H,W,3) float64 unit directions, camera frame (x right, y down, z forward), of the rays
    through every pixel centre of the distorted image (lens distortion undone); NaN where the
    distortion cannot be inverted."""
    xy = undistort_pixels(camera, pixel_grid(camera).reshape(-1, 2), normalized=True)
    d = np.concatenate([xy, np.ones((len(xy), 1))], axis=1)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return d.reshape(camera.height, camera.width, 3)


def project_lidar(camera: Camera, points_lidar: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Project LiDAR points (N,3), sensor frame (x forward, y left, z up), metres, into the image:
    ``uv`` (N,2) float64 distorted pixels, ``z`` (N,) float64 depth along the camera axis (m), and
    ``visible`` (N,) bool, in front of the camera and inside the image (no occlusion test)."""
    p = np.asarray(points_lidar, dtype=np.float64).reshape(-1, 3)
    T = camera.camera_from_lidar
    pc = p @ T[:3, :3].T + T[:3, 3]
    uv, front = project(camera, pc)
    return uv, pc[:, 2], front & in_image(camera, uv)
