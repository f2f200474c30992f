"""The classical causal differentiators besides Savitzky-Golay (:func:`stewart.core.sensors.causal_savgol`) that
the strongest bar is made of (docs/evaluation.md, "The bar"): a Kalman filter over an integrator chain, and
adaptive windowing. Each maps sampled signals (…, T, C) to their rate and acceleration (…, T, C) at each newest
sample, causally, every channel alone.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from stewart.core._jit import classical as jit
from stewart.core.parallel import run_rows
from stewart.core.sensors import causal_savgol

# The Kalman filter's prior on the first sample's derivatives, in the balanced units of :func:`chain_model`
# (the measurement's variance is 1): wide enough for any motion of the platform, so the first samples set them.
KALMAN_PRIOR = 1e8


def chain_model(order: int, memory: float) -> tuple[np.ndarray, np.ndarray]:
    """An integrator chain of `order` states (value, rate, …; 3: constant acceleration, 4: jerk, 5: snap) over
    one sample, in time units of `memory` samples: its transition (order, order) and its process noise
    (order, order), the next derivative a piecewise-constant white noise of unit intensity. The measurement's
    variance is 1, so `memory` alone sets the filter: its bandwidth is about 1/`memory` of the sampling rate.
    Units of `memory` samples keep every matrix near 1 for memories of thousands of samples."""
    h = 1.0 / memory
    powers = [h**k / math.factorial(k) for k in range(order + 1)]
    transition = np.array([[powers[j - i] if j >= i else 0.0 for j in range(order)] for i in range(order)])
    shaping = np.array([powers[order - i] for i in range(order)])
    return transition, np.outer(shaping, shaping)


@functools.cache
def kalman_gains(order: int, memory: float, steps: int) -> np.ndarray:
    """The Kalman gains (steps, order) of :func:`chain_model` from a prior that knows only the first sample (the
    derivatives' variance KALMAN_PRIOR): the Riccati recursion, which reaches the steady-state gain (the
    discrete algebraic Riccati equation's) within tens of memories. Data-independent, so cached."""
    transition, noise = chain_model(order, memory)
    covariance = np.diag([1.0] + [KALMAN_PRIOR] * (order - 1))
    gains = np.empty((steps, order))
    for k in range(steps):
        if k:
            covariance = transition @ covariance @ transition.T + noise
        innovation = covariance[0, 0] + 1.0
        gains[k] = covariance[:, 0] / innovation
        covariance = covariance - np.outer(gains[k], gains[k]) * innovation
        covariance = (covariance + covariance.T) / 2  # rounding would let it drift from symmetric
    gains.flags.writeable = False
    return gains


@functools.cache
def kalman_settling(order: int, memory: float) -> int:
    """The samples the Kalman filter of :func:`kalman_gains` takes until every gain stays within 1 % of its steady
    value (the recursion's after 40 memories): its warm-up, as a window's length is a window filter's."""
    gains = kalman_gains(order, float(memory), int(40 * memory) + 2)
    far = np.any(np.abs(gains - gains[-1]) > 0.01 * np.abs(gains[-1]), axis=1)
    return int(np.flatnonzero(far)[-1]) + 2 if far.any() else 1


def kalman_rates(signals: np.ndarray, dt: float, order: int, memory: float) -> tuple[np.ndarray, np.ndarray]:
    """Rate and acceleration (…, T, C) of `signals` (…, T, C) sampled every `dt` s by the Kalman filter of
    :func:`chain_model`, each channel alone, its state starting at the first sample at rest. Order ≥ 3."""
    if order < 3:
        raise ValueError(f"a Kalman filter that estimates acceleration needs order ≥ 3, got {order}")
    steps = signals.shape[-2]
    flat = _channels_first(signals)
    transition, _ = chain_model(order, memory)
    rates, accels = np.empty_like(flat), np.empty_like(flat)
    gains = kalman_gains(order, float(memory), steps)
    run_rows(jit.kalman_kernel, (flat, rates, accels), transition, gains, memory * dt, min_rows=16)
    return _channels_last(rates, signals.shape), _channels_last(accels, signals.shape)


def _channels_first(signals: np.ndarray) -> np.ndarray:
    """Signals (…, T, C) as (M, T), a row a channel of a sequence, float64 and contiguous."""
    return np.ascontiguousarray(np.moveaxis(signals, -1, -2).reshape(-1, signals.shape[-2]), dtype=np.float64)


def _channels_last(rows: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
    """Rows (M, T) of :func:`_channels_first` back in the signals' shape (…, T, C)."""
    return np.moveaxis(rows.reshape(*shape[:-2], shape[-1], shape[-2]), -1, -2)


def _fit_operators(window: int, order: int) -> tuple[np.ndarray, np.ndarray]:
    """The least-squares fit of a degree-`order` polynomial to `window` samples at offsets 1 - window … 0 from
    the newest: the map (order + 1, window) from samples to coefficients, and the Vandermonde matrix (window,
    order + 1) back."""
    offsets = np.arange(1 - window, 1, dtype=np.float64)
    vandermonde = offsets[:, None] ** np.arange(order + 1)
    return np.linalg.pinv(vandermonde), vandermonde


@functools.cache
def window_operators(order: int, windows: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The windows (L,) and their fits (L, order + 1, W) and Vandermonde matrices (L, W, order + 1), zero-padded
    to the widest W, as the compiled kernels read them."""
    widest = max(windows)
    fits, vandermondes = np.zeros((len(windows), order + 1, widest)), np.zeros((len(windows), widest, order + 1))
    for i, window in enumerate(windows):
        fit, vandermonde = _fit_operators(window, order)
        fits[i, :, :window], vandermondes[i, :window] = fit, vandermonde
    return np.asarray(windows, dtype=np.int64), fits, vandermondes


@dataclass(frozen=True, eq=False)
class WindowFits:
    """L causal windows fitted at every sample of signals (…, T, C): the worst residual of each fit over its
    window, and its rate and acceleration at the newest sample, each (L, M, T) for the M = … · C channels; inf
    residual where the window is not yet full."""

    worst: np.ndarray
    rate: np.ndarray
    accel: np.ndarray
    start: tuple[np.ndarray, np.ndarray]  # (M, T) each: the shortest window's start-up (causal SG), before it fills
    shape: tuple[int, ...]  # the signals'


def window_fits(signals: np.ndarray, dt: float, order: int, windows: tuple[int, ...]) -> WindowFits:
    """The degree-`order` least-squares fit of every window of `windows` (increasing, samples) at every sample of
    `signals` (…, T, C) sampled every `dt` s: what :func:`adaptive_rates` chooses among."""
    flat = _channels_first(signals)
    worst = np.full((len(windows), *flat.shape), np.inf)
    rates, accels = np.zeros_like(worst), np.zeros_like(worst)
    jit.window_fits_kernel(flat, *window_operators(order, tuple(windows)), dt, worst, rates, accels)
    start = causal_savgol(flat[..., None], dt, windows[0], min(order, windows[0] - 1))
    return WindowFits(worst, rates, accels, (start[0][..., 0], start[1][..., 0]), signals.shape)


def adaptive_rates(fits: WindowFits, tolerance: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Adaptive windowing (Janabi-Sharifi, Hayward & Chen, IEEE TCST 2000, with least-squares fits): at each
    sample, each channel's rate and acceleration from the longest window whose fit, and every shorter one's,
    stays within ±`tolerance` (C,) of its samples; the shortest window's where none does. Returns (…, T, C)
    each, in the signals' shape."""
    channels = fits.shape[-1]
    bound = np.tile(np.asarray(tolerance, dtype=np.float64), fits.worst.shape[1] // channels)[:, None]
    within = np.cumprod(fits.worst <= bound, axis=0, dtype=bool)  # (L, M, T): it and every shorter one
    chosen = np.maximum(within.sum(axis=0) - 1, 0)[None]  # (1, M, T)
    filled = np.isfinite(fits.worst[0])
    out = []
    for estimate, start in zip((fits.rate, fits.accel), fits.start, strict=True):
        picked = np.where(filled, np.take_along_axis(estimate, chosen, axis=0)[0], start)
        out.append(np.moveaxis(picked.reshape(*fits.shape[:-2], channels, -1), -1, -2))
    return out[0], out[1]
