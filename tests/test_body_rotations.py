"""The rotation-conversion module against scipy and LiDARCap's 6D convention."""

from __future__ import annotations

import numpy as np
import torch
from scipy.spatial.transform import Rotation

from simlidar.body.rotations import (
    axis_angle_to_matrix,
    matrix_to_axis_angle,
    matrix_to_rotation_6d,
    rotation_6d_to_matrix,
)


def test_axis_angle_matches_scipy_both_ways():
    rng = np.random.default_rng(0)
    aa = rng.normal(size=(500, 3)) * 1.2
    aa[:5] = [[0, 0, 0], [1e-9, 0, 0], [0, 3.14159, 0], [0, 0, -2.0], [1e-5, -1e-5, 2e-5]]
    m = axis_angle_to_matrix(torch.from_numpy(aa))
    np.testing.assert_allclose(m.numpy(), Rotation.from_rotvec(aa).as_matrix(), atol=1e-12)
    back = matrix_to_axis_angle(m).numpy()
    np.testing.assert_allclose(Rotation.from_rotvec(back).as_matrix(), m.numpy(), atol=1e-9)
    assert np.all(np.linalg.norm(back, axis=1) <= np.pi + 1e-9)


def test_6d_uses_lidarcap_view_convention():
    rng = np.random.default_rng(1)
    x = torch.from_numpy(rng.normal(size=(64, 6)))
    m = rotation_6d_to_matrix(x)
    # independent Gram-Schmidt on the columns of x.view(-1, 3, 2)
    a = x.view(-1, 3, 2).numpy()
    b1 = a[:, :, 0] / np.linalg.norm(a[:, :, 0], axis=1, keepdims=True)
    a2 = a[:, :, 1] - (b1 * a[:, :, 1]).sum(1, keepdims=True) * b1
    b2 = a2 / np.linalg.norm(a2, axis=1, keepdims=True)
    np.testing.assert_allclose(m[:, :, 0].numpy(), b1, atol=1e-12)
    np.testing.assert_allclose(m[:, :, 1].numpy(), b2, atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(m.numpy()), 1.0, atol=1e-12)
    np.testing.assert_allclose(rotation_6d_to_matrix(matrix_to_rotation_6d(m)).numpy(), m.numpy(), atol=1e-12)


def test_gradients_are_finite_at_zero_rotation():
    aa = torch.zeros(4, 3, dtype=torch.float64, requires_grad=True)
    assert torch.autograd.gradcheck(axis_angle_to_matrix, (aa,))
    aa2 = (torch.randn(4, 3, dtype=torch.float64) * 0.5).requires_grad_()
    assert torch.autograd.gradcheck(axis_angle_to_matrix, (aa2,))
    x = torch.randn(3, 6, dtype=torch.float64, requires_grad=True)
    assert torch.autograd.gradcheck(rotation_6d_to_matrix, (x,))
