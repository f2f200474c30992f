"""Samples: the inputs are the IK and the leg rates of the targets."""

import numpy as np

from stewart.core.kinematics import inverse_kinematics, leg_rates
from stewart.core.sampling import time_grid
from stewart.core.trajectories import draw, motion
from stewart.data.samples import samples
from tests.data.conftest import SINE


def test_inputs_are_the_ik_and_leg_rates_of_the_targets(platform):
    params = draw(platform, SINE, 200, 0.02, seed=0, indices=np.arange(6)).parameters
    inputs, targets = samples(platform, SINE, params, 200, 0.02)
    assert inputs.shape == targets.shape == (6, 200, 18)
    np.testing.assert_allclose(inputs[..., :6], inverse_kinematics(platform, targets[..., :6]), rtol=1e-14)
    rates = leg_rates(platform, targets[..., :6], targets[..., 6:12], targets[..., 12:])
    np.testing.assert_allclose(inputs, np.concatenate(rates, axis=-1), rtol=1e-12, atol=1e-15)
    pose, rate, accel = motion(platform, SINE, params, time_grid(200, 0.02))
    np.testing.assert_allclose(targets, np.concatenate([pose, rate, accel], axis=-1), rtol=1e-14, atol=1e-16)


def test_leg_rates_match_central_differences_of_leg_lengths(platform):
    params = draw(platform, SINE, 1000, 0.02, seed=1, indices=np.arange(4)).parameters
    inputs, _ = samples(platform, SINE, params, 1000, 0.02)
    length, rate, accel = inputs[..., :6], inputs[..., 6:12], inputs[..., 12:]
    dt = 0.02
    # central-difference error is Δt²/6 |L'''| (Δt²/12 |L''''| for the second derivative);
    # bound the higher derivatives by differencing the analytic ones
    jerk = np.abs(np.gradient(accel, dt, axis=1)).max()
    snap = np.abs(np.gradient(np.gradient(accel, dt, axis=1), dt, axis=1)).max()
    rate_err = np.abs((length[:, 2:] - length[:, :-2]) / (2 * dt) - rate[:, 1:-1]).max()
    accel_err = np.abs((length[:, 2:] - 2 * length[:, 1:-1] + length[:, :-2]) / dt**2 - accel[:, 1:-1]).max()
    assert rate_err <= 1.5 * jerk * dt**2 / 6 + 1e-12
    assert accel_err <= 1.5 * snap * dt**2 / 12 + 1e-9
