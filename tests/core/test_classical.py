"""The bar's classical differentiators: a Kalman filter over an integrator chain, the same as filterpy's and
reaching the algebraic Riccati equation's steady gain, exact on its own polynomials; adaptive windowing, the
same as a direct search with numpy's polyfit, and exact on a signal of its fit's degree."""

import math

import numpy as np
import pytest
import scipy.linalg
from filterpy.kalman import KalmanFilter

from stewart.core.classical import (
    KALMAN_PRIOR,
    adaptive_rates,
    chain_model,
    kalman_gains,
    kalman_rates,
    window_fits,
)

DT = 0.02


def noisy_sines(steps=400, channels=2, seed=0) -> np.ndarray:
    """(2, steps, channels): two sequences of sines with a little white noise."""
    t = np.arange(steps) * DT
    clean = np.stack([0.1 * np.sin(2 * np.pi * (0.2 + 0.1 * c) * t + c) for c in range(channels)], axis=-1)
    return clean[None] + 1e-5 * np.random.default_rng(seed).standard_normal((2, steps, channels))


@pytest.mark.parametrize(("order", "memory"), [(3, 2.0), (4, 11.3), (5, 45.0)])
def test_the_kalman_filter_is_filterpys_on_the_same_model_and_prior(order, memory):
    signals = noisy_sines()
    rate, accel = kalman_rates(signals, DT, order, memory)
    transition, noise = chain_model(order, memory)
    for n, c in ((0, 0), (1, 1)):
        kf = KalmanFilter(dim_x=order, dim_z=1)
        kf.F, kf.Q, kf.H, kf.R = transition, noise, np.eye(order)[:1], np.eye(1)
        kf.x, kf.P = np.zeros(order), np.diag([1.0] + [KALMAN_PRIOR] * (order - 1))
        z = signals[n, :, c] - signals[n, 0, c]
        states = []
        for k, zk in enumerate(z):
            if k:
                kf.predict()
            kf.update(np.array([zk]))
            states.append(kf.x.copy())
        states = np.array(states)
        scale = memory * DT  # filterpy's state is in the model's balanced units
        np.testing.assert_allclose(rate[n, :, c], states[:, 1] / scale, rtol=1e-8, atol=1e-10)
        np.testing.assert_allclose(accel[n, :, c], states[:, 2] / scale**2, rtol=1e-8, atol=1e-8)


@pytest.mark.parametrize("order", [3, 4, 5])
def test_the_kalman_gains_reach_the_steady_gain_of_the_discrete_algebraic_riccati_equation(order):
    transition, noise = chain_model(order, 4.0)
    predicted = scipy.linalg.solve_discrete_are(transition.T, np.eye(order)[:, :1], noise, np.eye(1))
    steady = predicted[:, 0] / (predicted[0, 0] + 1.0)
    np.testing.assert_allclose(kalman_gains(order, 4.0, 2000)[-1], steady, rtol=1e-9)


@pytest.mark.parametrize("order", [3, 4, 5])
def test_a_kalman_filter_of_order_n_tracks_a_polynomial_of_degree_n_minus_1_with_no_lag(order):
    t = np.arange(3000) * DT
    coefficients = [0.3, -0.2, 0.5, 0.4, -0.1][:order]
    signal = sum(c * t**k for k, c in enumerate(coefficients))
    rate, accel = kalman_rates(signal[None, :, None], DT, order, 3.0)
    exact_rate = sum(k * c * t ** (k - 1) for k, c in enumerate(coefficients) if k)
    exact_accel = sum(k * (k - 1) * c * t ** (k - 2) for k, c in enumerate(coefficients) if k > 1)
    np.testing.assert_allclose(rate[0, -100:, 0], exact_rate[-100:], rtol=1e-6)
    np.testing.assert_allclose(accel[0, -100:, 0], exact_accel[-100:], rtol=1e-6)


def test_a_kalman_filter_of_order_under_3_is_refused_naming_why():
    with pytest.raises(ValueError, match="needs order ≥ 3, got 2"):
        kalman_rates(noisy_sines(), DT, 2, 4.0)


def direct_adaptive(signal: np.ndarray, order: int, tolerance: float, windows: tuple[int, ...]):
    """Adaptive windowing of one channel (T,) by its definition: at each step, grow the window through `windows`
    while np.polyfit's fit stays within ±tolerance of every sample; derivatives of the last that held."""
    rate, accel = np.full(len(signal), np.nan), np.full(len(signal), np.nan)
    for k in range(windows[0] - 1, len(signal)):
        chosen = None
        for window in (w for w in windows if w <= k + 1):
            x = np.arange(1 - window, 1) * DT
            fit = np.polyfit(x, signal[k - window + 1 : k + 1], order)
            if np.abs(np.polyval(fit, x) - signal[k - window + 1 : k + 1]).max() > tolerance:
                break
            chosen = fit
        if chosen is None:  # not even the shortest holds: the shortest's fit
            x = np.arange(1 - windows[0], 1) * DT
            chosen = np.polyfit(x, signal[k - windows[0] + 1 : k + 1], order)
        rate[k] = np.polyval(np.polyder(chosen), 0.0)
        accel[k] = np.polyval(np.polyder(chosen, 2), 0.0)
    return rate, accel


@pytest.mark.parametrize("order", [2, 3])
def test_adaptive_windowing_is_the_direct_search_over_its_windows(order):
    signals = noisy_sines(steps=160)
    windows = (5, 9, 17, 33, 65)
    rate, accel = adaptive_rates(window_fits(signals, DT, order, windows), np.array([2e-5, 4e-5]))
    for n, c, tolerance in ((0, 0, 2e-5), (1, 1, 4e-5)):
        direct_rate, direct_accel = direct_adaptive(signals[n, :, c], order, tolerance, windows)
        filled = slice(windows[0] - 1, None)
        np.testing.assert_allclose(rate[n, filled, c], direct_rate[filled], rtol=1e-6, atol=1e-9)
        np.testing.assert_allclose(accel[n, filled, c], direct_accel[filled], rtol=1e-6, atol=1e-6)


def test_on_a_signal_of_its_fits_degree_adaptive_windowing_is_exact_from_its_shortest_window_on():
    t = np.arange(300) * DT
    signal = (0.2 + 0.3 * t - 0.7 * t**2)[None, :, None]
    windows = (5, 11, 51, 201)
    fits = window_fits(signal, DT, 2, windows)
    rate, accel = adaptive_rates(fits, np.array([1e-12]))
    np.testing.assert_allclose(rate[0, 4:, 0], 0.3 - 1.4 * t[4:], atol=1e-9)
    np.testing.assert_allclose(accel[0, 4:, 0], -1.4, atol=1e-8)
    assert math.isinf(fits.worst[-1, 0, 199])
    assert np.isfinite(fits.worst[-1, 0, 200])
