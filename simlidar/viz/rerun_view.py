"""Rerun recordings (``.rrd``) of sequences, LiDARCap files and predictions, for ``simlidar view``.

Entity tree (world frame z-up, metres; ``docs/TOOLS.md`` shows it too):

    /world                          view coordinates: right-handed, z up (static)
    /world/sensor                   Transform3D per frame: world_from_sensor (frames/world_from_sensor)
    /world/sensor/points            Points3D per frame, sensor-frame x, y, z, coloured by ``color`` (a
                                    moving platform: motion-compensated, each point posed at its firing
                                    time, in the sensor frame at the sweep's start)
    /world/sensor/axes              the sensor's axes (x forward red, y left green, z up blue)
    /world/sensor_trajectory        LineStrips3D of every frame's sensor position (static)
    /world/people/<k>/skeleton      LineStrips3D per frame: person k's 23 SMPL bones (SMPL_PARENTS), world frame
    /world/people/<k>/joints        Points3D per frame: the 24 SMPL joints (people/joints_world)
    /world/people/<k>/mesh          Mesh3D per frame (``mesh=True``): the posed body with the person's betas
    /world/cameras/<name>           a generated camera (``simlidar.camera.sequence``): Transform3D
                                    world_from_camera and Pinhole (K, RDF) per image; its ``image``
                                    (the RGB) and ``points`` (Points2D: the LiDAR frame's points
                                    projected through the lens, person points in their person's
                                    colour, others by depth) show in a 2D view of their own

Timelines: ``frame`` (sequence: frame index) and ``sim_time`` (duration: ``frames/time_s``, the
simulated clock). A LiDARCap file has no world: its ``/world`` is the sensor frame (identity
``/world/sensor``), its skeleton is ``full_joints + trans`` (sensor frame) and ``frame`` is the
file's row. Nothing here needs a running viewer: the recording streams into the file.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np
import torch
from PIL import Image

from simlidar.atomic import atomic_path
from simlidar.body import SMPL_PARENTS, load_body, read_body_arrays
from simlidar.camera import in_image, invert_rigid, project
from simlidar.camera.io import depth_colors
from simlidar.camera.sequence import camera_frames
from simlidar.errors import fail
from simlidar.formats import points_in_world
from simlidar.formats.locate import file_kind
from simlidar.formats.sequence import SequenceFile
from simlidar.limits import parse_yaml
from simlidar.viz.colors import BACKGROUND_RGB, COLOR_MODES, person_color, point_colors

APP_ID = "simlidar"
BONES = np.array([(p, c) for c, p in enumerate(SMPL_PARENTS) if p >= 0], np.int64)  # (23, 2) parent, child
PRED_RGB = (255, 120, 20)


@dataclass
class ViewOptions:
    """What a recording shows: point colour mode, posed meshes, point radius (m), frame stride."""

    color: str = "instance"
    mesh: bool = False
    point_radius_m: float = 0.02
    stride: int = 1


def _rr():
    try:
        # lazy: rerun-sdk loads only for simlidar view
        import rerun as rr
    except ImportError as e:  # an install without rerun-sdk
        raise fail("simlidar view", None, f"the rerun-sdk package (pip install 'rerun-sdk>=0.41,<0.42'): {e}") from None
    return rr


def bone_strips(joints: np.ndarray) -> np.ndarray:
    """(23, 2, 3) line segments parent -> child of a (24, 3) SMPL skeleton."""
    return np.asarray(joints, np.float32)[BONES]


def default_blueprint(target: np.ndarray, sensor: np.ndarray, cameras: tuple[str, ...] = ()):
    """One 3D view of ``/world`` whose camera starts 8 m from ``target`` (world, m) on the sensor's
    side, 3 m higher, looking at it (z up); beside it a 2D view per camera name in ``cameras``."""
    # lazy: rerun-sdk loads only for simlidar view
    import rerun.blueprint as rrb

    target, sensor = np.asarray(target, np.float64), np.asarray(sensor, np.float64)
    away = sensor[:2] - target[:2]
    away = away / np.linalg.norm(away) if np.linalg.norm(away) > 1e-6 else np.array([-1.0, 0.0])
    eye = target + np.array([8.0 * away[0], 8.0 * away[1], 3.0])
    view = rrb.Spatial3DView(origin="/world", name="scene",
                             eye_controls=rrb.EyeControls3D(position=eye, look_target=target, eye_up=(0.0, 0.0, 1.0)))  # fmt: skip
    if cameras:
        view = rrb.Horizontal(view, rrb.Vertical(*[rrb.Spatial2DView(origin=f"/world/cameras/{c}", name=c) for c in cameras]))
    return rrb.Blueprint(view, collapse_panels=False)


def _log_camera_frames(rec, cam, frame_world, pts_of, opts: ViewOptions) -> None:
    """Log every image of camera stream ``cam`` (``simlidar.camera.sequence.CameraStream``) at its
    mid-exposure time, with the points of its LiDAR frame (``frame_world(f)``: (N,3) world points,
    ``pts_of(f)``: the frame's point fields) projected into it."""
    rr = _rr()
    entity, c = f"world/cameras/{cam.name}", cam.camera
    for k in range(0, len(cam), max(opts.stride, 1)):
        f = int(cam.lidar_frame[k])
        _set_frame(rec, f, float(cam.time_s[k]))
        T = cam.world_from_camera[k]
        rec.log(entity, rr.Transform3D(translation=T[:3, 3], mat3x3=T[:3, :3]))
        rec.log(entity, rr.Pinhole(image_from_camera=c.K, resolution=[c.width, c.height], camera_xyz=rr.ViewCoordinates.RDF))
        with Image.open(cam.images["rgb"][k]) as im:
            rec.log(f"{entity}/image", rr.Image(np.asarray(im.convert("RGB"))))
        xyz = frame_world(f)
        C = invert_rigid(T)
        p_cam = xyz @ C[:3, :3].T + C[:3, 3]
        uv, front = project(c, p_cam)
        keep = front & in_image(c, uv)
        if not keep.any():
            rec.log(f"{entity}/points", rr.Clear(recursive=False))
            continue
        inst = np.asarray(pts_of(f)["instance"])[keep]
        rgb = depth_colors(p_cam[keep, 2], near=0.0, far=float(np.percentile(p_cam[keep, 2], 95)) + 1e-6)
        for k_id in np.unique(inst[inst > 0]):
            rgb[inst == k_id] = person_color(int(k_id))
        rec.log(f"{entity}/points", rr.Points2D(uv[keep].astype(np.float32), colors=rgb, radii=[1.5]))


def new_recording(out: str | Path, recording_id: str, blueprint=None):
    """A RecordingStream writing into ``out`` (.rrd) with the world's z-up view coordinates (and
    ``blueprint`` as the default layout)."""
    rr = _rr()
    rec = rr.RecordingStream(APP_ID, recording_id=recording_id)
    rec.save(str(out), default_blueprint=blueprint)
    rec.send_recording_name(recording_id)
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    rec.log("world/sensor/axes", rr.TransformAxes3D(1.0), static=True)
    return rec


def log_skeleton(rec, entity: str, joints: np.ndarray, rgb: tuple[int, int, int], radius_m: float = 0.02) -> None:
    """Log a (24, 3) skeleton as ``entity``/skeleton (23 bones) and ``entity``/joints (24 points)."""
    rr = _rr()
    rec.log(f"{entity}/skeleton", rr.LineStrips3D(bone_strips(joints), colors=[rgb], radii=[radius_m]))
    rec.log(f"{entity}/joints", rr.Points3D(np.asarray(joints, np.float32), colors=[rgb], radii=[1.5 * radius_m]))


def _set_frame(rec, f: int, t: float) -> None:
    rec.set_time("frame", sequence=int(f))
    rec.set_time("sim_time", duration=float(t))


def _sensor_info(attrs: dict) -> tuple[int, float]:
    """(beams, sweep period s) from a sequence file's resolved sensor YAML (128, 0.1 if unreadable)."""
    try:
        s = parse_yaml(attrs.get("sensor", ""), "sensor") or {}
        return len(s["elevation_deg"]), 1.0 / float(s["rate_hz"])
    except (KeyError, TypeError, ValueError, ZeroDivisionError):  # a SimlidarError is a ValueError
        return 128, 0.1


def _posed_vertices(body, pose: np.ndarray, betas: np.ndarray, trans: np.ndarray) -> np.ndarray:
    """(F, V, 3) float32 vertices of one person over all frames (world frame)."""
    out = []
    with torch.no_grad():
        for i in range(0, len(pose), 64):  # batches of frames
            p, t = torch.as_tensor(pose[i : i + 64]), torch.as_tensor(trans[i : i + 64])
            b = torch.as_tensor(np.repeat(np.asarray(betas)[None], len(p), axis=0))
            out.append(body(p, b, t).vertices.cpu().numpy())
    return np.concatenate(out).astype(np.float32)


def _in_sweep_start_frame(seq_path: str | Path, f: int, world_from_sensor: np.ndarray) -> np.ndarray:
    """(N, 3) float32: frame ``f``'s points of a moving platform, each posed in the world at its own
    firing time (``simlidar.formats.points_in_world``), then expressed in the sensor frame at the
    sweep's start (``world_from_sensor``): the motion-compensated sweep."""
    R, t = world_from_sensor[:3, :3], world_from_sensor[:3, 3]
    return ((points_in_world(seq_path, f) - t) @ R).astype(np.float32)


def write_sequence_recording(seq_path: str | Path, out: str | Path, opts: ViewOptions = ViewOptions(),
                             prediction: dict[int, np.ndarray] | None = None) -> Path:
    """Write a simlidar sequence file (docs/FORMAT.md) as a Rerun recording ``out`` (.rrd).

    ``prediction`` (frame -> (24, 3) joints in the sensor frame, metres) adds a predicted
    skeleton ``/world/prediction``, carried into the world with the frame's sensor pose."""
    rr = _rr()
    if opts.color not in COLOR_MODES:
        raise fail("--color", opts.color, f"one of {', '.join(COLOR_MODES)}")
    out = Path(out)
    with SequenceFile(seq_path) as seq, atomic_path(out, suffix=".rrd") as tmp:
        attrs = seq.attrs
        beams, sweep_s = _sensor_info(attrs)
        poses = seq.f["frames/world_from_sensor"][()]
        times = seq.f["frames/time_s"][()]
        moving = "world_from_sensor_end" in seq.f["frames"]  # a moving platform (docs/FORMAT.md)
        joints = seq.people("joints_world")  # (F, K, 24, 3)
        n_frames, n_people = joints.shape[:2]
        meshes, faces = {}, None
        if opts.mesh and n_people:
            if "vertices" in seq.f["people"]:
                verts = seq.people("vertices")
                meshes = {k: verts[:, k] for k in range(n_people)}

                faces = read_body_arrays(attrs.get("body_model", "open")).faces.astype(np.uint32)
            else:
                body = load_body(attrs.get("body_model", "open"), device="cpu")
                betas, pose, trans = seq.people("betas"), seq.people("pose"), seq.people("trans")
                meshes = {k: _posed_vertices(body, pose[:, k], betas[k], trans[:, k]) for k in range(n_people)}
                faces = body.faces_np.astype(np.uint32)
        people_w = joints[:, :, 0].reshape(-1, 3)
        target = np.nanmean(people_w, 0) if n_people else poses[0, :3, :3] @ [15.0, 0.0, 0.0] + poses[0, :3, 3]

        cameras = camera_frames(seq_path)
        rec = new_recording(tmp, str(attrs.get("shard", Path(seq_path).stem)),
                            default_blueprint(target, poses[0, :3, 3], tuple(c.name for c in cameras)))
        rec.log("world/sensor_trajectory", rr.LineStrips3D([poses[:, :3, 3].astype(np.float32)], colors=[(230, 60, 60)],
                                                           radii=[0.03]), static=True)  # fmt: skip
        for k in range(n_people):
            if k in meshes:
                # static topology and colour; the vertex positions change per frame (a static
                # component would shadow every temporal value of the same component)
                rec.log(f"world/people/{k + 1}/mesh", rr.Mesh3D.from_fields(triangle_indices=faces,
                                                                            albedo_factor=(*person_color(k + 1), 110)), static=True)  # fmt: skip
        for f in range(0, n_frames, max(opts.stride, 1)):
            _set_frame(rec, f, times[f])
            rec.log("world/sensor", rr.Transform3D(translation=poses[f, :3, 3], mat3x3=poses[f, :3, :3]))
            pts = seq.frame(f)
            xyz = np.stack([pts["x"], pts["y"], pts["z"]], 1)
            if moving:  # each point at its own firing pose, shown in the sweep-start sensor frame
                xyz = _in_sweep_start_frame(seq_path, f, poses[f])
            radii = np.where(pts["instance"] > 0, 1.5 * opts.point_radius_m, opts.point_radius_m).astype(np.float32)
            rec.log("world/sensor/points", rr.Points3D(xyz, colors=point_colors(pts, opts.color, beams, sweep_s), radii=radii))
            for k in range(n_people):
                log_skeleton(rec, f"world/people/{k + 1}", joints[f, k], person_color(k + 1))
                if k in meshes:
                    rec.log(f"world/people/{k + 1}/mesh", rr.Mesh3D.from_fields(vertex_positions=meshes[k][f]))
            if prediction is not None and f in prediction:
                T = poses[f]
                log_skeleton(rec, "world/prediction", prediction[f] @ T[:3, :3].T + T[:3, 3], PRED_RGB)

        for cam in cameras:
            _log_camera_frames(rec, cam, lambda f: points_in_world(seq_path, f), lambda f: seq.frame(f, ["instance"]), opts)
        rec.flush()
        rec.disconnect()
    return out


def write_lidarcap_recording(path: str | Path, out: str | Path, opts: ViewOptions = ViewOptions(), prediction: dict | None = None) -> Path:
    """Write a LiDARCap-format file (docs/LIDARCAP.md) as a Rerun recording ``out``: the 512 stored
    points (grey where ``boundary_label`` says off the person, darker on padding rows) and the
    ground-truth skeleton ``full_joints + trans`` per row, sensor frame;
    ``prediction`` (frame -> (24, 3) joints, sensor frame) adds ``/world/prediction``."""
    rr = _rr()
    if opts.color != "instance":  # the file holds xyz only
        raise fail("--color", opts.color, "instance for a LiDARCap file (it holds x, y, z only)")
    out = Path(out)
    with h5py.File(path, "r") as f, atomic_path(out, suffix=".rrd") as tmp:
        n = f["pose"].shape[0]
        trans = f["trans"][()]
        gt = f["full_joints"][()] + trans[:, None, :] if "full_joints" in f else None
        padding = f["is_padding"][()].astype(bool) if "is_padding" in f else np.zeros(n, bool)
        boundary = f["boundary_label"] if "boundary_label" in f else None
        fps = float(f.attrs.get("fps", 10.0))
        first = gt[0, 0] if gt is not None else np.asarray(f["point_clouds"][0]).mean(0)
        rec = new_recording(tmp, Path(path).stem, default_blueprint(first, np.zeros(3)))
        rec.log("world/sensor", rr.Transform3D(translation=[0.0, 0.0, 0.0]), static=True)
        for i in range(0, n, max(opts.stride, 1)):
            _set_frame(rec, i, i / fps)
            pts = np.asarray(f["point_clouds"][i], np.float32)
            rgb = np.tile(np.asarray((120, 120, 120) if padding[i] else person_color(1), np.uint8), (len(pts), 1))
            if boundary is not None:  # a realistic crop: points off the person (boundary_label 0) grey
                rgb[boundary[i] <= 0.5] = BACKGROUND_RGB
            rec.log("world/sensor/points", rr.Points3D(pts, colors=rgb, radii=[1.5 * opts.point_radius_m]))
            if gt is not None:
                log_skeleton(rec, "world/people/1", gt[i], person_color(1))
            if prediction is not None and i in prediction:
                log_skeleton(rec, "world/prediction", prediction[i], PRED_RGB)
        rec.flush()
        rec.disconnect()
    return out


def write_prediction_recording(input_path: str | Path, out: str | Path, frames: np.ndarray, pred_joints: np.ndarray,
                               opts: ViewOptions = ViewOptions()) -> Path:
    """A recording of ``lidarcap predict``'s input (a sequence file or a LiDARCap file) with the
    predicted skeleton ``/world/prediction`` beside the ground truth ``/world/people/<k>``:
    ``pred_joints`` (N, 24, 3) sensor frame, metres, for input frames ``frames`` (N,)."""
    pred = {int(f): np.asarray(j, np.float64) for f, j in zip(frames, pred_joints)}
    if file_kind(input_path) == "lidarcap":
        return write_lidarcap_recording(input_path, out, opts, prediction=pred)
    return write_sequence_recording(input_path, out, opts, prediction=pred)


def write_real_prediction_recording(frames: list, out: str | Path, predictions: list[tuple[str, int, np.ndarray, np.ndarray]],
                                    opts: ViewOptions = ViewOptions()) -> Path:
    """A recording of real sweeps (``simlidar.realscan.RealFrame``, sensor frame) with predicted
    skeletons over them: ``predictions`` holds (frame id, track, box corners (8, 3), joints (24, 3))
    per predicted person-frame; each frame's points grey, its people's box edges and skeletons in
    the prediction's colour, one entity per track (``/world/prediction/<track>``)."""
    rr = _rr()
    out = Path(out)
    by_frame: dict[str, list] = {}
    for fid, track, corners, joints in predictions:
        by_frame.setdefault(fid, []).append((track, corners, joints))
    first = predictions[0][3][0] if predictions else np.zeros(3)
    edges = np.array([(0, 1), (1, 2), (2, 3), (3, 0), (4, 5), (5, 6), (6, 7), (7, 4), (0, 4), (1, 5), (2, 6), (3, 7)])
    with atomic_path(out, suffix=".rrd") as tmp:
        rec = new_recording(tmp, "real-scan-prediction", default_blueprint(first, np.zeros(3)))
        rec.log("world/sensor", rr.Transform3D(translation=[0.0, 0.0, 0.0]), static=True)
        tracks = sorted({p[1] for p in predictions})
        for i, frame in enumerate(frames[:: max(opts.stride, 1)]):
            _set_frame(rec, i, i / 10.0 if frame.stamp_ns is None else (frame.stamp_ns - (frames[0].stamp_ns or 0)) * 1e-9)
            rec.log("world/sensor/points", rr.Points3D(np.asarray(frame.points, np.float32), colors=[BACKGROUND_RGB],
                                                       radii=[opts.point_radius_m]))  # fmt: skip
            here = {t: (c, j) for t, c, j in by_frame.get(frame.frame_id, [])}
            for t in tracks:
                if t in here:
                    corners, joints = here[t]
                    rec.log(f"world/prediction/{t}/box", rr.LineStrips3D(np.asarray(corners, np.float32)[edges], colors=[PRED_RGB]))
                    log_skeleton(rec, f"world/prediction/{t}", joints, PRED_RGB)
                else:
                    rec.log(f"world/prediction/{t}", rr.Clear(recursive=True))
        rec.flush()
        rec.disconnect()
    return out
