"""People cast over every sub-ray grid of a beam footprint, through the ordinary posed-mesh casters.

A footprint of N sub-rays (``simlidar.sensor.footprint``) is N ray grids of the same sweep, each a
``SceneScan`` (the centre's and ``SceneScan.subrays``). ``SubrayCaster`` casts a posed mesh
over all of them, one ``simlidar.raycast.posed_caster_for`` caster per grid (the angular caster
for a rotating pattern from a fixed pose), and numbers the hits of sub-ray s of grid ray r as
s * R + r (R rays per grid). With one grid it is that grid's caster, unchanged.
"""

from __future__ import annotations

import numpy as np

from simlidar.raycast import AngularPosedCaster, PosedHits, PosedMesh, PosedMeshCaster, posed_caster_for


class SubrayCaster:
    """One posed-mesh caster per sub-ray grid ``scans`` (``simlidar.simulate.scene_scan.SceneScan``,
    the centre first); ``prefer`` as for ``posed_caster_for`` (a caster object serves every grid, so
    it must take any rays: an angular caster inverts one sensor's grid only)."""

    def __init__(self, scans: list, prefer: str | PosedMeshCaster = "auto"):
        self.scans = scans
        self.casters = [posed_caster_for(s, prefer) for s in scans]
        for c, s in zip(self.casters[1:], scans[1:]):
            if isinstance(c, AngularPosedCaster) and c.grid is not s.grid:
                raise ValueError("an AngularPosedCaster inverts one grid; give a kind name ('auto', 'angular') for a beam footprint")
        self.rays_per_grid = len(scans[0].dirs_w)

    def cast_posed(self, mesh: PosedMesh, t_max: float = np.inf) -> PosedHits:
        """Nearest hit of each sub-ray of ``mesh.pose_rays`` (grid ray indices, the same on every
        grid) with its pose; ``ray`` numbers sub-ray s of grid ray r as s * R + r."""
        parts = [c.cast_posed(mesh, s.origins_w, s.dirs_w, t_max=t_max) for c, s in zip(self.casters, self.scans)]
        if len(parts) == 1:
            return parts[0]
        ray = np.concatenate([h.ray + s * self.rays_per_grid for s, h in enumerate(parts)])
        return PosedHits(ray=ray, pose=np.concatenate([h.pose for h in parts]), t=np.concatenate([h.t for h in parts]),
                         prim_id=np.concatenate([h.prim_id for h in parts]), uv=np.concatenate([h.uv for h in parts]),
                         normal=np.concatenate([h.normal for h in parts]))

    def rays(self, index: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World origins and unit directions (m,3) of the sub-rays ``index`` (s * R + r)."""
        if len(self.scans) == 1:
            return self.scans[0].origins_w[index], self.scans[0].dirs_w[index]
        grid, ray = np.divmod(np.asarray(index, dtype=np.int64), self.rays_per_grid)
        origins, dirs = np.empty((len(ray), 3)), np.empty((len(ray), 3))
        for s, scan in enumerate(self.scans):
            on = grid == s
            origins[on], dirs[on] = scan.origins_w[ray[on]], scan.dirs_w[ray[on]]
        return origins, dirs
