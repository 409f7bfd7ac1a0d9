"""What a posed body model returns."""

from __future__ import annotations

from dataclasses import dataclass

import torch


@dataclass
class BodyOutput:
    """Posed bodies: vertices (B, V, 3) and joints (B, 24, 3), metres, model frame plus ``trans``.

    SMPL semantics: ``v = R_root (v_rest - J0) + J0 + trans`` for the root rotation.
    """

    vertices: torch.Tensor
    joints: torch.Tensor
