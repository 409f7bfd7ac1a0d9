"""SMPL-format bodies: one batched LBS, safe SMPL file loading, and the open default body.

    from simlidar.body import load_body
    body = load_body("open")                 # torch.nn.Module
    out = body(pose_72, betas_10, trans_3)   # out.vertices (B, V, 3), out.joints (B, 24, 3)

Model frame: y-up, facing +z, body's left at +x, metres, T-pose rest (docs/CONVENTIONS.md).
"""

from simlidar.body.loader import load_body, read_body_arrays
from simlidar.body.model import BodyModel
from simlidar.body.output import BodyOutput
from simlidar.body.skeleton import SMPL_JOINT_NAMES, SMPL_PARENTS

__all__ = ["BodyModel", "BodyOutput", "SMPL_JOINT_NAMES", "SMPL_PARENTS", "load_body", "read_body_arrays"]
