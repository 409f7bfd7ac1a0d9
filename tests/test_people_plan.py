"""The people planner gives the any-ray caster only the rays that can reach a person
(``plan.reaching_rays``): every ray of the person's window (every laser of every column) cast at
the posed body by the exact any-ray caster hits it only if it is among the planned rays — for
sensors with wide azimuth offsets (HDL-64E), beam origins off the axis (OS1-64), on a moving car,
near and far, across the sweep's seam — while, away from the sensor, far fewer rays than the
window's are planned. A fixed rotating grid keeps every ray of the window (the angular caster
finds each triangle's rays itself)."""

from __future__ import annotations

import numpy as np
import pytest

from simlidar.raycast import PosedMesh, RaySets
from simlidar.raycast.clustered import ClusteredPosedCaster


def _shard(preset: str, distance: float, azimuth_deg: float, speed_mps: float | None):
    from simlidar.generate.config import load_generation_config
    from simlidar.generate.shard import ShardFrames

    sensor = {"preset": preset, "columns": 1024}
    if speed_mps is not None:
        sensor["platform"] = {"type": "linear", "speed_mps": speed_mps}
    cfg = load_generation_config({
        "duration_s": 0.2, "seed": 3, "scenes": ["street"], "motions": ["walking"], "bodies": {"population": "mean"},
        "sensors": [sensor], "placements": [{"type": "standing", "distance": distance, "azimuth_deg": azimuth_deg}],
        "simulation": {"block_columns": 8}, "export": {"lidarcap": False}})
    return ShardFrames(cfg.shards[0])


@pytest.mark.parametrize("preset, distance, azimuth_deg, speed_mps, share", [
    ("hdl-64e", 14.0, 8.0, 10.0, 0.5),
    ("hdl-64e", 3.0, 30.0, 10.0, 1.0),   # beside the car: the person fills most lasers' view
    ("hdl-64e", 9.0, 179.0, 10.0, 0.5),  # behind the car, across the sweep's seam
    ("os1-64", 6.0, -40.0, 1.5, 0.8),    # beam origins 15 mm off the axis, on a slow robot
])
def test_every_ray_that_hits_the_person_is_planned(preset, distance, azimuth_deg, speed_mps, share):
    src = _shard(preset, distance, azimuth_deg, speed_mps)
    planned = src.plan(src.batches[0])
    L = src.sensor.num_beams
    checked = 0
    for scan, plans in zip(planned.scans, planned.plans):
        plan, body = plans[0], src.instances[0]
        assert plan is not None
        # the window's every ray, each block's with the block's pose, cast at the body
        blocks = np.unique(plan.cols // 8)
        sets = [(np.sort(plan.cols[plan.cols // 8 == b])[:, None] * L + np.arange(L)).ravel() for b in blocks]
        assert len(sets) == len(plan.block_rays)  # block i of the plan is blocks[i] (ascending)
        every = RaySets(np.concatenate(sets), np.concatenate([[0], np.cumsum([len(x) for x in sets])]))
        mesh = PosedMesh(body.faces, plan.key_verts, every, plan.key_b, plan.alpha_b)
        hits = ClusteredPosedCaster().cast_posed(mesh, scan.origins_w, scan.dirs_w)
        assert len(hits) > 0
        assert set(hits.ray.tolist()) <= set(plan.block_rays.rays.tolist())
        assert len(plan.block_rays.rays) <= share * len(every.rays)
        checked += 1
    assert checked == len(planned.frames)


def test_a_fixed_rotating_grid_keeps_every_ray_of_the_window():
    src = _shard("hdl-64e", 14.0, 8.0, None)
    plan = src.plan(src.batches[0]).plans[0][0]
    L = src.sensor.num_beams
    assert sorted(plan.block_rays.rays.tolist()) == sorted((plan.cols[:, None] * L + np.arange(L)).ravel().tolist())
