"""Switching motion: within one trajectory, segments of member families one after another, each member's own
motion away from the blends, its rates and accelerations the poses' derivatives through the blends, every leg in
the stroke, trajectory i the same whatever else is drawn, and a bad layout named."""

import numpy as np
import pytest

from stewart.config.compose import compose
from stewart.config.schemas import RunSpec
from stewart.core.kinematics import inverse_kinematics
from stewart.core.sampling import Parameters, time_grid
from stewart.core.trajectories import SwitchingSpec, draw, motion
from stewart.core.trajectories.switching import smoothstep

STEPS, DT = 1000, 0.02


@pytest.fixture(scope="module")
def switching():
    spec = RunSpec.from_config(compose(["trajectory=switching"]))
    return spec.platform, spec.trajectory, draw(spec.platform, spec.trajectory, STEPS, DT, 7, np.arange(12)).parameters


def test_the_option_is_a_switching_family_over_the_suites_families_and_the_continuum(switching):
    _, process, _ = switching
    assert isinstance(process, SwitchingSpec)
    assert list(process.members) == ["sine", "multisine", "chirp", "point_to_point", "smooth_random", "continuum"]


def test_rates_and_accelerations_are_the_poses_derivatives_through_every_blend(switching):
    platform, process, params = switching
    h = 1e-5  # s: a blend's jerk reaches hundreds of m/s³, and a central difference errs by h² / 6 times it
    t = np.linspace(0.1, 19.9, 2000)
    _, rate, accel = motion(platform, process, params, t)
    ahead, behind = (motion(platform, process, params, t + step) for step in (h, -h))
    np.testing.assert_allclose(rate, (ahead[0] - behind[0]) / (2 * h), rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(accel, (ahead[1] - behind[1]) / (2 * h), rtol=1e-4, atol=1e-5)


def test_away_from_its_blends_a_segment_is_its_member_familys_own_motion(switching):
    platform, process, params = switching
    edges, choice = params["edges"], params["choice"].astype(int)
    names = list(process.members)
    for row in range(3):
        for j in range(2):
            t = np.array([(edges[row, j] + edges[row, j + 1]) / 2])  # mid-segment: far from both blends
            key = names[choice[row, j]]
            part = {n.removeprefix(f"{key}."): v[[row], j] for n, v in params.arrays.items() if n.startswith(f"{key}.")}
            expected = motion(platform, process.members[key], Parameters(part), t)
            found = motion(platform, process, params.take(np.array([row])), t)
            for a, b in zip(found, expected, strict=True):
                np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-15)


def test_trajectories_change_family_within_themselves_and_keep_every_leg_in_the_stroke(switching):
    platform, process, params = switching
    t = time_grid(STEPS, DT)
    within = params["edges"][:, 1:-1] < t[-1]  # the boundaries inside the 20 s
    segments = [set(row[: 1 + int(inside.sum())]) for row, inside in zip(params["choice"], within, strict=True)]
    assert sum(len(s) > 1 for s in segments) >= 10  # of 12: nearly every one holds two families or more
    pose = motion(platform, process, params, t)[0]
    assert not platform.check_stroke(inverse_kinematics(platform, pose)).any()


def test_trajectory_i_is_the_same_whatever_else_is_drawn(switching):
    platform, process, params = switching
    alone = draw(platform, process, STEPS, DT, 7, np.array([4])).parameters
    for name, value in alone.arrays.items():
        np.testing.assert_array_equal(value[0], params[name][4])


def test_the_blend_is_a_quintic_step_whose_weights_sum_to_one():
    x = np.linspace(-0.5, 1.5, 41)
    step, slope, curvature = smoothstep(x)
    assert (step[0], step[-1]) == (0.0, 1.0)
    np.testing.assert_allclose(slope[[0, -1]], 0.0)
    np.testing.assert_allclose(curvature[[0, -1]], 0.0)
    np.testing.assert_allclose(np.gradient(step, x)[15:25], slope[15:25], rtol=2e-2)


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("trajectory.segment_s=[0.4,2.0]", r"trajectory.segment_s must be longer than trajectory.blend_s \(0.5 s\)"),
        ("trajectory.blend_s=0", "trajectory.blend_s"),
        ("trajectory.weights.sine=-1", "trajectory.weights.sine"),
    ],
)
def test_a_bad_layout_is_refused_naming_its_key(override, message):
    with pytest.raises(ValueError, match=message):
        RunSpec.from_config(compose(["trajectory=switching", override]))
