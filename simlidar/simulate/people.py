"""People in the simulation: a body model driven by a motion placed in the world.

The world is z-up, metres. SMPL parameters are converted between frames as docs/CONVENTIONS.md says:
for a rigid map x' = R x + p, the new root is R R_root and the new translation is
R (J0 + t) + p - J0, where J0 is the rest pelvis joint of the person's betas.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from simlidar.body import BodyModel, load_body
from simlidar.body.clothing import ClothedBody
from simlidar.body.lbs import forward_kinematics
from simlidar.body.rotations import axis_angle_to_matrix, matrix_to_axis_angle
from simlidar.motion import list_actions, load_motion, make_action, place_motion
from simlidar.simulate.bodies import BodyInstance, face_rings


_RINGS: dict[int, np.ndarray] = {}  # mesh topology hash -> face rings


def _face_ring(faces: np.ndarray, n_vertices: int) -> np.ndarray:
    """Per-triangle vertex rings of a mesh, computed once per topology."""
    key = hash((n_vertices, faces.tobytes()))
    if key not in _RINGS:
        _RINGS[key] = face_rings(faces, n_vertices)
    return _RINGS[key]


@dataclass
class Person:
    """One person: ``motion`` (a placed ``simlidar.motion.Motion``, z-up world) on ``body`` with
    shape ``betas`` (num_betas,), ``reflectivity`` in [0, 1] (of the whole surface, or of the bare
    skin when clothed) and optional ``clothing`` (``simlidar.body.clothing.dress`` for this body
    and betas): the sensor then sees the clothed surface; the ground truth stays the body's."""

    body: BodyModel
    motion: object
    betas: np.ndarray
    reflectivity: float = 0.5
    clothing: ClothedBody | None = None

    def __post_init__(self) -> None:
        self.betas = np.asarray(self.betas, dtype=np.float64)
        self._vertex_parts = self.body.vertex_parts.cpu().numpy().astype(np.int8)
        c = self.clothing
        self._faces = self.body.faces_np if c is None else c.faces
        self._face_ring = _face_ring(self._faces, self.body.num_vertices if c is None else len(c.rest_vertices))
        with torch.no_grad():
            rest = self.body(np.zeros((1, 72)), self.betas[None])
            self._j0 = self.body.rest_joints(self.betas[None])[0, 0].double().numpy()
        v, j = rest.vertices[0].double().numpy(), rest.joints[0].double().numpy()
        if c is not None:  # what is cast: the clothed surface, its proxy vertices labelled by their body vertex
            v = c.rest_vertices
            self._vertex_parts = self._vertex_parts[c.vertex_body]
            self._pose_surface = self.body.surface_skinner(c.rest_vertices, c.weights)
        # the farthest any vertex lies from its nearest joint, at rest (+10 % for skinning stretch)
        self._reach = 1.1 * float(np.sqrt(((v[:, None] - j[None]) ** 2).sum(-1)).min(1).max())

    @property
    def pelvis_rest(self) -> np.ndarray:
        """J0 (3,): the rest pelvis joint for this person's betas, model frame, metres."""
        return self._j0

    def state_at(self, times_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """SMPL pose (N,72) and translation (N,3), world frame, at absolute times (s)."""
        return self.motion.at_times(np.asarray(times_s, dtype=np.float64))

    def posed(self, times_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World vertices (N,V,3) and joints (N,24,3), float64 metres, at times (s)."""
        pose, trans = self.motion.at_times(np.asarray(times_s, dtype=np.float64), rotmats=True)
        n = len(pose)
        with torch.no_grad():
            out = self.body(pose, np.repeat(self.betas[None], n, axis=0), trans)
        return out.vertices.numpy().astype(np.float64), out.joints.numpy().astype(np.float64)

    def surface(self, times_s: np.ndarray) -> np.ndarray:
        """World vertices (N,V',3), float64 metres, at times (s) of what the sensor sees: the
        clothed surface (``clothing``, skinned by the body's LBS), else the body (``posed``)."""
        if self.clothing is None:
            return self.posed(times_s)[0]
        pose, trans = self.motion.at_times(np.asarray(times_s, dtype=np.float64), rotmats=True)
        with torch.no_grad():
            v = self._pose_surface(pose, np.repeat(self.betas[None], len(pose), axis=0), trans)
        return v.double().numpy()

    def joints(self, times_s: np.ndarray) -> np.ndarray:
        """World joints (N,24,3), float64 metres, at times (s): forward kinematics only."""
        pose, trans = self.motion.at_times(np.asarray(times_s, dtype=np.float64), rotmats=True)
        with torch.no_grad():
            j = self.body.posed_joints(pose, np.repeat(self.betas[None], len(pose), axis=0), trans)
        return j.double().numpy()

    def joint_frames(self, times_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World rotations (N,24,3,3) and positions (N,24,3) of every joint at times (s), float64:
        forward kinematics of the motion (a joint's rotation maps its rest axes, the body's, into the world)."""
        pose, trans = self.motion.at_times(np.asarray(times_s, dtype=np.float64), rotmats=True)
        n = len(pose)
        with torch.no_grad():
            rest = self.body.rest_joints(self.betas[None]).double().expand(n, -1, -1)
            posed, transforms = forward_kinematics(torch.as_tensor(pose, dtype=torch.float64), rest, self.body.parents_list)
        return transforms[..., :3].numpy(), posed.numpy() + np.asarray(trans, dtype=np.float64)[:, None]

    def instance(self) -> BodyInstance:
        c = self.clothing
        return BodyInstance(pose_fn=self.surface, root_fn=lambda t: self.state_at(t)[1],
                            faces=self._faces, vertex_parts=self._vertex_parts,
                            reflectivity=self.reflectivity, face_ring=self._face_ring,
                            joints_fn=self.joints, reach_m=self._reach,
                            face_reflectivity=None if c is None else c.face_reflectivity(self.reflectivity),
                            vertex_body=None if c is None else c.vertex_body)


def smpl_to_frame(pose: np.ndarray, trans: np.ndarray, j0: np.ndarray, T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Move SMPL (pose (N,72), trans (N,3)) by the rigid transform ``T`` (4,4): returns the pose
    with root R R_root and the translation R (J0 + t) + p - J0 (docs/CONVENTIONS.md)."""
    R, p = T[:3, :3], T[:3, 3]
    root = axis_angle_to_matrix(torch.as_tensor(pose[:, :3], dtype=torch.float64))
    new_root = torch.as_tensor(R, dtype=torch.float64) @ root
    out = np.array(pose, dtype=np.float64, copy=True)
    out[:, :3] = matrix_to_axis_angle(new_root).numpy()
    new_trans = (j0 + trans) @ R.T + p - j0
    return out, new_trans


def standing_person(scene, distance_m: float, body_name: str = "open", azimuth_deg: float = 0.0) -> BodyInstance:
    """The open body standing still ``distance_m`` in front of the scene's sensor, facing it."""
    motion = make_action("standing", duration_s=2.0, fps=10.0)
    placed = place_motion(motion, {"type": "standing", "distance": float(distance_m), "azimuth_deg": azimuth_deg,
                                   "facing_deg": 0.0}, sensor_xy=scene.sensor_mount[:2], ground_z=scene.ground_z)
    body = load_body(body_name)
    return Person(body, placed, np.zeros(body.num_betas)).instance()


def placed_motion(person: dict, scene, duration_s: float):
    """The motion of one person of a shard spec (``simlidar.generate.config``), placed in ``scene``.

    ``person["motion"]`` is ``{"name": action, **params}`` (a library action, generated for the
    sequence's duration with the person's seed) or ``{"file": path}`` / ``{"name": path}``.
    """
    m = dict(person["motion"])
    name = m.pop("name", None)
    path = m.pop("file", None)
    if path is None and name in list_actions():
        params = {k: m[k] for k in ("speed", "amplitude", "variation") if k in m}
        motion = make_action(name, duration_s=duration_s + 1.0, fps=float(m.get("fps", 30.0)),
                             seed=int(person["motion_seed"]), **params)
    else:
        motion = load_motion(path or name)
    rng = np.random.default_rng(int(person["motion_seed"]))
    return place_motion(motion, person["placement"], sensor_xy=tuple(scene.sensor_mount[:2]),
                        ground_z=scene.ground_z, rng=rng)
