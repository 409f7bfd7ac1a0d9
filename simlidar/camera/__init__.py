"""An RGB camera beside the LiDAR (docs/CAMERA.md): the camera model and its lens distortion
(``model``), presets and calibration files (``presets``), a Mitsuba 3 renderer of RGB, depth,
instance and SMPL-part images with 2-D joint and box labels (``render``), and their files
(``io``).

    from simlidar.camera import CameraRenderer, PosedPerson, load_camera, write_frame
    cam = load_camera("tum-fr1-rgb")
    renderer = CameraRenderer(cam, scene.meshes)           # static meshes built once
    frame = renderer.render(world_from_camera, people, spp=16, seed=0)
    write_frame("out/cam", 0, frame)

The renderer imports Mitsuba lazily: the model, presets and io need only numpy.
"""

from simlidar.camera.io import draw_points, write_frame
from simlidar.camera.model import (CAMERA_FROM_LIDAR_AXES, Camera, camera_from_world, distort_normalized, in_image,
                                   invert_rigid, pixel_grid, pixel_rays, project, undistort_pixels, world_from_camera)
from simlidar.camera.presets import PRESETS, list_cameras, load_camera, read_calibration
from simlidar.camera.render import CameraFrame, CameraRenderer, PosedPerson, render_frame

__all__ = ["CAMERA_FROM_LIDAR_AXES", "PRESETS", "Camera", "CameraFrame", "CameraRenderer", "PosedPerson",
           "camera_from_world", "distort_normalized", "draw_points", "in_image", "invert_rigid", "list_cameras",
           "load_camera", "pixel_grid", "pixel_rays", "project", "read_calibration", "render_frame",
           "undistort_pixels", "world_from_camera", "write_frame"]
