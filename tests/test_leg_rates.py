"""Analytic leg rates and Jacobian against finite differences of independent IK."""

import numpy as np
from conftest import direct_leg_lengths

from stewart.kinematics import jacobian, leg_rates


def _direct_lengths(platform, poses):
    return np.stack([direct_leg_lengths(platform, q) for q in poses])


def test_leg_rates_match_finite_differences_along_a_parabola(platform, workspace_poses, rng):
    # along q(t) = q0 + q' t + q'' t²/2, the leg length L(t) has L'(0) and L''(0) equal to the analytic rates
    n, h = 60, 1e-3
    q0, qd, qdd = workspace_poses(n), rng.normal(0.0, 0.5, (n, 6)), rng.normal(0.0, 0.5, (n, 6))
    at = {k: _direct_lengths(platform, q0 + qd * k * h + 0.5 * qdd * (k * h) ** 2) for k in (-2, -1, 0, 1, 2)}
    # fourth-order central differences
    rate_fd = (-at[2] + 8 * at[1] - 8 * at[-1] + at[-2]) / (12 * h)
    accel_fd = (-at[2] + 16 * at[1] - 30 * at[0] + 16 * at[-1] - at[-2]) / (12 * h * h)

    lengths, rates, accels = leg_rates(platform, q0, qd, qdd)

    np.testing.assert_allclose(lengths, at[0], rtol=1e-14)
    for analytic, numeric in ((rates, rate_fd), (accels, accel_fd)):
        scale = np.abs(numeric).max(axis=1, keepdims=True)
        assert (np.abs(analytic - numeric) / scale).max() <= 1e-6


def test_leg_rates_vanish_at_rest(platform, workspace_poses):
    poses = workspace_poses(10)
    _, rates, accels = leg_rates(platform, poses, np.zeros(6), np.zeros(6))
    np.testing.assert_array_equal(rates, 0.0)
    np.testing.assert_array_equal(accels, 0.0)


def test_yaw_about_home_lengthens_and_shortens_alternate_legs_equally(platform):
    # the legs lean alternately ±30° in azimuth, so a yaw rate stretches one of each pair as it shortens the other
    _, rates, _ = leg_rates(platform, platform.home_pose, np.array([0, 0, 0, 0, 0, 0.4]), np.zeros(6))
    np.testing.assert_allclose(rates, rates[0] * np.array([1, -1, 1, -1, 1, -1]), rtol=1e-12)
    assert abs(rates[0]) > 0.01


def test_jacobian_matches_finite_differences(platform, workspace_poses):
    poses, h = workspace_poses(40), 1e-4
    numeric = np.empty((40, 6, 6))
    for dof in range(6):
        step = np.zeros(6)
        step[dof] = h
        f = {k: _direct_lengths(platform, poses + k * step) for k in (-2, -1, 1, 2)}
        numeric[:, :, dof] = (-f[2] + 8 * f[1] - 8 * f[-1] + f[-2]) / (12 * h)
    np.testing.assert_allclose(jacobian(platform, poses), numeric, rtol=0, atol=1e-10)


def test_jacobian_is_the_map_from_pose_rate_to_leg_rate(platform, workspace_poses, rng):
    poses, qd = workspace_poses(30), rng.normal(size=(30, 6))
    _, rates, _ = leg_rates(platform, poses, qd, np.zeros(6))
    np.testing.assert_allclose(np.einsum("nij,nj->ni", jacobian(platform, poses), qd), rates, rtol=1e-12, atol=1e-14)


def test_leg_rates_broadcast_a_single_rate_over_a_batch(platform, workspace_poses):
    poses = workspace_poses(5).reshape(5, 1, 6)
    lengths, rates, accels = leg_rates(platform, poses, np.ones(6) * 0.1, np.zeros((1, 3, 6)))
    assert lengths.shape == rates.shape == accels.shape == (5, 3, 6)
