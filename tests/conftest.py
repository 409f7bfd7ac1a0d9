"""Fixtures shared by several test files."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from simlidar.body import load_body


@pytest.fixture(scope="session")
def body_zup():
    """The open body, arms lowered, z-up, feet on z = 0, centred on the origin: (V,3), (F,3)."""
    body = load_body("open", dtype=torch.float64)
    pose = torch.zeros(1, 72, dtype=torch.float64)
    pose[0, 16 * 3 + 2], pose[0, 17 * 3 + 2] = -1.1, 1.1
    with torch.no_grad():
        v = body(pose).vertices[0].numpy()
    v = v @ np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]]).T  # y-up -> z-up
    v -= [v[:, 0].mean(), v[:, 1].mean(), v[:, 2].min()]
    return v, body.faces_np
