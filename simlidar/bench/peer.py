"""The peer a user would write in an afternoon (docs/GENERATE.md, the benchmarks): LiDARCap-ready frames from
well-known libraries, to measure ours against in the same run.

Per frame: smplx's ``lbs()`` poses the same body (our open body's arrays, the simulated person's
betas and motion), an Open3D ``RaycastingScene`` is built from the posed body plus a ground plane, only the real beam
table's rays inside the person's angular window are cast (``simlidar.sensor.sweep_rays`` over
those columns), range noise is added, each point gets the SMPL part of its triangle's first
vertex, and the person's points are fixed to 512 (``fix_points_num``). No rolling shutter (one
pose per frame), no static scene but the ground, no intensity or ray drop: less work than ours.
Needs the ``bench`` extra (``pip install -e ".[bench]"``: open3d, smplx; Open3D's wheel needs the
system's ``libusb-1.0-0``).
"""

from __future__ import annotations


import numpy as np
import torch

from simlidar.formats.lidarcap import fix_points_num
from simlidar.sensor import sweep_rays


class PeerScript:
    """LiDARCap-ready frames the peer's way for one person (``simlidar.simulate.people.Person``)
    seen by ``sensor`` from the world pose ``world_from_sensor`` (4x4)."""

    def __init__(self, person, sensor, world_from_sensor: np.ndarray, body_arrays, ground_z: float = 0.0, seed: int = 0):
        self.person, self.sensor = person, sensor
        self.sensor_from_world = np.linalg.inv(world_from_sensor)
        a = body_arrays
        nv = a.num_vertices
        t = lambda x: torch.as_tensor(np.ascontiguousarray(x), dtype=torch.float32)  # noqa: E731
        self.v_template, self.shapedirs, self.j_regressor, self.weights = t(a.v_template), t(a.shapedirs), t(a.j_regressor), t(a.weights)
        self.posedirs = t(a.posedirs.reshape(nv * 3, -1).T) if a.posedirs is not None else torch.zeros(207, nv * 3)
        self.parents = torch.as_tensor(a.parents, dtype=torch.long)
        self.betas = t(person.betas[None, : a.num_betas])
        self.faces = np.ascontiguousarray(a.faces, dtype=np.uint32)
        self.vertex_parts = a.weights.argmax(1).astype(np.int8)
        self.ground = _ground_plane(ground_z)
        self.rng = np.random.default_rng(seed)

        first = sweep_rays(sensor).directions[:: sensor.num_beams]  # laser 0 of every column, once
        self.column_azimuth = np.arctan2(first[:, 1], first[:, 0])

    def frame(self, t_s: float) -> tuple[np.ndarray, np.ndarray, int]:
        """(512 x 3 person cloud in the sensor frame, its part labels, returns on the person)."""
        # lazy: open3d is optional (the bench extra)
        import open3d as o3d
        # lazy: smplx is optional (the bench extra)
        from smplx.lbs import lbs

        pose, trans = self.person.state_at(np.array([t_s]))
        with torch.no_grad():
            verts, _ = lbs(self.betas, torch.as_tensor(pose, dtype=torch.float32), self.v_template, self.shapedirs,
                           self.posedirs, self.j_regressor, self.parents, self.weights)  # fmt: skip
        # smplx's lbs rotates about the origin-free root joint like SMPL: v = R (v - J0) + J0; add trans
        world = verts[0].numpy().astype(np.float64) + trans[0]
        S = self.sensor_from_world
        local = world @ S[:3, :3].T + S[:3, 3]
        columns = _window_columns(self.sensor, self.column_azimuth, local)
        rays = sweep_rays(self.sensor, columns)
        scene = o3d.t.geometry.RaycastingScene()
        body_id = scene.add_triangles(o3d.core.Tensor(local.astype(np.float32)), o3d.core.Tensor(self.faces))
        gv = self.ground @ S[:3, :3].T + S[:3, 3]
        scene.add_triangles(o3d.core.Tensor(gv.astype(np.float32)), o3d.core.Tensor(np.array([[0, 1, 2], [0, 2, 3]], np.uint32)))
        rays_t = np.concatenate([rays.origins, rays.directions], axis=1).astype(np.float32)
        ans = scene.cast_rays(o3d.core.Tensor(rays_t))
        dist = ans["t_hit"].numpy()
        on_body = (ans["geometry_ids"].numpy() == body_id) & np.isfinite(dist) & (dist <= self.sensor.return_model.max_range_m)
        d = dist[on_body].astype(np.float64)
        sigma = self.sensor.return_model.noise_sigma_a_m + self.sensor.return_model.noise_sigma_b * d
        d = d + self.rng.normal(0.0, 1.0, d.shape) * sigma
        pts = rays.origins[on_body] + d[:, None] * rays.directions[on_body]
        parts = self.vertex_parts[self.faces[ans["primitive_ids"].numpy()[on_body], 0]]
        if len(pts) == 0:
            return np.zeros((512, 3)), np.zeros(512, np.int8), 0
        return fix_points_num(pts, self.rng), parts, len(pts)


def _ground_plane(z: float, half: float = 200.0) -> np.ndarray:
    return np.array([[-half, -half, z], [half, -half, z], [half, half, z], [-half, half, z]], dtype=np.float64)


def _window_columns(sensor, column_azimuth: np.ndarray, local: np.ndarray, margin_deg: float = 1.0) -> np.ndarray:
    """Columns whose azimuth (laser 0; the other lasers' offsets as margin) can see the body's span."""
    az = np.arctan2(local[:, 1], local[:, 0])
    centre = np.angle(np.mean(np.exp(1j * az)))
    half = np.max(np.abs(np.angle(np.exp(1j * (az - centre))))) + np.radians(margin_deg) + 2 * np.abs(sensor.azimuth_offset_rad).max()
    return np.flatnonzero(np.abs(np.angle(np.exp(1j * (column_azimuth - centre)))) <= half)
