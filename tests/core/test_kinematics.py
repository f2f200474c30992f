"""The kinematics against independent checks: rotation and IK by direct evaluation and known values, leg rates
and the Jacobian by finite differences, Newton-Raphson by round trips, the platform's geometry, bad input."""

from dataclasses import replace

import numpy as np
import pytest
from hydra.errors import MissingConfigException

from stewart.config.compose import compose
from stewart.core.kinematics import (
    PlatformSpec,
    forward_kinematics,
    inverse_kinematics,
    jacobian,
    leg_rates,
    paired_joint_angles,
    pose_rates,
    rotation_matrix,
)
from tests.conftest import direct_leg_lengths, rotation_from_elementary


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


def test_large_ik_batches_split_across_threads_give_identical_results(platform, workspace_poses):
    poses = workspace_poses(3 * 4096 + 7)  # above the threading threshold
    whole = inverse_kinematics(platform, poses)
    pieces = np.concatenate([inverse_kinematics(platform, chunk) for chunk in np.array_split(poses, 10)])
    np.testing.assert_array_equal(whole, pieces)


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


def test_large_fk_batches_split_across_threads_give_identical_results(platform, workspace_poses):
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


def test_defaults_are_the_papers_table_1(platform):
    assert (platform.base_radius, platform.platform_radius, platform.height) == (1.5, 1.0, 2.0)
    assert (platform.nominal_leg, platform.stroke) == (2.1, 0.25)
    assert platform.leg_limits == pytest.approx((1.85, 2.35))
    np.testing.assert_array_equal(platform.home_pose, [0, 0, 2.0, 0, 0, 0])


def test_joints_lie_on_their_circles_in_the_xy_plane(platform):
    assert platform.base_joints.shape == platform.platform_joints.shape == (6, 3)
    np.testing.assert_allclose(np.linalg.norm(platform.base_joints, axis=1), 1.5)
    np.testing.assert_allclose(np.linalg.norm(platform.platform_joints, axis=1), 1.0)
    np.testing.assert_array_equal(platform.base_joints[:, 2], 0.0)
    np.testing.assert_array_equal(platform.platform_joints[:, 2], 0.0)


def test_each_leg_joins_joints_30_degrees_apart(platform):
    azimuth_b = np.arctan2(platform.base_joints[:, 1], platform.base_joints[:, 0])
    azimuth_p = np.arctan2(platform.platform_joints[:, 1], platform.platform_joints[:, 0])
    gap = np.rad2deg(np.angle(np.exp(1j * (azimuth_p - azimuth_b))))
    np.testing.assert_allclose(np.abs(gap), 30.0)
    # alternating sides, so the legs cross in pairs rather than all twisting one way
    assert set(np.sign(gap)) == {-1.0, 1.0}


def test_joint_arrays_cannot_be_modified(platform):
    with pytest.raises(ValueError, match="read-only"):
        platform.base_joints[0, 0] = 0.0


def test_paired_layout_gives_the_three_pair_angles():
    base, plat = paired_joint_angles(30.0)
    assert base == (15.0, 105.0, 135.0, 225.0, 255.0, 345.0)
    assert plat == (45.0, 75.0, 165.0, 195.0, 285.0, 315.0)


def test_paper_preset_builds_the_table_1_platform():
    base, plat = paired_joint_angles(30.0)  # Table 1: α = 30°
    table_1 = PlatformSpec(
        base_radius=1.5,
        platform_radius=1.0,
        height=2.0,
        nominal_leg=2.1,
        stroke=0.25,
        base_angles_deg=base,
        platform_angles_deg=plat,
    )
    assert PlatformSpec.from_config(compose(["platform=paper"]).platform) == table_1


def test_from_config_rejects_unknown_keys():
    with pytest.raises(ValueError, match=r"unknown platform config key.*'radius'"):
        PlatformSpec.from_config({"radius": 1.0})


def test_missing_preset_names_the_available_ones():
    with pytest.raises(MissingConfigException, match="paper"):
        compose(["platform=nonexistent"])


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("base_radius", 0.0),
        ("base_radius", -1.0),
        ("platform_radius", 0.0),
        ("height", -2.0),
        ("height", float("nan")),
        ("nominal_leg", 0.0),
        ("stroke", -0.1),
        ("stroke", "0.25"),
    ],
)
def test_bad_geometry_is_rejected_naming_the_field(platform, field, value):
    with pytest.raises(ValueError, match=field):
        replace(platform, **{field: value})


def test_a_home_pose_outside_the_stroke_is_rejected(platform):
    with pytest.raises(ValueError, match="height"):
        replace(platform, height=3.0)


@pytest.mark.parametrize("field", ["base_angles_deg", "platform_angles_deg"])
def test_joint_angles_must_be_six_finite_numbers(platform, field):
    with pytest.raises(ValueError, match=field):
        replace(platform, **{field: (0.0, 60.0, 120.0)})
    with pytest.raises(ValueError, match=field):
        replace(platform, **{field: (0.0, 60.0, 120.0, 180.0, 240.0, float("inf"))})


def test_two_regular_hexagons_are_rejected_as_singular(platform):
    with pytest.raises(ValueError, match="singular"):
        replace(
            platform,
            base_angles_deg=tuple(60.0 * k for k in range(6)),
            platform_angles_deg=tuple(60.0 * k + 30.0 for k in range(6)),
        )


def test_zero_offset_paired_layout_is_rejected_as_singular(platform):
    base, plat = paired_joint_angles(0.0)
    with pytest.raises(ValueError, match="singular"):
        replace(platform, base_angles_deg=base, platform_angles_deg=plat)


def test_check_stroke_flags_exactly_the_legs_outside(platform):
    lengths = np.array([[1.84, 1.85, 2.1, 2.35, 2.36, 2.2], [2.0] * 6])
    expected = np.array([[True, False, False, False, True, False], [False] * 6])
    np.testing.assert_array_equal(platform.check_stroke(lengths), expected)


SIX = np.array([0.0, 0.0, 2.0, 0.0, 0.0, 0.0])


LEGS = np.full(6, 2.157)


CALLS = {
    "rotation_matrix": (lambda p, a: rotation_matrix(*a), [np.zeros(3)]),
    "inverse_kinematics": (lambda p, a: inverse_kinematics(p, *a), [SIX]),
    "jacobian": (lambda p, a: jacobian(p, *a), [SIX]),
    "leg_rates": (lambda p, a: leg_rates(p, *a), [SIX, np.zeros(6), np.zeros(6)]),
    "forward_kinematics": (lambda p, a: forward_kinematics(p, *a), [LEGS, SIX]),
    "pose_rates": (lambda p, a: pose_rates(p, *a), [SIX, np.zeros(6), np.zeros(6)]),
    "check_stroke": (lambda p, a: p.check_stroke(*a), [LEGS]),
}


CASES = [(name, arg) for name, (_, args) in CALLS.items() for arg in range(len(args))]


@pytest.mark.parametrize(("name", "arg"), CASES)
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_nan_or_inf_anywhere_is_rejected(platform, name, arg, bad):
    call, args = CALLS[name]
    args = [a.copy() for a in args]
    args[arg][1] = bad
    with pytest.raises(ValueError, match="NaN or inf"):
        call(platform, args)


@pytest.mark.parametrize(("name", "arg"), CASES)
def test_wrong_trailing_shape_names_the_expected_shape(platform, name, arg):
    call, args = CALLS[name]
    args = list(args)
    args[arg] = np.zeros((4, 5))
    with pytest.raises(ValueError, match=r"shape \(\.\.\., [36]\), got \(4, 5\)"):
        call(platform, args)


def test_leading_shapes_that_do_not_broadcast_are_rejected(platform):
    with pytest.raises(ValueError, match="do not broadcast"):
        leg_rates(platform, np.zeros((3, 6)) + SIX, np.zeros((4, 6)), np.zeros(6))


@pytest.mark.parametrize("tol", [0.0, -1e-6, float("nan"), float("inf"), "1e-6"])
def test_bad_tolerance_is_rejected(platform, tol):
    with pytest.raises(ValueError, match="tol"):
        forward_kinematics(platform, LEGS, SIX, tol=tol)


@pytest.mark.parametrize("max_iter", [-1, 2.5, True])
def test_bad_iteration_cap_is_rejected(platform, max_iter):
    with pytest.raises(ValueError, match="max_iter"):
        forward_kinematics(platform, LEGS, SIX, max_iter=max_iter)


def test_a_read_only_input_runs_the_kernel_compiled_for_a_writable_one(platform, rng):
    # pandas hands out read-only columns under copy-on-write: another numba signature would be another kernel to
    # compile or load from the cache, in every fresh stewart-fk
    from stewart.core._jit import kinematics as kernels

    poses = np.tile(platform.home_pose, (4, 1)) + rng.normal(scale=1e-3, size=(4, 6))
    inverse_kinematics(platform, poses)
    before = len(kernels.inverse_kinematics_kernel.signatures)
    read_only = poses.copy()
    read_only.setflags(write=False)
    np.testing.assert_array_equal(inverse_kinematics(platform, read_only), inverse_kinematics(platform, poses))
    assert len(kernels.inverse_kinematics_kernel.signatures) == before
