"""The platform: Table 1 defaults, a non-singular joint layout, validation, config loading."""

from dataclasses import replace

import numpy as np
import pytest
from hydra.errors import MissingConfigException

from stewart.kinematics import PlatformSpec, paired_joint_angles
from stewart.settings import compose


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
