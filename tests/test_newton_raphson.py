"""Newton-Raphson forward kinematics and exact pose rates: round trips, tracking, failure modes."""

import numpy as np
import pytest

from stewart.kinematics import forward_kinematics, inverse_kinematics, jacobian, leg_rates, pose_rates


def test_round_trip_from_home_over_50k_workspace_poses(platform, workspace_poses):
    poses = workspace_poses(50_000)
    result = forward_kinematics(platform, inverse_kinematics(platform, poses), platform.home_pose, tol=1e-12)
    assert result.converged.all()
    assert np.abs(result.pose - poses).max() <= 1e-9
    assert result.residual.max() <= 1e-12
    assert result.pose.shape == (50_000, 6)
    assert result.iterations.shape == (50_000,)


def test_tracking_a_trajectory_takes_at_most_3_iterations_a_step(platform):
    # the paper's largest motion: 0.1 m and 15° at 0.075 Hz on every DOF, Δt = 0.02 s
    t = np.arange(1000)[:, None] * 0.02
    amplitude = np.array([0.1, 0.1, 0.1, *np.deg2rad([15.0] * 3)])
    truth = platform.home_pose + amplitude * np.sin(2 * np.pi * 0.075 * t + np.arange(6))
    lengths = inverse_kinematics(platform, truth)
    estimate, iterations = truth[0], []
    for target in lengths[1:]:
        result = forward_kinematics(platform, target, estimate)  # the paper's tol 1e-6, previous pose
        assert result.converged
        estimate = result.pose
        iterations.append(int(result.iterations))
    assert max(iterations) <= 3
    assert np.abs(estimate - truth[-1]).max() <= 1e-5


def test_iterations_count_newton_steps(platform):
    exact = forward_kinematics(platform, inverse_kinematics(platform, platform.home_pose), platform.home_pose)
    assert exact.iterations == 0
    assert exact.converged
    capped = forward_kinematics(
        platform, inverse_kinematics(platform, platform.home_pose + 0.05), platform.home_pose, tol=1e-14, max_iter=1
    )
    assert capped.iterations == 1
    assert not capped.converged


def test_equal_long_legs_are_reached_by_lifting_the_platform(platform):
    result = forward_kinematics(platform, np.full(6, 5.0), platform.home_pose, tol=1e-10)
    assert result.converged
    horizontal_gap_sq = inverse_kinematics(platform, platform.home_pose)[0] ** 2 - 2.0**2
    np.testing.assert_allclose(result.pose, [0, 0, np.sqrt(25 - horizontal_gap_sq), 0, 0, 0], atol=1e-9)


@pytest.mark.parametrize("legs", [0.01, -2.0])
def test_unreachable_lengths_are_reported_not_converged(platform, legs):
    result = forward_kinematics(platform, np.full(6, legs), platform.home_pose)
    assert not result.converged
    assert result.residual > 1e-6
    assert np.isfinite(result.pose).all()
    assert result.residual == pytest.approx(np.abs(inverse_kinematics(platform, result.pose) - legs).max())


def test_a_singular_start_fails_only_that_sample(platform, workspace_poses):
    # with the platform in the base plane every leg is horizontal: dL/dz = 0, so J is singular
    poses = workspace_poses(4)
    starts = np.repeat(platform.home_pose[None], 4, axis=0)
    starts[2] = 0.0
    assert np.linalg.matrix_rank(jacobian(platform, starts[2])) < 6
    result = forward_kinematics(platform, inverse_kinematics(platform, poses), starts)
    np.testing.assert_array_equal(result.converged, [True, True, False, True])
    assert result.iterations[2] == 0
    np.testing.assert_array_equal(result.pose[2], 0.0)
    np.testing.assert_allclose(result.pose[[0, 1, 3]], poses[[0, 1, 3]], atol=1e-5)


def test_large_batches_split_across_threads_give_identical_results(platform, workspace_poses):
    poses = workspace_poses(3 * 4096 + 7)
    lengths = inverse_kinematics(platform, poses)
    whole = forward_kinematics(platform, lengths, platform.home_pose)
    pieces = [forward_kinematics(platform, chunk, platform.home_pose) for chunk in np.array_split(lengths, 10)]
    np.testing.assert_array_equal(whole.pose, np.concatenate([p.pose for p in pieces]))
    np.testing.assert_array_equal(whole.iterations, np.concatenate([p.iterations for p in pieces]))


def test_pose_rates_recover_the_rates_that_made_the_leg_rates(platform, workspace_poses, rng):
    poses, qd, qdd = workspace_poses(1000), rng.normal(0, 0.5, (1000, 6)), rng.normal(0, 0.5, (1000, 6))
    _, length_rates, length_accels = leg_rates(platform, poses, qd, qdd)
    rate, accel = pose_rates(platform, poses, length_rates, length_accels)
    assert np.abs(rate - qd).max() <= 1e-9
    assert np.abs(accel - qdd).max() <= 1e-9


def test_pose_rates_refuse_a_singular_pose(platform):
    flat = np.zeros((2, 6))
    flat[0] = platform.home_pose
    with pytest.raises(ValueError, match="singular at 1 of 2 poses"):
        pose_rates(platform, flat, np.zeros(6), np.zeros(6))
