"""Trajectory families: analytic derivatives, stroke-limit rejection, determinism by (seed, index), bad configs."""

from dataclasses import replace

import numpy as np
import pytest

from stewart.config.compose import compose
from stewart.core.kinematics import inverse_kinematics
from stewart.core.sampling import time_grid
from stewart.core.trajectories import SineSpec, TrajectorySpec, draw, motion

DT, STEPS = 0.02, 1000


@pytest.fixture(scope="module")
def drawn(platform, process):
    return draw(platform, process, STEPS, DT, seed=7, indices=np.arange(200))


def test_paper_preset_is_the_default_process():
    assert TrajectorySpec.from_config(compose().trajectory) == SineSpec(
        name="sine",
        components=1,
        position_amplitude=(0.0, 0.1),
        attitude_amplitude_deg=(0.0, 15.0),
        frequency_hz=(0.025, 0.075),
        phase_deg=(0.0, 360.0),
        max_draws=1000,
    )


def test_rates_and_accelerations_match_central_differences_over_time(platform, process, drawn):
    params = drawn.parameters.take(slice(0, 20))
    pose, rate, accel = motion(platform, process, params, time_grid(STEPS, DT))
    # leading error of a central difference of A sin(ωt + φ): A ω³ Δt²/6 for the first derivative,
    # A ω⁴ Δt²/12 for the second; summed over the K components of each DOF
    a, w = np.abs(params["amplitude"]), params["omega"]
    tol_rate = (a * w**3).sum(axis=1)[:, None, :] * DT**2 / 6 * 1.01 + 1e-12
    tol_accel = (a * w**4).sum(axis=1)[:, None, :] * DT**2 / 12 * 1.01 + 1e-12
    rate_fd = (pose[:, 2:] - pose[:, :-2]) / (2 * DT)
    accel_fd = (pose[:, 2:] - 2 * pose[:, 1:-1] + pose[:, :-2]) / DT**2
    assert (np.abs(rate_fd - rate[:, 1:-1]) <= tol_rate).all()
    assert (np.abs(accel_fd - accel[:, 1:-1]) <= tol_accel).all()
    # and the error really is of that order: the check would catch a wrong derivative
    assert np.abs(rate_fd - rate[:, 1:-1]).max() > 1e-3 * tol_rate.max()


def test_every_leg_stays_within_the_stroke_at_every_step(platform, process, drawn):
    pose, _, _ = motion(platform, process, drawn.parameters, time_grid(STEPS, DT))
    assert not platform.check_stroke(inverse_kinematics(platform, pose)).any()


def test_parameters_lie_in_the_configured_ranges(drawn, process):
    p = drawn.parameters
    assert p["amplitude"].shape == p["omega"].shape == p["phase"].shape == (200, 1, 6)
    assert (p["amplitude"][..., :3] >= 0).all()
    assert (p["amplitude"][..., :3] <= 0.1).all()
    assert (p["amplitude"][..., 3:] <= np.deg2rad(15.0)).all()
    freq = p["omega"] / (2 * np.pi)
    assert (freq >= process.frequency_hz[0]).all()
    assert (freq <= process.frequency_hz[1]).all()
    assert (p["phase"] >= 0).all()
    assert (p["phase"] <= 2 * np.pi).all()


def test_acceptance_is_about_28_percent_for_the_papers_ranges(drawn):
    assert 0.22 < drawn.acceptance_rate < 0.34
    assert (drawn.candidates >= 1).all()


def test_several_components_are_summed(platform, process):
    process = replace(process, components=3, position_amplitude=(0.0, 0.03), attitude_amplitude_deg=(0.0, 4.0))
    drawn = draw(platform, process, 100, DT, seed=0, indices=np.arange(5))
    assert drawn.parameters["amplitude"].shape == (5, 3, 6)
    pose, _, _ = motion(platform, process, drawn.parameters, np.array([0.3]))
    p = drawn.parameters
    expected = platform.home_pose + (p["amplitude"] * np.sin(p["omega"] * 0.3 + p["phase"])).sum(axis=1)
    np.testing.assert_allclose(pose[:, 0], expected, rtol=1e-14)


def test_trajectory_i_is_the_same_whatever_the_count_or_order(platform, process):
    few = draw(platform, process, STEPS, DT, seed=3, indices=np.arange(10)).parameters
    many = draw(platform, process, STEPS, DT, seed=3, indices=np.arange(300)).parameters
    shuffled = draw(platform, process, STEPS, DT, seed=3, indices=np.array([9, 4, 250])).parameters
    np.testing.assert_array_equal(few["amplitude"], many["amplitude"][:10])
    np.testing.assert_array_equal(shuffled["phase"], many["phase"][[9, 4, 250]])


def test_the_seed_changes_the_trajectories(platform, process):
    a = draw(platform, process, STEPS, DT, seed=1, indices=np.arange(5)).parameters
    b = draw(platform, process, STEPS, DT, seed=2, indices=np.arange(5)).parameters
    assert not np.array_equal(a["amplitude"], b["amplitude"])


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
        TrajectorySpec.from_config({"name": "sine", "frequency": [0.1, 0.2]})


def test_hopeless_acceptance_stops_with_an_error_instead_of_looping(platform, process):
    # a stroke barely wider than the home legs: almost every motion leaves it
    narrow = replace(platform, stroke=0.058)
    with pytest.raises(ValueError, match=r"trajectory\.max_draws"):
        draw(narrow, replace(process, max_draws=40), STEPS, DT, seed=0, indices=np.arange(4))


FAMILIES = ["sine", "multisine", "chirp", "point_to_point", "smooth_random", "mixture"]


def family(name: str, *overrides: str) -> TrajectorySpec:
    return TrajectorySpec.from_config(compose([f"trajectory={name}", *overrides]).trajectory)


@pytest.fixture(scope="module", params=FAMILIES)
def each_family(request, platform):
    process = family(request.param)
    return request.param, process, draw(platform, process, STEPS, DT, seed=11, indices=np.arange(12))


def test_every_family_composes_from_its_own_schema():
    kinds = {name: type(family(name)).__name__ for name in FAMILIES}
    assert kinds == {
        "sine": "SineSpec",
        "multisine": "SineSpec",
        "chirp": "ChirpSpec",
        "point_to_point": "PointToPointSpec",
        "smooth_random": "SmoothRandomSpec",
        "mixture": "MixtureSpec",
    }
    assert family("multisine").components == 3


def test_every_familys_rates_and_accelerations_are_its_poses_derivatives(platform, each_family):
    _, process, drawn = each_family
    h = 1e-4  # s: central differences on a fine grid about random times, error O(h²)
    times = np.random.default_rng(0).uniform(h, (STEPS - 1) * DT - h, 40)
    grid = (times[:, None] + np.array([-h, 0.0, h])).ravel()
    evaluated = motion(platform, process, drawn.parameters, grid)
    pose, rate, accel = (x.reshape(len(drawn.parameters), len(times), 3, 6) for x in evaluated)
    rate_fd = (pose[:, :, 2] - pose[:, :, 0]) / (2 * h)
    accel_fd = (rate[:, :, 2] - rate[:, :, 0]) / (2 * h)
    np.testing.assert_allclose(rate_fd, rate[:, :, 1], rtol=0, atol=1e-6 * np.abs(rate).max() + 1e-10)
    np.testing.assert_allclose(accel_fd, accel[:, :, 1], rtol=0, atol=1e-4 * np.abs(accel).max() + 1e-10)
    # and the motion really moves: the check would catch a zero derivative
    assert np.abs(rate).max() > 1e-3


def test_every_family_keeps_every_leg_in_the_stroke_and_rejects_what_leaves_it(platform, each_family):
    name, _, drawn = each_family
    pose, _, _ = motion(platform, family(name), drawn.parameters, time_grid(STEPS, DT))
    assert not platform.check_stroke(inverse_kinematics(platform, pose)).any()
    # on a platform of 0.8 of the stroke, more candidates leave it and are redrawn; the kept ones stay inside
    narrow = replace(platform, stroke=0.2)
    tight = draw(narrow, family(name), STEPS, DT, seed=11, indices=np.arange(12))
    assert tight.candidates.max() > 1
    pose, _, _ = motion(narrow, family(name), tight.parameters, time_grid(STEPS, DT))
    assert not narrow.check_stroke(inverse_kinematics(narrow, pose)).any()


@pytest.mark.parametrize("name", FAMILIES)
def test_every_family_draws_trajectory_i_from_seed_and_i_alone(platform, name):
    process = family(name)
    many = draw(platform, process, 200, DT, seed=5, indices=np.arange(12)).parameters
    some = draw(platform, process, 200, DT, seed=5, indices=np.array([9, 2])).parameters
    other_seed = draw(platform, process, 200, DT, seed=6, indices=np.array([9, 2])).parameters
    for key, value in some.arrays.items():
        np.testing.assert_array_equal(value, many[key][[9, 2]])
    assert any(not np.array_equal(v, other_seed[k], equal_nan=True) for k, v in some.arrays.items())


def test_point_to_point_dwells_then_moves_with_a_continuous_acceleration(platform):
    process = family("point_to_point")
    drawn = draw(platform, process, STEPS, DT, seed=1, indices=np.arange(3))
    t = np.arange(0.0, 19.0, 1e-3)
    _, rate, accel = motion(platform, process, drawn.parameters, t)
    first_dwell = drawn.parameters["dwell"][:, 0]
    still = t[None, :] < first_dwell[:, None] - 1e-3
    assert np.abs(rate[still]).max() == 0.0  # at rest during the first dwell
    assert np.abs(rate).max() > 0.01
    jumps = np.abs(np.diff(accel, axis=1)).max()
    assert jumps < 0.01 * np.abs(accel).max()  # no step in the acceleration at a move's start or end


def test_a_chirp_sweeps_from_start_to_end_frequency(platform):
    process = family("chirp", "trajectory.start_hz=0.1", "trajectory.end_hz=0.4")
    drawn = draw(platform, process, STEPS, DT, seed=2, indices=np.arange(1))
    t = time_grid(STEPS, DT)
    _, rate, _ = motion(platform, process, drawn.parameters, t)
    amplitude = drawn.parameters["amplitude"][0, 0]
    instantaneous_hz = np.abs(rate[0, :, 0]).max() / (2 * np.pi * amplitude)  # |A φ'| peaks at the end
    assert instantaneous_hz == pytest.approx(0.4, rel=0.02)


def test_a_mixture_picks_members_by_weight(platform):
    only_chirp = ["trajectory.weights.sine=0", "trajectory.weights.multisine=0", "trajectory.weights.point_to_point=0"]
    process = family("mixture", *only_chirp, "trajectory.weights.smooth_random=0")
    assert set(process.choose(0, np.arange(50))) == {list(process.members).index("chirp")}
    even = family("mixture").choose(0, np.arange(5000))
    np.testing.assert_allclose(np.bincount(even, minlength=5) / 5000, 0.2, atol=0.03)


@pytest.mark.parametrize(
    ("name", "override", "key"),
    [
        ("chirp", "trajectory.position_amplitude=[-0.1,0.1]", "trajectory.position_amplitude"),
        ("chirp", "trajectory.end_hz=0.005", "trajectory.end_hz"),
        ("point_to_point", "trajectory.attitude_amplitude_deg=-1", "trajectory.attitude_amplitude_deg"),
        ("point_to_point", "trajectory.move_s=[-1,2]", "trajectory.move_s"),
        ("point_to_point", "trajectory.dwell_s=[-1,2]", "trajectory.dwell_s"),
        ("smooth_random", "trajectory.position_rms=[-0.01,0.02]", "trajectory.position_rms"),
        ("smooth_random", "trajectory.band_hz=[0,0.3]", "trajectory.band_hz"),
        ("mixture", "trajectory.weights.sine=-1", "trajectory.weights.sine"),
        ("sine", "trajectory.name=spline", "trajectory.name"),
    ],
)
def test_impossible_family_parameters_name_the_key(name, override, key):
    with pytest.raises(ValueError, match=key.replace(".", r"\.")):
        family(name, override)


def test_mixture_weights_must_sum_to_a_positive_number():
    zero = [f"trajectory.weights.{m}=0" for m in ("sine", "multisine", "chirp", "point_to_point", "smooth_random")]
    with pytest.raises(ValueError, match=r"trajectory\.weights must sum to a positive number"):
        family("mixture", *zero)


def test_a_point_to_point_trajectory_shorter_than_a_dwell_and_a_move_scales_both_down_and_still_moves(platform):
    short = draw(platform, family("point_to_point"), 50, DT, seed=0, indices=np.arange(4))  # 0.98 s
    spec = family("point_to_point")
    factor = 0.98 / (spec.dwell_s[1] + spec.move_s[1])
    assert short.parameters["dwell"].max() <= factor * spec.dwell_s[1] + 1e-12
    assert short.parameters["move"].min() >= factor * spec.move_s[0] - 1e-12
    t = np.arange(50) * DT
    _, rate, _ = spec.motion(platform.home_pose, short.parameters, t)
    assert (np.abs(rate).max(axis=(1, 2)) > 0).all()  # every trajectory moves within its 0.98 s
    long = draw(platform, spec, 1000, DT, seed=0, indices=np.arange(4))
    assert long.parameters["dwell"].max() > factor * spec.dwell_s[1]  # the full ranges at 20 s
