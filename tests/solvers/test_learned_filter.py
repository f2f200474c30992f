"""NR + a learned causal filter: the pose is NR's, batch and stream agree once the window is full, the
fallback before it is flagged, and bad references are named."""

import numpy as np
import pytest

from stewart.core.kinematics import inverse_kinematics
from stewart.core.window_filter import fit_fir
from stewart.solvers.learned_filter import LearnedFilterFK
from stewart.solvers.newton import NewtonFK
from stewart.tracking.spec import LoggerSpec

DT, STEPS, WINDOW = 0.02, 120, 25


@pytest.fixture
def motion(platform, rng):
    """Two smooth trajectories about home and their lengths: pose, rate, acceleration (2, STEPS, 6)."""
    t = (np.arange(STEPS) * DT)[None, :, None]
    amplitude = np.array([0.02, 0.02, 0.02, 0.05, 0.05, 0.05]) * rng.uniform(0.5, 1.0, (2, 1, 6))
    omega = 2 * np.pi * rng.uniform(0.1, 0.4, (2, 1, 6))
    pose = platform.home_pose + amplitude * np.sin(omega * t)
    return pose, amplitude * omega * np.cos(omega * t), -amplitude * omega**2 * np.sin(omega * t)


@pytest.fixture
def fk(platform, motion):
    return LearnedFilterFK(platform, fit_fir(*motion, WINDOW, DT))


def test_the_pose_is_nrs_and_the_filter_estimates_the_rates(fk, platform, motion):
    pose, rate, accel = motion
    lengths = inverse_kinematics(platform, pose)
    tracked = fk.track(lengths, pose[:, 0])
    np.testing.assert_array_equal(tracked[0], NewtonFK(platform, initial_pose=pose[:, 0]).poses(lengths))
    full = slice(WINDOW - 1, None)
    np.testing.assert_allclose(tracked[1][:, full], rate[:, full], atol=1e-3 * np.abs(rate).max())
    np.testing.assert_allclose(tracked[2][:, full], accel[:, full], atol=1e-2 * np.abs(accel).max())


def test_batch_and_stream_agree_and_the_fallback_is_flagged_until_the_window_is_full(fk, platform, motion):
    pose = motion[0][:1]
    lengths = inverse_kinematics(platform, pose)
    batch = fk.track(lengths, pose[:, 0])
    stepper = fk.stream(pose[0, 0])
    flags = []
    for k in range(STEPS):
        step = stepper.step(lengths[0, k])
        flags.append(stepper.warming_up)
        for streamed, whole in zip(step, batch, strict=True):
            np.testing.assert_allclose(streamed, whole[0, k], rtol=1e-9, atol=1e-12)
    assert flags == [k < WINDOW - 1 for k in range(STEPS)]


def test_a_filter_applies_at_its_own_sample_rate_only(fk):
    fk.check_dt(DT)
    with pytest.raises(ValueError, match=r"data.dt=0.01 s, but the filter was fitted at 0.02 s"):
        fk.check_dt(0.01)


def test_a_saved_filter_loads_with_its_platform_and_a_bad_reference_is_named(fk, tmp_path):
    logger = LoggerSpec(f"sqlite:///{tmp_path / 'm.db'}", None, "stewart")
    loaded = LearnedFilterFK.load(str(fk.save(tmp_path / "f.npz")), logger)
    assert loaded.platform == fk.platform
    np.testing.assert_array_equal(loaded.filter.rate_weights, fk.filter.rate_weights)
    with pytest.raises(FileNotFoundError, match="no filter file"):
        LearnedFilterFK.load(str(tmp_path / "gone.npz"), logger)
    with pytest.raises(LookupError, match="no MLflow run 'nope'"):
        LearnedFilterFK.load("nope", logger)
