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
def _fit_window(column, first, n, fits, vandermonde, coefficients):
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
                worst[i, m, t] = _fit_window(signals[m], t - n + 1, n, fits[i], vandermonde[i], coefficients)
                rates[i, m, t] = coefficients[1] / dt if n_coefficients > 1 else 0.0
                accels[i, m, t] = 2.0 * coefficients[2] / (dt * dt) if n_coefficients > 2 else 0.0


@fast_kernel
def newest_adaptive_kernel(signals, windows, fits, vandermonde, dt, tolerances, out):
    """Adaptive windowing at the newest sample of each channel of `signals` (T, C), T at least the shortest
    window: per channel, of the windows of `windows` (L,) that T samples fill, the longest whose fit, and every
    shorter one's, stays within ±tolerances[o, c] of its samples (the shortest where none does), for the rate
    (o = 0) and the acceleration (o = 1) each, into out (2, C). `fits` and `vandermonde` as
    :func:`window_fits_kernel`'s."""
    n_coefficients = fits.shape[1]
    coefficients = np.zeros(n_coefficients)
    t = signals.shape[0] - 1
    for c in range(signals.shape[1]):
        within = np.ones(2, dtype=np.bool_)
        for i in range(windows.shape[0]):
            n = windows[i]
            if n > t + 1:
                break
            top = _fit_window(signals[:, c], t - n + 1, n, fits[i], vandermonde[i], coefficients)
            for o in range(2):
                within[o] = within[o] and top <= tolerances[o, c]
                if within[o] or i == 0:
                    value = coefficients[1] / dt if o == 0 else 2.0 * coefficients[2] / (dt * dt)
                    out[o, c] = value


@fast_kernel
def hold_kernel(estimate, reference, caps, persist, runs, moved):
    """Each sequence of estimate (N, T, Q, C) held in place within ±caps (Q, C) of reference (N, T, Q, C) where a
    value has lain beyond its cap for `persist` samples in a row or more; runs (N, Q, C) each value's samples in a
    row beyond it so far, carried in and out; moved (N, T) whether any of a row's values was held."""
    for n in range(estimate.shape[0]):
        for t in range(estimate.shape[1]):
            moved[n, t] = False
            for q in range(estimate.shape[2]):
                for c in range(estimate.shape[3]):
                    gap = estimate[n, t, q, c] - reference[n, t, q, c]
                    if abs(gap) <= caps[q, c]:
                        runs[n, q, c] = 0
                        continue
                    runs[n, q, c] += 1
                    if runs[n, q, c] >= persist:
                        estimate[n, t, q, c] = reference[n, t, q, c] + (caps[q, c] if gap > 0 else -caps[q, c])
                        moved[n, t] = True
