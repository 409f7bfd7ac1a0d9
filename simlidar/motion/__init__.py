"""Motions: AMASS / BVH / native files, the procedural action library, and paths in the world.

    from simlidar.motion import Motion, load_motion, list_actions, make_action, place_motion
    walk = make_action("walking", duration_s=10, fps=30, speed=1.0)
    m = place_motion(walk, {"type": "line", "from": 28, "to": 12, "azimuth_deg": 0})
    poses, trans = m.at_times(sweep_column_times_s)   # (N, 72), (N, 3), z-up world

World frame z-up, metres, seconds; the root rotation carries the y-up SMPL body into the world.
"""

from simlidar.motion.amass import save_amass
from simlidar.motion.bvh_export import save_bvh
from simlidar.motion.library import list_actions, make_action
from simlidar.motion.load import load_motion
from simlidar.motion.motion import Motion
from simlidar.motion.paths import place_motion

__all__ = ["Motion", "list_actions", "load_motion", "make_action", "place_motion", "save_amass", "save_bvh"]
