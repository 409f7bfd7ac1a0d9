"""A shard's cameras (docs/GENERATE.md, Cameras): after its sweeps, each camera's frames rendered from
the same posed people and scene, the images beside the sequence, their times and poses in it."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from simlidar.camera.io import write_frame
from simlidar.camera.model import world_from_camera
from simlidar.camera.render import CameraRenderer, PosedPerson
from simlidar.camera.sequence import FILES, image_folder
from simlidar.formats.sequence import SequenceWriter
from simlidar.generate.config import ShardSpec
from simlidar.generate.digest import camera_digest


def camera_times(fps: float, exposure_s: float, span_s: float) -> np.ndarray:
    """Mid-exposure times (s) of a camera's frames over a sequence of ``span_s`` (its sweeps' span):
    frame k's exposure starts at k / fps, for every k with k / fps < span_s."""
    n = max(1, int(np.ceil(span_s * fps - 1e-9)))
    return np.arange(n) / fps + 0.5 * exposure_s


def image_seed(seed: int, shard_index: int, camera_index: int, frame: int) -> int:
    """The render seed of one image: from (config seed, shard, camera, frame) alone, never the worker."""
    return int(np.random.SeedSequence([int(seed), int(shard_index), 0xCA3E4A, int(camera_index), int(frame)]).generate_state(1)[0])


CAMERA_POSE_BATCH = 16  # camera frames whose people are posed in one call


def render_camera(spec: ShardSpec, ci: int, built, out_dir: Path, stem: str, writer: SequenceWriter, progress=None) -> dict:
    """Render camera ``ci`` of the shard over the sequence (docs/GENERATE.md, Cameras): frame k's
    exposure starts at k / fps; people (the surfaces the LiDAR casts) and the camera (from the
    LiDAR's pose) are posed at mid-exposure; the images go to ``cameras/<stem>/<name>/``
    (``write_frame``, atomic files) and the frames' times and poses to the sequence's
    ``cameras/<name>`` group. Returns the camera's manifest entry."""
    sensor, scene, people, sim = built
    setup = spec.cameras[ci]
    cam = setup.camera
    n_frames = spec.n_frames
    times = camera_times(cam.fps, cam.exposure_s, n_frames / sensor.rate_hz)
    sweeps = np.arange(n_frames) / sensor.rate_hz  # frames/time_s
    lidar_frame = np.clip(np.searchsorted(sweeps, times, side="right") - 1, 0, n_frames - 1)
    platform = sim.platform
    poses = (np.broadcast_to(sim.world_from_sensor, (len(times), 4, 4)) if platform is None
             else platform.world_from_sensor(times))
    cams = np.stack([world_from_camera(cam, W) for W in poses])
    wearer = spec.wearer  # the person carrying the sensor is not seen by its rig (as by the LiDAR)
    seen = [(k, people[k].instance()) for k in range(len(people)) if k != wearer]

    renderer = CameraRenderer(cam, scene.meshes)
    rel = image_folder(stem, cam.name)
    folder = out_dir / rel
    for first in range(0, len(times), CAMERA_POSE_BATCH):
        ts = times[first:first + CAMERA_POSE_BATCH]
        posed = [(inst.pose_fn(ts), inst.joints_fn(ts)) for _, inst in seen]
        for j, t in enumerate(ts):
            k = first + j
            persons = [PosedPerson(v[j], inst.faces, jo[j], instance_id=pk, vertex_parts=inst.vertex_parts,
                                   albedo=float(inst.reflectivity), face_albedo=inst.face_reflectivity)
                       for (pk, inst), (v, jo) in zip(seen, posed)]
            frame = renderer.render(cams[k], persons, spp=setup.spp, seed=image_seed(spec.seed, spec.index, ci, k))
            write_frame(folder, k, frame, time_s=float(t))
            if progress:
                progress(1)
    writer.write_camera(cam.name, times, lidar_frame, cams, {
        "camera": cam.record(), "folder": f"../{rel}", "files": FILES, "spp": setup.spp,
        "exposure_start": "time_s is the middle of frame k's exposure, which starts at k / fps (s since the sequence start)"})
    return {"name": cam.name, "folder": rel, "frames": len(times), "files": len(times) * len(FILES),
            "sha256": camera_digest(folder, len(times))}
