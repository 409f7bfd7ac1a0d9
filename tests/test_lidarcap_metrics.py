"""LiDARCap metrics against hand-computed cases."""

import numpy as np
from scipy.spatial.transform import Rotation

from lidarcap import metrics


def _joints(n=5, seed=0):
    return np.random.default_rng(seed).normal(0, 0.4, (n, 24, 3))


def test_translated_copy_has_zero_mpjpe():
    gt = _joints()
    pred = gt + np.array([3.0, -1.0, 0.5])
    assert np.allclose(metrics.mpjpe(pred, gt), 0.0, atol=1e-12)


def test_rotated_scaled_translated_copy_has_zero_pa_mpjpe_but_not_mpjpe():
    gt = _joints()
    r = Rotation.from_euler("xyz", [0.3, -1.2, 2.0]).as_matrix()
    pred = 1.7 * gt @ r.T + np.array([1.0, 2.0, 3.0])
    assert np.allclose(metrics.pa_mpjpe(pred, gt), 0.0, atol=1e-9)
    assert metrics.mpjpe(pred, gt).min() > 0.1


def test_one_joint_off_by_240_mm_gives_10_mm():
    gt = _joints(3)
    pred = gt.copy()
    pred[:, 7] += np.array([0.0, 0.24, 0.0])  # not the pelvis, so root alignment leaves it
    assert np.allclose(metrics.mpjpe(pred, gt) * 1000, 10.0)


def test_pck_thresholds_are_0154_and_0256_m():
    assert abs(0.3 * metrics.TORSO_LENGTH_M - 0.15381201) < 1e-8
    assert abs(0.5 * metrics.TORSO_LENGTH_M - 0.25635335) < 1e-8
    gt = np.zeros((1, 24, 3))
    pred = np.zeros((1, 24, 3))
    # joint errors just under/over each threshold (joints 1..4), the other 19 exact
    for j, d in zip([1, 2, 3, 4], [0.1538, 0.1539, 0.2563, 0.2564]):
        pred[0, j, 0] = d
    assert np.isclose(metrics.pck(pred, gt, 0.3), 21 / 24)  # 20 exact + 0.1538 in
    assert np.isclose(metrics.pck(pred, gt, 0.5), 23 / 24)  # only 0.2564 out


def test_constant_velocity_gives_zero_accel_and_quadratic_the_hand_value():
    n = 10
    t = np.arange(n)[:, None, None]
    rest = _joints(1)
    gt = np.repeat(rest, n, axis=0)
    moving = gt + t * np.linspace(0.01, 0.05, 24)[None, :, None]  # per-joint constant velocity
    assert np.allclose(metrics.accel_error(moving, gt), 0.0, atol=1e-12)
    quad = gt.copy()
    quad[:, 5, 2] += 0.5 * 0.024 * t[:, 0, 0] ** 2  # second difference 0.024 m/frame^2 on one joint
    out = metrics.summarise(quad, gt, None, None, fps=10.0)
    assert np.isclose(out["accel_mm_per_frame2"], 24.0 / 24)  # 24 mm on 1 of 24 joints
    assert np.isclose(out["accel_m_per_s2"], 1.0 * 100 / 1000)


def test_accel_never_differences_across_a_sequence_boundary():
    gt = np.zeros((8, 24, 3))
    pred = np.zeros((8, 24, 3))
    pred[4:, 3] = 1.0  # a jump exactly at the start of the second sequence
    seq = np.array([0, 0, 0, 0, 1, 1, 1, 1])
    assert np.allclose(metrics.accel_error(pred, gt, seq), 0.0)
    assert len(metrics.accel_error(pred, gt, seq)) == 4  # two triplets per sequence
    assert metrics.accel_error(pred, gt).max() > 0  # without ids the jump is differenced


def test_pve_without_root_alignment():
    v = np.random.default_rng(1).normal(size=(2, 50, 3))
    assert np.allclose(metrics.pve(v + np.array([0.0, 0.0, 0.2]), v), 0.2)
