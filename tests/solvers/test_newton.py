"""Newton-Raphson as a solver: tracking recovers the truth, says when it cannot, cold starts, the causal filter."""

import numpy as np
import pytest

from stewart.config.compose import compose
from stewart.config.schemas import RunSpec
from stewart.core import channels
from stewart.core.kinematics import leg_rates
from stewart.solvers.newton import NewtonFK, cold_start


def test_newton_tracking_recovers_ground_truth(platform):
    t = np.arange(300)[:, None] * 0.02
    amplitude = np.array([0.1, 0.1, 0.1, *np.deg2rad([15.0] * 3)])
    w = 2 * np.pi * 0.07
    truth = platform.home_pose + amplitude * np.sin(w * t + np.arange(6))
    rate, accel = amplitude * w * np.cos(w * t + np.arange(6)), -amplitude * w**2 * np.sin(w * t + np.arange(6))
    legs = leg_rates(platform, truth, rate, accel)
    stepper = NewtonFK(platform, initial_pose=truth[0], tol=1e-12).stream()
    out = [stepper.step(*(x[k] for x in legs)) for k in range(len(truth))]
    for got, want in zip((np.stack([o[i] for o in out]) for i in range(3)), (truth, rate, accel), strict=True):
        assert np.abs(got - want).max() <= 1e-9


def test_newton_says_when_it_cannot_converge(platform):
    stepper = NewtonFK(platform).stream()
    with pytest.raises(ValueError, match="did not converge"):
        stepper.step(np.full(6, 0.01), np.zeros(6), np.zeros(6))
    assert not stepper.converged


def test_cold_start_statistics_on_a_case_with_a_known_answer(platform):
    home = platform.home_pose
    near = home + np.array([0.01, 0, 0, 0, 0, 0])
    # far below the base: NR from home converges to the mirror image above it, a wrong solution
    mirror = home * np.array([1, 1, -1, 1, 1, 1])
    stats = cold_start(platform, np.stack([near, near, mirror, home]), tol=1e-10)
    assert stats.samples == 4
    assert stats.converged_rate == 1.0
    assert stats.wrong_solution_rate == pytest.approx(0.25)


def test_nr_with_a_tuned_causal_filter_estimates_rates_from_encoder_lengths(platform):
    from stewart.core.sensors import EncoderSpec, backward_differences
    from stewart.core.trajectories import draw
    from stewart.data.samples import samples
    from stewart.solvers.newton import FilteredNewtonFK

    process = RunSpec.from_config(compose()).trajectory
    encoder = EncoderSpec(name="encoder", resolution_um=10.0, noise_um=0.5, rates="backward", window=3, order=2)

    def encoder_set(first, seed):
        params = draw(platform, process, 400, 0.02, 7, np.arange(first, first + 4)).parameters
        inputs, truth = samples(platform, process, params, 400, 0.02)
        return encoder.measure(channels.split(inputs), 0.02, np.random.default_rng(seed))[0], truth

    (val_lengths, val_truth), (lengths, truth) = encoder_set(0, 1), encoder_set(10, 2)
    tuned = FilteredNewtonFK.tuned(platform, 0.02, val_lengths, val_truth, (5, 15, 41))
    assert tuned.window == 15  # short windows pass the counts' noise, long ones lag
    pose, _, accel = tuned.track(lengths, truth[:, 0, :6])
    assert np.abs(pose - truth[..., :6]).max() < 1e-4  # NR on 10 µm counts: the pose to tens of µm
    differenced = backward_differences(pose, 0.02)[1]
    error, naive = (np.sqrt(np.mean((a[:, 25:] - truth[:, 25:, 12:]) ** 2)) for a in (accel, differenced))
    assert error < naive / 20
