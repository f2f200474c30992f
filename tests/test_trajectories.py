"""Sine trajectories: analytic derivatives, stroke-limit rejection, determinism by (seed, index), bad configs."""

from dataclasses import replace

import numpy as np
import pytest

from stewart.kinematics import inverse_kinematics
from stewart.settings import compose
from stewart.trajectories import TrajectorySpec, draw, motion, time_grid

DT, STEPS = 0.02, 1000


@pytest.fixture(scope="module")
def drawn(platform, process):
    return draw(platform, process, STEPS, DT, seed=7, indices=np.arange(200))


def test_paper_preset_is_the_default_process():
    assert TrajectorySpec.from_config(compose().trajectory) == TrajectorySpec(
        components=1,
        position_amplitude=(0.0, 0.1),
        attitude_amplitude_deg=(0.0, 15.0),
        frequency_hz=(0.025, 0.075),
        phase_deg=(0.0, 360.0),
        max_draws=1000,
    )


def test_rates_and_accelerations_match_central_differences_over_time(platform, drawn):
    params = drawn.parameters.take(slice(0, 20))
    pose, rate, accel = motion(platform, params, time_grid(STEPS, DT))
    # leading error of a central difference of A sin(ωt + φ): A ω³ Δt²/6 for the first derivative,
    # A ω⁴ Δt²/12 for the second; summed over the K components of each DOF
    a, w = np.abs(params.amplitude), params.omega
    tol_rate = (a * w**3).sum(axis=1)[:, None, :] * DT**2 / 6 * 1.01 + 1e-12
    tol_accel = (a * w**4).sum(axis=1)[:, None, :] * DT**2 / 12 * 1.01 + 1e-12
    rate_fd = (pose[:, 2:] - pose[:, :-2]) / (2 * DT)
    accel_fd = (pose[:, 2:] - 2 * pose[:, 1:-1] + pose[:, :-2]) / DT**2
    assert (np.abs(rate_fd - rate[:, 1:-1]) <= tol_rate).all()
    assert (np.abs(accel_fd - accel[:, 1:-1]) <= tol_accel).all()
    # and the error really is of that order: the check would catch a wrong derivative
    assert np.abs(rate_fd - rate[:, 1:-1]).max() > 1e-3 * tol_rate.max()


def test_every_leg_stays_within_the_stroke_at_every_step(platform, drawn):
    pose, _, _ = motion(platform, drawn.parameters, time_grid(STEPS, DT))
    assert not platform.check_stroke(inverse_kinematics(platform, pose)).any()


def test_parameters_lie_in_the_configured_ranges(drawn, process):
    p = drawn.parameters
    assert p.amplitude.shape == p.omega.shape == p.phase.shape == (200, 1, 6)
    assert (p.amplitude[..., :3] >= 0).all()
    assert (p.amplitude[..., :3] <= 0.1).all()
    assert (p.amplitude[..., 3:] <= np.deg2rad(15.0)).all()
    freq = p.omega / (2 * np.pi)
    assert (freq >= process.frequency_hz[0]).all()
    assert (freq <= process.frequency_hz[1]).all()
    assert (p.phase >= 0).all()
    assert (p.phase <= 2 * np.pi).all()


def test_acceptance_is_about_28_percent_for_the_papers_ranges(drawn):
    assert 0.22 < drawn.acceptance_rate < 0.34
    assert (drawn.candidates >= 1).all()


def test_several_components_are_summed(platform, process):
    process = replace(process, components=3, position_amplitude=(0.0, 0.03), attitude_amplitude_deg=(0.0, 4.0))
    drawn = draw(platform, process, 100, DT, seed=0, indices=np.arange(5))
    assert drawn.parameters.amplitude.shape == (5, 3, 6)
    pose, _, _ = motion(platform, drawn.parameters, np.array([0.3]))
    p = drawn.parameters
    expected = platform.home_pose + (p.amplitude * np.sin(p.omega * 0.3 + p.phase)).sum(axis=1)
    np.testing.assert_allclose(pose[:, 0], expected, rtol=1e-14)


def test_trajectory_i_is_the_same_whatever_the_count_or_order(platform, process):
    few = draw(platform, process, STEPS, DT, seed=3, indices=np.arange(10)).parameters
    many = draw(platform, process, STEPS, DT, seed=3, indices=np.arange(300)).parameters
    shuffled = draw(platform, process, STEPS, DT, seed=3, indices=np.array([9, 4, 250])).parameters
    np.testing.assert_array_equal(few.amplitude, many.amplitude[:10])
    np.testing.assert_array_equal(shuffled.phase, many.phase[[9, 4, 250]])


def test_the_seed_changes_the_trajectories(platform, process):
    a = draw(platform, process, STEPS, DT, seed=1, indices=np.arange(5)).parameters
    b = draw(platform, process, STEPS, DT, seed=2, indices=np.arange(5)).parameters
    assert not np.array_equal(a.amplitude, b.amplitude)


@pytest.mark.parametrize(
    ("key", "value"),
    [
        ("position_amplitude", (-0.1, 0.1)),
        ("attitude_amplitude_deg", (-1.0, 15.0)),
        ("frequency_hz", (0.0, 0.075)),
        ("frequency_hz", (-0.1, 0.075)),
        ("frequency_hz", (0.075, 0.025)),
        ("phase_deg", (360.0, 0.0)),
        ("position_amplitude", (0.0, float("nan"))),
        ("position_amplitude", (0.1,)),
        ("components", 0),
        ("components", 1.5),
        ("max_draws", 0),
    ],
)
def test_bad_config_values_name_the_key(process, key, value):
    with pytest.raises(ValueError, match=f"trajectory.{key}"):
        replace(process, **{key: value})


def test_unknown_trajectory_key_is_rejected():
    with pytest.raises(ValueError, match="frequency"):
        TrajectorySpec.from_config({"frequency": [0.1, 0.2]})


def test_hopeless_acceptance_stops_with_an_error_instead_of_looping(platform, process):
    # a stroke barely wider than the home legs: almost every motion leaves it
    narrow = replace(platform, stroke=0.058)
    with pytest.raises(ValueError, match=r"trajectory\.max_draws"):
        draw(narrow, replace(process, max_draws=40), STEPS, DT, seed=0, indices=np.arange(4))
