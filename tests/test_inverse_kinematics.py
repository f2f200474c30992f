"""Rotation and inverse kinematics against direct evaluation and known values."""

import numpy as np
from conftest import direct_leg_lengths, rotation_from_elementary

from stewart.kinematics import inverse_kinematics, rotation_matrix


def test_rotation_is_z_y_x_euler(rng):
    angles = rng.uniform(-np.pi, np.pi, (50, 3))
    expected = np.stack([rotation_from_elementary(*a) for a in angles])
    np.testing.assert_allclose(rotation_matrix(angles), expected, atol=1e-15)


def test_rotation_known_values():
    np.testing.assert_allclose(rotation_matrix(np.zeros(3)), np.eye(3))
    # yaw of 90° turns x into y; pitch of 90° turns x into -z; roll of 90° turns y into z
    np.testing.assert_allclose(rotation_matrix(np.array([0, 0, np.pi / 2])) @ [1, 0, 0], [0, 1, 0], atol=1e-15)
    np.testing.assert_allclose(rotation_matrix(np.array([0, np.pi / 2, 0])) @ [1, 0, 0], [0, 0, -1], atol=1e-15)
    np.testing.assert_allclose(rotation_matrix(np.array([np.pi / 2, 0, 0])) @ [0, 1, 0], [0, 0, 1], atol=1e-15)


def test_rotation_is_orthonormal(rng):
    r = rotation_matrix(rng.uniform(-np.pi, np.pi, (100, 3)))
    np.testing.assert_allclose(r @ np.swapaxes(r, -1, -2), np.broadcast_to(np.eye(3), r.shape), atol=1e-14)
    np.testing.assert_allclose(np.linalg.det(r), 1.0)


def test_home_legs_have_the_closed_form_length(platform):
    # horizontal gap between joints 30° apart on radii 1.5 and 1.0, then Pythagoras with h = 2
    expected = np.sqrt(1.5**2 + 1.0**2 - 2 * 1.5 * 1.0 * np.cos(np.deg2rad(30.0)) + 2.0**2)
    home = inverse_kinematics(platform, platform.home_pose)
    np.testing.assert_allclose(home, np.full(6, expected), rtol=1e-15)
    np.testing.assert_allclose(
        home, 2.1568, atol=1e-4
    )  # docs/spec.md: the paper's numbers give 2.157 m, not L0 = 2.1 m


def test_pure_lift_lengthens_every_leg_by_pythagoras(platform):
    home = inverse_kinematics(platform, platform.home_pose)
    lifted = inverse_kinematics(platform, platform.home_pose + np.array([0, 0, 0.3, 0, 0, 0]))
    np.testing.assert_allclose(lifted**2 - home**2, (2.3**2 - 2.0**2) * np.ones(6), rtol=1e-14)


def test_ik_matches_direct_per_leg_evaluation(platform, workspace_poses):
    poses = workspace_poses(200)
    expected = np.stack([direct_leg_lengths(platform, q) for q in poses])
    np.testing.assert_allclose(inverse_kinematics(platform, poses), expected, rtol=1e-14)


def test_ik_keeps_leading_dimensions_and_float64(platform, workspace_poses):
    poses = workspace_poses(24).reshape(2, 3, 4, 6).astype(np.float32)
    lengths = inverse_kinematics(platform, poses)
    assert lengths.shape == (2, 3, 4, 6)
    assert lengths.dtype == np.float64
    np.testing.assert_allclose(lengths[1, 2, 3], direct_leg_lengths(platform, poses[1, 2, 3].astype(np.float64)))


def test_large_batches_split_across_threads_give_identical_results(platform, workspace_poses):
    poses = workspace_poses(3 * 4096 + 7)  # above the threading threshold
    whole = inverse_kinematics(platform, poses)
    pieces = np.concatenate([inverse_kinematics(platform, chunk) for chunk in np.array_split(poses, 10)])
    np.testing.assert_array_equal(whole, pieces)
