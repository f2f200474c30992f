"""Causal window filters: a least-squares FIR fitted on noise-free cubic motion is exact on new cubics (an
independent check of the window algebra: the truth is the polynomial's own derivatives), and so is its warm-up;
each warm-up stage estimates from its own length to the next's; the filter is causal and saved whole."""

import numpy as np
import pytest

from stewart.core.window_filter import FIRFilter, fit_fir, ladder_lengths, warming_up, windows

DT, STEPS, WINDOW = 0.02, 200, 31


def cubics(n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """n random cubic trajectories of 6 DOF and their exact first and second derivatives, (n, STEPS, 6) each."""
    t = (np.arange(STEPS) * DT)[None, :, None]
    a, b, c, d = rng.normal(size=(4, n, 1, 6)) * np.array([1.0, 0.5, 0.2, 0.05])[:, None, None, None]
    return a + b * t + c * t**2 + d * t**3, b + 2 * c * t + 3 * d * t**2, 2 * c + 6 * d * t


def test_a_fir_fitted_on_cubic_motion_gives_new_cubics_their_exact_rates_and_accelerations(rng):
    fir = fit_fir(*cubics(20, rng), WINDOW, DT)
    pose, rate, accel = cubics(5, rng)
    estimated_rate, estimated_accel = fir.apply(pose)
    full = ~warming_up(STEPS, WINDOW)
    np.testing.assert_allclose(estimated_rate[:, full], rate[:, full], atol=1e-7)
    np.testing.assert_allclose(estimated_accel[:, full], accel[:, full], atol=1e-6)


def test_before_a_full_window_the_warm_up_ladder_and_the_cubic_fallback_are_exact_on_cubics_too(rng):
    fir = fit_fir(*cubics(20, rng), WINDOW, DT)
    assert [stage.window for stage in fir.ladder] == [15]
    pose, _, accel = cubics(3, rng)
    warm = warming_up(STEPS, WINDOW)
    assert warm.sum() == WINDOW - 1
    np.testing.assert_allclose(fir.apply(pose)[1][:, 3:WINDOW], accel[:, 3:WINDOW], atol=1e-5)  # order 3 from 4 samples


def test_the_ladder_halves_the_window_down_to_nine_samples():
    assert ladder_lengths(251) == (15, 31, 62, 125)
    assert ladder_lengths(17) == ()


def test_each_warm_up_stage_estimates_from_its_own_length_until_the_next_stage_is_filled(rng):
    def random_fir(window: int, ladder: tuple[FIRFilter, ...] = ()) -> FIRFilter:
        weights = rng.normal(size=(2, 6, window))
        return FIRFilter(DT, 9, 3, ladder=ladder, rate_weights=weights[0], accel_weights=weights[1])

    short, middle = random_fir(10), random_fir(20)
    pose = rng.normal(size=(2, STEPS, 6))
    with_ladder = random_fir(WINDOW, (short, middle)).apply(pose)[0]
    bare = FIRFilter(DT, 9, 3, rate_weights=np.zeros((6, WINDOW)), accel_weights=np.zeros((6, WINDOW))).apply(pose)[0]
    np.testing.assert_array_equal(with_ladder[:, :9], bare[:, :9])  # the Savitzky-Golay fallback
    np.testing.assert_allclose(with_ladder[:, 9:19], short.apply(pose)[0][:, 9:19])
    np.testing.assert_allclose(with_ladder[:, 19 : WINDOW - 1], middle.apply(pose)[0][:, 19 : WINDOW - 1])


def test_changing_one_sample_changes_no_estimate_before_it(rng):
    fir = FIRFilter(DT, 9, 3, rate_weights=rng.normal(size=(6, WINDOW)), accel_weights=rng.normal(size=(6, WINDOW)))
    pose = rng.normal(size=(2, STEPS, 6))
    changed = pose.copy()
    changed[:, 120] += 1.0
    for before, after in zip(fir.apply(pose), fir.apply(changed), strict=True):
        np.testing.assert_array_equal(before[:, :120], after[:, :120])
        assert not np.allclose(before[:, 120], after[:, 120])


def test_one_step_over_a_window_is_the_sequence_filter_at_its_newest_sample(rng):
    fir = FIRFilter(DT, 9, 3, rate_weights=rng.normal(size=(6, WINDOW)), accel_weights=rng.normal(size=(6, WINDOW)))
    pose = rng.normal(size=(1, STEPS, 6))
    rate, accel = fir.apply(pose)
    step_rate, step_accel = fir.step(pose[0, 100 - WINDOW + 1 : 101])
    np.testing.assert_allclose(step_rate, rate[0, 100])
    np.testing.assert_allclose(step_accel, accel[0, 100])


def test_the_window_is_relative_to_its_newest_pose_so_an_offset_changes_nothing(rng):
    fir = FIRFilter(DT, 9, 3, rate_weights=rng.normal(size=(6, WINDOW)), accel_weights=rng.normal(size=(6, WINDOW)))
    pose = rng.normal(size=(1, STEPS, 6))
    for shifted, plain in zip(fir.apply(pose + 3.0), fir.apply(pose), strict=True):
        np.testing.assert_allclose(shifted[:, WINDOW:], plain[:, WINDOW:], atol=1e-12)
    assert windows(pose, WINDOW)[..., -1].max() == 0


def test_a_saved_filter_reads_back_whole_and_another_file_is_named(tmp_path, rng):
    fir = fit_fir(*cubics(4, rng), WINDOW, DT)
    fir.save(tmp_path / "f.npz", note="x")
    back, meta = FIRFilter.read(tmp_path / "f.npz")
    np.testing.assert_array_equal(back.accel_weights, fir.accel_weights)
    np.testing.assert_array_equal(back.ladder[0].rate_weights, fir.ladder[0].rate_weights)
    assert (back.dt, back.window, meta["note"], meta["ladder"]) == (DT, WINDOW, "x", [15])
    np.savez(tmp_path / "other.npz", x=np.zeros(3))
    with pytest.raises(ValueError, match="not a saved pose filter"):
        FIRFilter.read(tmp_path / "other.npz")


def test_a_window_longer_than_the_data_names_the_key(rng):
    with pytest.raises(ValueError, match=r"model.window \(31\) is longer than the data \(20 steps\)"):
        fit_fir(*(x[:, :20] for x in cubics(2, rng)), WINDOW, DT)
