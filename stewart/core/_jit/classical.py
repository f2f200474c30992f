"""The compiled loops of the bar's classical differentiators (:mod:`stewart.core.classical`): a Kalman filter
over each channel's samples, and every causal window's polynomial fit at every sample. Both are sequential per
channel and cheap per step, so called op by op from numpy they would cost their temporaries and calls, not their
arithmetic."""

from __future__ import annotations

import numpy as np

from stewart.core._jit.numba import fast_inline, fast_kernel


@fast_kernel
def kalman_kernel(signals, rates_out, accels_out, transition, gains, scale):
    """Each channel of `signals` (M, T) through the Kalman filter of `transition` (n, n) and the gain sequence
    `gains` (T, n), its state relative to the channel's first sample and starting at rest: the rate and
    acceleration (M, T) each, the balanced state's divided by scale and scale²."""
    order = transition.shape[0]
    state, ahead = np.zeros(order), np.zeros(order)
    for m in range(signals.shape[0]):
        origin = signals[m, 0]
        state[:] = 0.0
        for k in range(signals.shape[1]):
            if k:
                for i in range(order):
                    total = 0.0
                    for j in range(i, order):  # an integrator chain: upper triangular
                        total += transition[i, j] * state[j]
                    ahead[i] = total
                state[:] = ahead
            innovation = signals[m, k] - origin - state[0]
            for i in range(order):
                state[i] += innovation * gains[k, i]
            rates_out[m, k] = state[1] / scale
            accels_out[m, k] = state[2] / (scale * scale)


@fast_inline
def fit_window(column, first, n, fits, vandermonde, coefficients):
    """A polynomial of P coefficients fitted to column[first : first + n] (1-D), offsets from its newest sample, into
    `coefficients` (P,) through `fits` (P, W) (one window's); returns the fit's largest residual over the window,
    mapped back through `vandermonde` (W, P)."""
    newest = column[first + n - 1]
    for q in range(coefficients.shape[0]):
        total = 0.0
        for j in range(n):
            total += fits[q, j] * (column[first + j] - newest)
        coefficients[q] = total
    top = 0.0
    for j in range(n):
        fitted = 0.0
        for q in range(coefficients.shape[0]):
            fitted += vandermonde[j, q] * coefficients[q]
        top = max(top, abs(column[first + j] - newest - fitted))
    return top


@fast_kernel
def window_fits_kernel(signals, windows, fits, vandermonde, dt, worst, rates, accels):
    """Every window of `windows` (L,) increasing, fitted at every sample of `signals` (M, T): `fits` (L, P, W)
    maps window i's offsets from its newest sample (oldest first, zero-padded to W) to its P coefficients, and
    `vandermonde` (L, W, P) maps them back. Into worst, rates, accels (L, M, T): the fit's largest residual over its
    window, and its rate and acceleration at the newest sample; a window not yet full is left as it was."""
    n_coefficients = fits.shape[1]
    coefficients = np.zeros(n_coefficients)
    for m in range(signals.shape[0]):
        for t in range(signals.shape[1]):
            for i in range(windows.shape[0]):
                n = windows[i]
                if n > t + 1:
                    break
                worst[i, m, t] = fit_window(signals[m], t - n + 1, n, fits[i], vandermonde[i], coefficients)
                rates[i, m, t] = coefficients[1] / dt if n_coefficients > 1 else 0.0
                accels[i, m, t] = 2.0 * coefficients[2] / (dt * dt) if n_coefficients > 2 else 0.0
